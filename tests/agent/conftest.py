"""Fixtures for the decision-layer tests (helpers live in agent_helpers.py)."""

from __future__ import annotations

import pytest
from agent_helpers import make_report, state_with


@pytest.fixture
def sparse_state():
    return state_with(make_report(3, 0.12))


@pytest.fixture
def dense_state():
    return state_with(make_report(9, 0.03))
