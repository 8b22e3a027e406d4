"""Every refusal kind, each from a constructed scene: status ``refused``, the right
``failure.kind``, a message, and nothing executed (no sample, the simulator untouched)."""

from __future__ import annotations

import numpy as np
import pytest
from planning_helpers import IndependentClearance, kinematics, robot
from tpem_helpers import GOAL_RIGHT, WALL_GOAL, fresh, intruder_scene, make_scene, request, truth_prims, wall_scene

from robonav.failures import FAILURE_KINDS
from robonav.limits import DEFAULT_LIMITS
from robonav.planning import SafetyMargins, build_planning_scene
from robonav.world.primitives import primitives_from_scene
from robonav.world.scene import BoxObject, GoalPose

#: a platform under GOAL_RIGHT: top 0.13 m; the arm at the goal keeps ~3.6 cm from it.
PLATFORM = BoxObject(id="platform", label="table", shape="box", position=(0.5, -0.3, 0.0), size=(0.3, 0.3, 0.13))


def _snapshot(world) -> dict:
    return {"q": world.q, "qd": world.qd, "t_exec": world.t_exec, "time": float(world.data.time),
            "qpos": world.data.qpos.copy()}


def assert_refused_untouched(outcome, kind: str, world, before: dict):
    assert outcome.status == "refused", (outcome.status, outcome.failure)
    assert outcome.failure is not None and outcome.failure.kind == kind, outcome.failure
    assert kind in FAILURE_KINDS
    assert isinstance(outcome.failure.message, str) and len(outcome.failure.message) > 10
    assert not outcome.success
    # nothing executed
    assert np.asarray(outcome.executed_q).shape == (0, 7) and len(outcome.executed_t) == 0
    assert outcome.path == [] and outcome.trajectory_points == 0 and outcome.execution_time_s == 0.0
    assert not outcome.collided and outcome.stop_reason is None and outcome.reached_error_m is None
    # ... and the simulator did not step: same clock, same joints, at rest
    assert world.t_exec == before["t_exec"] and float(world.data.time) == before["time"]
    assert np.array_equal(world.q, before["q"]) and np.array_equal(world.data.qpos, before["qpos"])
    assert np.array_equal(world.qd, before["qd"])


def _refusal(scene, goal, req, kind):
    world, tpem = fresh(scene)
    before = _snapshot(world)
    out = tpem.plan_and_execute(truth_prims(scene, world), GoalPose(position=goal), req)
    assert_refused_untouched(out, kind, world, before)
    return out, world


def test_unreachable_goal():
    out, _ = _refusal(make_scene("far"), (1.5, 0.0, 0.3), request(), "unreachable_goal")
    assert "IK" in out.failure.message
    assert out.goal_config is None


def test_goal_inside_an_obstacle():
    block = BoxObject(id="block", label="box", shape="box", position=(0.5, -0.3, 0.12), size=(0.12, 0.12, 0.16))
    out, _ = _refusal(make_scene("goal_inside", [block]), GOAL_RIGHT, request(), "goal_in_collision")
    assert "block" in out.failure.message


def test_goal_inside_the_inflation_only():
    """The goal is free of contact (3.6 cm above the platform at every IK solution) but inside
    the inflation of a 5 cm margin: refused; at the 2 cm floor the same goal is valid."""
    sc = make_scene("platform", [PLATFORM])
    out, _ = _refusal(sc, GOAL_RIGHT, request(margin=0.05), "goal_in_collision")
    assert "platform" in out.failure.message
    sols = kinematics().ik(np.asarray(GOAL_RIGHT), start=robot().home, n_seeds=8, max_solutions=6,
                           rng=np.random.default_rng(0)).solutions
    ic = IndependentClearance(sc)
    assert sols and all(0.0 < ic.at(q)["platform"] < 0.05 for q in sols)
    floor_scene = build_planning_scene(primitives_from_scene(sc), robot(), SafetyMargins(DEFAULT_LIMITS.margin_floor_m))
    assert any(floor_scene.is_valid(q) for q in sols)


def test_start_in_collision():
    """A box around the gripper at the home pose: the start penetrates it, no escape exists."""
    box = BoxObject(id="crate", label="box", shape="box", position=(0.577, 0.0, 0.30), size=(0.12, 0.12, 0.20))
    sc = make_scene("start_inside", [box])
    out, world = _refusal(sc, GOAL_RIGHT, request(), "start_in_collision")
    assert "crate" in out.failure.message
    assert IndependentClearance(sc).at(world.q)["crate"] < 0.0


@pytest.mark.parametrize("planner", ["RRTConnect", "BiTRRT"])
def test_no_plan_within_the_check_budget(planner):
    """Behind a wall (no IK solution for seed 3 is reachable by the direct motion) a budget of 20
    collision passes is far too small: no_plan (without the budget the same query is solved, see
    test_tpem_limits)."""
    out, _ = _refusal(wall_scene(), WALL_GOAL, request(planner, seed=3, max_checks=20), "no_plan")
    assert planner in out.failure.message
    assert out.plan["status"] == "timeout" and not out.plan["direct"]
    assert out.request["max_checks"] == 20


def test_stopped_unsafe():
    """A fast box (0.5 m/s, inflated by 0.5 m for its speed) still moving when the arm has come to
    rest: the arm is deep inside its inflation and cannot leave it safely: stopped_unsafe."""
    sc = intruder_scene(travel_m=0.25, speed=0.5, start_s=0.5)   # moves until t = 1.0 s
    world, tpem = fresh(sc)
    first = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), request(velocity=0.5))
    assert first.status == "stopped" and not first.collided and first.min_true_clearance_m > 0.0
    assert world.t_exec < sc.objects[0].motion.stop_s        # the box is still moving
    before = _snapshot(world)
    out = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), request(velocity=0.5))
    assert_refused_untouched(out, "stopped_unsafe", world, before)
    assert "intruder" in out.failure.message
    assert out.min_believed_clearance_m < 0.0 < out.min_true_clearance_m


def test_stopped_unsafe_is_reported_again_when_retried_from_the_same_stop():
    sc = intruder_scene(travel_m=0.25, speed=0.5, start_s=0.5)
    world, tpem = fresh(sc)
    first = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), request(velocity=0.5))
    assert first.status == "stopped"
    kinds = []
    for _ in range(2):
        before = _snapshot(world)
        out = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), request(velocity=0.5))
        assert out.status == "refused"
        assert world.t_exec == before["t_exec"] and np.array_equal(world.q, before["q"])
        kinds.append(out.failure.kind)
    # nothing changed between the two calls: same state, same inputs, same refusal
    assert kinds == ["stopped_unsafe", "stopped_unsafe"], kinds


def test_start_inside_the_inflation_escapes_instead_of_refusing():
    """The contrast to start_in_collision: a crate 3.7 cm below the gripper at home, inside the
    6 cm inflation but clear: TPEM backs out first (never closer than at the start), then reaches."""
    crate = BoxObject(id="crate", label="box", shape="box", position=(0.577, 0.0, 0.0), size=(0.12, 0.12, 0.33))
    sc = make_scene("start_near", [crate])
    world, tpem = fresh(sc)
    d0 = IndependentClearance(sc).at(world.q)["crate"]
    assert 0.0 < d0 < 0.06
    out = tpem.plan_and_execute(truth_prims(sc, world), GoalPose(position=(0.36, 0.64, 0.10)), request(margin=0.06))
    assert out.status == "reached", (out.status, out.failure)
    assert out.escaped and not out.collided
    assert out.min_true_clearance_m >= d0 - 1e-3
    assert np.allclose(out.path[0], robot().home)
