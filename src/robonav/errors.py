"""Errors that the CLI turns into a clear message and exit code 2 (bad input, nothing executed)."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from a user: a scene file, a goal, an option. The message names what is wrong."""
