"""Helpers shared by the command modules: the scene and goal a command's options name."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from robonav.errors import InputError
from robonav.world.scenarios import generate_scenario
from robonav.world.scene import GoalPose, Scene, load_scene


def scene_from_options(scene_file: Path | None, scenario: str | None, seed: int) -> Scene:
    """The scene given by ``--scene FILE`` or ``--scenario NAME --seed N`` (exactly one)."""
    if (scene_file is None) == (scenario is None):
        raise InputError("give exactly one of --scene FILE or --scenario S1..S5")
    if scene_file is not None:
        return load_scene(scene_file)
    return generate_scenario(scenario, seed)


def goal_from_options(scene: Scene, goal_index: int | None, goal: list[float] | None) -> GoalPose:
    """``--goal X Y Z`` (metres, base frame) or ``--goal-index I`` of the scene (default 0)."""
    if goal is not None and goal_index is not None:
        raise InputError("give either --goal X Y Z or --goal-index I, not both")
    if goal is not None:
        if len(goal) != 3 or not all(math.isfinite(v) for v in goal):
            raise InputError(f"--goal: expected 3 finite numbers X Y Z [m], got {goal}")
        return GoalPose(position=tuple(float(v) for v in goal))
    return scene.goal(0 if goal_index is None else goal_index)


def prepare_out_dir(out: Path, files: Sequence[str] = (), option: str = "--out") -> Path:
    """``--out DIR`` made usable before anything runs or moves: not an existing file, created
    (with its parents) if missing, writable, and none of ``files`` (names inside it that the
    command will write) an existing directory. Raises :class:`InputError` naming the problem."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{option}: {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{option}: cannot create directory {out}: {e.strerror or e}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"{option}: directory {out} is not writable")
    for name in files:
        if (out / name).is_dir():
            raise InputError(f"{option}: {out / name} is a directory; it must be a file this command can write")
    return out
