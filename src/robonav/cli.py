"""The ``robonav`` command line.

Each feature registers its commands from its own module under ``robonav.commands`` (a function
``register(app)``). Errors a user can fix (bad scene file, bad goal, bad option) are
:class:`robonav.errors.InputError`: they print one clear line and exit with code 2, no traceback.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

import typer

from robonav.errors import InputError
from robonav.text import printable

#: Longest error message printed (messages quote user input; it is made printable first).
MAX_MESSAGE_CHARS = 2000

app = typer.Typer(
    name="robonav",
    help="RoboNav-Arm: agentic, safety-aware obstacle avoidance for a Kinova Gen3 + Robotiq 2F-85 (MuJoCo).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

#: Command modules, in help order. A module that is not installed is not offered.
COMMAND_MODULES = (
    "robonav.commands.foundation",
    "robonav.commands.perceive",
    "robonav.commands.bag",
    "robonav.commands.run",
    "robonav.commands.memory",
    "robonav.commands.bench",
    "robonav.commands.gui",
    "robonav.commands.demo",
)

for _name in COMMAND_MODULES:
    if importlib.util.find_spec(_name) is not None:
        importlib.import_module(_name).register(app)


def main() -> None:
    """Entry point: run the app, turning input errors into exit code 2 with a one-line message."""
    try:
        # with standalone_mode=False click returns the code of a typer.Exit instead of exiting
        code = app(standalone_mode=False)
    except InputError as e:
        typer.echo(f"error: {printable(e, MAX_MESSAGE_CHARS)}", err=True)
        sys.exit(2)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except typer.Abort:
        typer.echo("aborted", err=True)
        sys.exit(130)
    except Exception as e:
        # click's (typer's vendored click) usage errors: bad option values, unknown commands;
        # they print their own message and carry exit code 2
        if callable(getattr(e, "show", None)) and isinstance(getattr(e, "exit_code", None), int):
            e.show()
            sys.exit(e.exit_code)
        raise
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
