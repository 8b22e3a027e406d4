"""Helpers shared by the command modules: the scene and goal a command's options name."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from robonav.errors import InputError
from robonav.world.scenarios import generate_scenario
from robonav.world.scene import GoalPose, Scene, load_scene


def check_scene_options(scene_file: Path | None, scenario: str | None) -> None:
    """``--scene FILE`` or ``--scenario NAME`` (exactly one), checked before any scene is made."""
    if (scene_file is None) == (scenario is None):
        raise InputError("give exactly one of --scene FILE or --scenario S1..S5")


def scene_from_options(scene_file: Path | None, scenario: str | None, seed: int) -> Scene:
    """The scene given by ``--scene FILE`` or ``--scenario NAME --seed N`` (exactly one)."""
    check_scene_options(scene_file, scenario)
    if scene_file is not None:
        return load_scene(scene_file)
    return generate_scenario(scenario, seed)


def check_goal_options(goal_index: int | None, goal: list[float] | None) -> None:
    """``--goal X Y Z`` (3 finite numbers) or ``--goal-index I``, not both: checked without the scene."""
    if goal is not None and goal_index is not None:
        raise InputError("give either --goal X Y Z or --goal-index I, not both")
    if goal is not None and (len(goal) != 3 or not all(math.isfinite(v) for v in goal)):
        raise InputError(f"--goal: expected 3 finite numbers X Y Z [m], got {list(goal)}")


def goal_from_options(scene: Scene, goal_index: int | None, goal: list[float] | None) -> GoalPose:
    """``--goal X Y Z`` (metres, base frame) or ``--goal-index I`` of the scene (default 0)."""
    check_goal_options(goal_index, goal)
    if goal is not None:
        return GoalPose(position=tuple(float(v) for v in goal))
    return scene.goal(0 if goal_index is None else goal_index)


def check_out_dir(out: Path, files: Sequence[str] = (), option: str = "--out") -> Path:
    """Refuse ``--out DIR`` now if it cannot take this command's output, without creating it: an
    existing file, an unwritable directory (or, when it does not exist yet, nearest existing
    parent), or one of ``files`` (names the command writes inside it) an existing directory."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{option}: {out} exists and is not a directory")
    base = out
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise InputError(f"{option}: cannot create directory {out}: {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise InputError(f"{option}: directory {base} is not writable")
    for name in files:
        if (out / name).is_dir():
            raise InputError(f"{option}: {out / name} is a directory; it must be a file this command can write")
    return out


def prepare_out_dir(out: Path, files: Sequence[str] = (), option: str = "--out") -> Path:
    """``--out DIR`` made usable before anything runs or moves (:func:`check_out_dir`, then the
    directory created with its parents). Raises :class:`InputError` naming the problem."""
    out = check_out_dir(out, files, option)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{option}: cannot create directory {out}: {e.strerror or e}") from None
    return out
