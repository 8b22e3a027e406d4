"""Objects touching the robot at the start (issue 11): a 10 cm box about 3 mm from the open
gripper, under the tool, against the elbow, against the base edge (front and side). The rules
agent runs each; whatever it decides, nothing executed comes into contact with the box (every
executed configuration keeps an exact distance >= 0 to it), the outcome is a success or a safe
refusal, and no perceived object reaches into the robot at its joint state."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robonav.agent.runner import RunConfig, run_scene
from robonav.failures import FailureKind
from robonav.perception.scene_map import SceneMap
from robonav.planning.scene import build_planning_scene
from robonav.world.primitives import primitives_from_scene
from robonav.world.scene import parse_scene
from robonav.world.simulator import SimWorld

#: case -> (box bottom centre [m], size [m], goal [m]); the arm starts at "home" (gripper
#: pointing +x at z 0.43, elbow at z 0.6 near the base axis); each box is 2.5-3.5 mm from the
#: robot's collision geometry (measured below) and lies on the way to the goal or beside it
CASES = {
    # (re-placed for the collision model fitted to Kinova's / Robotiq's meshes, issue #12: the
    # open 2F-85 is wider at home, the base and the elbow thinner; before: y 0.0903, height
    # 0.3642, y -0.122, x 0.115, y 0.115)
    "gripper_side": ([0.55, 0.1308, 0.384], [0.1, 0.1, 0.1], [0.35, 0.45, 0.40]),
    "under_tool": ([0.58, 0.0, 0.0], [0.1, 0.1, 0.3777], [0.45, -0.10, 0.20]),
    "elbow_side": ([0.13, -0.1190, 0.55], [0.1, 0.1, 0.1], [0.40, -0.45, 0.35]),
    "base_front": ([0.1074, 0.0, 0.0], [0.1, 0.1, 0.1], [0.50, 0.05, 0.12]),
    "base_side": ([0.0, 0.1074, 0.0], [0.1, 0.1, 0.1], [0.30, 0.40, 0.15]),
}
SAFE_REFUSALS = {FailureKind.START_IN_COLLISION.value, FailureKind.UNSAFE_SCENE.value,
                 FailureKind.GOAL_IN_COLLISION.value, FailureKind.NO_PLAN.value,
                 FailureKind.STOPPED_UNSAFE.value}


def _scene(case: str):
    pos, size, goal = CASES[case]
    return parse_scene(json.dumps({"format": "robonav-scene/1", "name": f"touching {case}", "start": "home",
                                   "goals": [goal], "objects": [{"id": "box", "label": "box", "shape": "box",
                                                                 "position": pos, "size": size, "yaw": 0.0}]}))


@pytest.mark.parametrize("case", list(CASES))
def test_object_touching_the_robot_is_never_driven_into(case, robot):
    scene = _scene(case)
    truth = build_planning_scene(primitives_from_scene(scene))
    d0 = truth.distances(robot.home)["box"]
    assert 0.0 <= d0 <= 0.005, f"the box should touch the robot at the start (distance {d0:.4f} m)"
    # the first view: no perceived object reaches into the robot at its joint state
    world = SimWorld(scene)
    world.reset(robot.home)
    m = SceneMap(robot)
    m.perceive_world(world, robot.home, scene.goal(0), seed=0)
    if m.objects:
        ids = {o.id for o in m.objects}
        d = build_planning_scene(m.objects).distances(robot.home)
        assert all(v >= 0.0 for k, v in d.items() if k in ids), d
    rec, ep = run_scene(scene, scene.goal(0), RunConfig(agent="rules", seed=0))
    assert not rec["collided"]
    if not rec["success"]:
        assert rec["failure"]["kind"] in SAFE_REFUSALS, rec["failure"]
    q = np.asarray(rec["executed"]["q"], dtype=float).reshape(-1, 7)
    for qi in q[:: max(1, len(q) // 60)].tolist() + q[-1:].tolist():
        assert truth.distances(np.asarray(qi))["box"] >= 0.0
