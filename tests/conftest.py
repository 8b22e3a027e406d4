"""Shared test fixtures: paths, seeds and headless rendering."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.fail(f"../shared not found beside the repo at {SHARED}")
    return SHARED


@pytest.fixture(scope="session")
def robot():
    from robonav.robot.model import load_robot

    return load_robot()


@pytest.fixture(scope="session")
def kin(robot):
    from robonav.robot.kinematics import Kinematics

    return Kinematics(robot)
