"""Helpers shared by the command modules: reading scenes and goals, writing JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from robonav.errors import InputError
from robonav.world.scene import GoalPose, Scene, load_scene


def scene_from_options(scene_file: Path | None, scenario: str | None, seed: int) -> Scene:
    """The scene given by ``--scene FILE`` or ``--scenario NAME --seed N`` (exactly one)."""
    if (scene_file is None) == (scenario is None):
        raise InputError("give exactly one of --scene FILE or --scenario S1..S5")
    if scene_file is not None:
        return load_scene(scene_file)
    from robonav.world.scenarios import generate_scenario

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


def to_jsonable(obj):
    """Numpy arrays and scalars to plain lists/floats, recursively."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, obj, indent: int | None = 2) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_jsonable(obj), indent=indent) + "\n")
