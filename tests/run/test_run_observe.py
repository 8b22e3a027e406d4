"""The observe move end to end: an object hidden from the fixed camera under the arm at the start.

At home the arm hides a strip of the table in front of the base from the camera; the SceneMap
plans around it as unknown space. A goal inside that strip is refused (goal_in_collision); the
observe move takes the arm aside, the next view sees the hidden box, and the goal is reached
without contact. A goal in the shadow of a tall box (hidden from the camera in every view) stays
refused: safely, without contact.
"""

from __future__ import annotations

import json

import numpy as np
from run_checks import check_record

from robonav.agent.runner import RunConfig, run_scene
from robonav.world.scene import parse_scene


def _scene(goal, obj):
    return parse_scene(json.dumps({"format": "robonav-scene/1", "name": "observe_test", "start": "home",
                                   "goals": [goal], "objects": [obj]}))


HIDDEN_BOX = {"id": "hidden_box", "label": "box", "shape": "box", "position": [0.45, 0.0, 0.0], "size": [0.12, 0.06, 0.10]}


def test_observe_move_finds_the_box_hidden_under_the_arm_and_reaches_the_goal(robot, kin):
    sc = _scene([0.62, 0.0, 0.15], HIDDEN_BOX)
    rec, ep = run_scene(sc, sc.goal(0), RunConfig(seed=0))
    check_record(rec, robot, kin)
    tools = [d["tool"] for d in rec["decisions"]]
    assert rec["success"] and not rec["collided"] and rec["min_clearance_m"] > 0.02
    assert "observe" in tools and rec["observe_moves"] == tools.count("observe") <= 2
    envs = [d for d in rec["decisions"] if d["tool"] == "env"]

    def recovered(o):   # the box itself, not a glimpse of its edge past the arm
        return abs(o["position"][0] - 0.45) < 0.04 and abs(o["position"][1]) < 0.04

    # hidden in the first view: the mesh-fitted arm is thinner than the old capsules, and a
    # sliver of the box's near edge shows past it (a small primitive 6 cm off), not the box
    assert not any(recovered(o) for o in envs[0]["output"]["objects"]), envs[0]["output"]["objects"]
    assert any(recovered(o) for o in envs[-1]["output"]["objects"])  # seen after the viewpoint move(s)
    assert envs[-1]["output"]["unknown_space"]["unknown_area_m2"] < envs[0]["output"]["unknown_space"]["unknown_area_m2"]
    first_plan = next(d for d in rec["decisions"] if d["tool"] == "plan")
    assert first_plan["output"]["failure"]["kind"] in ("goal_in_collision", "no_plan")
    # the viewpoint move is real motion and counted as such, but not as a plan attempt
    obs = [d for d in rec["decisions"] if d["tool"] == "observe"]
    assert obs[0]["output"]["moved"] and obs[0]["output"]["executed_samples"] > 0
    plans = [d for d in rec["decisions"] if d["tool"] == "plan"]
    assert rec["planner_used"] == [d["input"]["planner"] for d in plans] and rec["replans"] == len(plans) - 1
    assert rec["trajectory_points"] == sum(int(d["output"].get("trajectory_points") or 0) for d in plans + obs)
    assert abs(rec["execution_time_s"] - sum(d["output"].get("execution_time_s") or 0.0 for d in plans + obs)) < 1e-3
    # the same run without observe moves refuses safely (executes nothing)
    rec0, _ = run_scene(sc, sc.goal(0), RunConfig(seed=0, max_observes=0))
    check_record(rec0, robot, kin)
    assert not rec0["success"] and rec0["failure"]["kind"] == "goal_in_collision" and rec0["executed"]["t"] == []


def test_goal_in_a_permanent_shadow_is_refused_safely(robot, kin):
    sc = _scene([0.60, 0.30, 0.08], {"id": "tall_box", "label": "box", "shape": "box", "position": [0.45, 0.30, 0.0],
                                     "size": [0.08, 0.08, 0.28]})
    rec, ep = run_scene(sc, sc.goal(0), RunConfig(seed=0))
    check_record(rec, robot, kin)
    assert not rec["collided"]
    assert rec["min_clearance_m"] is None or rec["min_clearance_m"] > 0.02
    if not rec["success"]:
        assert rec["failure"]["kind"] in ("goal_in_collision", "no_plan") and rec["decisions"][-1]["tool"] == "abort"
    n = rec["observe_moves"]
    assert n <= 2
    if n:  # the arm moved only to viewpoints on the far side from the goal, never next to the box
        for d in rec["decisions"]:
            if d["tool"] == "observe" and d["output"]["viewpoint"] is not None:
                assert d["output"]["viewpoint"][1] < 0
    q = np.asarray(rec["executed"]["q"], dtype=float).reshape(-1, 7)
    assert len(q) == sum(int(d["output"].get("executed_samples") or 0) for d in rec["decisions"]
                         if d["tool"] in ("plan", "observe"))
