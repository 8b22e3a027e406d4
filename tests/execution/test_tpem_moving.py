"""Moving obstacles: an obstacle pushed into the path mid-execution stops the arm before contact,
the replan from where it stopped reaches the goal; S5 goals executed as an agent would (replan
after every stop) end without contact."""

from __future__ import annotations

import numpy as np
import pytest
from planning_helpers import IndependentClearance, dense, robot
from tpem_helpers import (INTRUDER_FINAL, fresh, independent_min_clearance, intruder_scene, make_scene,
                          max_velocity_ratio, request, tcp, truth_prims)

from robonav.execution import execute
from robonav.limits import DEFAULT_LIMITS
from robonav.planning import SafetyMargins, build_planning_scene, time_parameterize
from robonav.world.primitives import primitives_from_scene
from robonav.world.scenarios import generate_scenario

VELOCITY = 0.5


@pytest.fixture(scope="module")
def intruder_run():
    # the stop / replan mechanics with exact estimates (the oracle tracker); the camera-based
    # tracker on the same crossing: tests/execution/test_perception_tracker.py
    sc = intruder_scene()
    world, tpem = fresh(sc, tracker="oracle")
    req = request("RRTConnect", VELOCITY, 0.02, seed=0)
    first = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), req)
    stop = {"q": world.q, "qd": world.qd, "t": world.t_exec, "intruder": world.object_position("intruder")}
    second = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), req)
    return {"scene": sc, "world": world, "first": first, "stop": stop, "second": second, "request": req}


def test_intruder_starts_away_from_the_path_and_ends_across_it(intruder_run):
    sc, first = intruder_run["scene"], intruder_run["first"]
    box = sc.objects[0]
    path = dense(first.path, 0.01)
    at_start = IndependentClearance(make_scene("t0", [box.model_copy(update={"motion": None})]))
    final = box.model_copy(update={"motion": None, "position": tuple(box.position_at(1e9))})
    at_end = IndependentClearance(make_scene("t_end", [final]))
    assert np.allclose(final.position, INTRUDER_FINAL)
    # the plan was made (and validated) with the box where it started: clear of the planned path
    assert min(at_start.at(q)["intruder"] for q in path) > 0.02
    # where the box comes to rest, the planned path runs through it
    assert min(at_end.at(q)["intruder"] for q in path) < 0.0


def test_obstacle_pushed_into_the_path_stops_the_arm_before_contact(intruder_run):
    first, stop, sc = intruder_run["first"], intruder_run["stop"], intruder_run["scene"]
    motion = sc.objects[0].motion
    assert first.status == "stopped", (first.status, first.failure)
    assert first.failure is None
    assert first.stop_reason in ("clearance", "path_invalid") and first.stop_detail
    assert not first.collided and not first.contacts
    assert first.min_true_clearance_m > 0.0
    # mid-execution: after the box started moving, well before the trajectory's end
    assert stop["t"] > motion.start_s
    assert first.execution_time_s < first.trajectory["duration_s"]
    # the arm is at rest where it stopped, the world holds it there, and the box is in the path
    assert np.max(np.abs(stop["qd"])) < 0.02
    assert np.allclose(first.executed_q[-1], stop["q"])
    if len(first.path) == 2:   # the direct motion: the arm came to rest on its straight segment
        a, b = first.path
        s = float(np.clip(np.dot(stop["q"] - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0))
        assert 0.0 < s < 1.0 and np.max(np.abs(stop["q"] - (a + s * (b - a)))) < 1e-3
    assert np.allclose(stop["intruder"], sc.objects[0].position_at(stop["t"]))
    # independent truth: every executed sample keeps a positive distance to the moving box
    assert independent_min_clearance(sc, first.executed_t, first.executed_q) > 0.0


def test_the_stop_was_needed(intruder_run):
    """The same timed trajectory run without obstacle updates (the scene frozen at the start) hits
    the box: the stop, not luck, kept the arm clear."""
    sc, first = intruder_run["scene"], intruder_run["first"]
    world, _ = fresh(sc)
    scene = build_planning_scene(primitives_from_scene(sc, 0.0), robot(), SafetyMargins(0.02))
    traj = time_parameterize(first.path, robot(), VELOCITY, dt_s=float(world.model.opt.timestep), scene=scene)
    blind = execute(world, traj, scene, tracker=None)
    assert blind.completed and not blind.stopped
    assert blind.collided


def test_replan_from_the_stop_reaches_the_goal_without_contact(intruder_run):
    sc, stop, second, world = intruder_run["scene"], intruder_run["stop"], intruder_run["second"], intruder_run["world"]
    assert second.status == "reached", (second.status, second.failure, second.stop_detail)
    assert second.failure is None and not second.collided and not second.contacts
    assert second.min_true_clearance_m > 0.0
    # it started where the first call stopped (the world kept the arm there)
    assert np.allclose(second.executed_q[0], stop["q"], atol=1e-9)
    assert np.allclose(second.path[0], stop["q"], atol=1e-6)
    assert second.executed_t[0] == pytest.approx(stop["t"])
    assert independent_min_clearance(sc, second.executed_t, second.executed_q) > 0.0
    goal = np.asarray(sc.goal(0).position)
    assert np.linalg.norm(tcp(world.q) - goal) <= DEFAULT_LIMITS.reach_tolerance_m
    assert second.reached_error_m <= DEFAULT_LIMITS.reach_tolerance_m


def test_braking_and_replan_respect_the_velocity_limits(intruder_run):
    for o in (intruder_run["first"], intruder_run["second"]):
        assert np.all(max_velocity_ratio(o) <= 1.03), max_velocity_ratio(o)


def test_the_stop_is_repeatable(intruder_run):
    sc, first = intruder_run["scene"], intruder_run["first"]
    world, tpem = fresh(sc, tracker="oracle")
    again = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), intruder_run["request"])
    assert again.status == first.status and again.stop_reason == first.stop_reason
    assert len(again.path) == len(first.path) and all(np.array_equal(a, b) for a, b in zip(again.path, first.path))
    assert np.array_equal(again.executed_t, first.executed_t)
    assert np.array_equal(again.executed_q, first.executed_q)


# ---------------------------------------------------------------------------------------- S5
def _agent_episode(sc, goal_index: int, seed: int, max_calls: int = 6):
    """Plan and execute until reached or refused, replanning after each stop the way the rules
    policy does (BiTRRT, velocity x 0.6 (>= 0.1), margin + 1 cm (<= 6 cm)); the obstacles are
    the true ones at the current execution time (a perfect, up-to-date perception), and so are the
    moving obstacles' estimates (the oracle tracker: these are TPEM's replan mechanics)."""
    world, tpem = fresh(sc, tracker="oracle")
    planner, velocity, margin = "RRTConnect", 0.7, 0.03
    outcomes = []
    for _ in range(max_calls):
        o = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(goal_index),
                                  request(planner, velocity, margin, seed=seed))
        outcomes.append(o)
        if o.status != "stopped":
            break
        planner, velocity, margin = "BiTRRT", max(0.1, round(velocity * 0.6, 3)), min(0.06, round(margin + 0.01, 4))
    return world, outcomes


@pytest.mark.parametrize("seed, goal_index", [(2, 0), (0, 1)])
def test_s5_goal_through_tpem_ends_without_contact(seed, goal_index):
    sc = generate_scenario("S5", seed, n_goals=goal_index + 1)
    assert sc.moving_objects
    world, outcomes = _agent_episode(sc, goal_index, seed)
    for i, o in enumerate(outcomes):
        assert not o.collided and not o.contacts, f"call {i}: {o.contacts}"
        assert o.status != "failed", f"call {i}: {o.failure}"
        if len(o.executed_q):
            assert o.min_true_clearance_m > 0.0, f"call {i}"
            assert independent_min_clearance(sc, o.executed_t, o.executed_q, every=25) > 0.0, f"call {i}"
    last = outcomes[-1]
    assert last.status == "reached", [(o.status, o.failure, o.stop_reason) for o in outcomes]
    assert np.linalg.norm(tcp(world.q) - np.asarray(sc.goal(goal_index).position)) <= DEFAULT_LIMITS.reach_tolerance_m
