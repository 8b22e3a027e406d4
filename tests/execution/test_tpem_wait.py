"""A moving obstacle already crossing the path when TPEM plans: the arm holds its start until the
crossing has passed (certified under the constant-velocity prediction), then goes, without a stop."""

from __future__ import annotations

import numpy as np
from tpem_helpers import GOAL_LEFT, INTRUDER_SIZE, fresh, independent_min_clearance, make_scene, request, truth_prims

from robonav.execution.crossing import STEP_S
from robonav.limits import DEFAULT_LIMITS
from robonav.world.scene import BoxObject, Motion


def crossing_scene(speed: float = 0.2):
    """A tall box moving in -y at x = 0.8 m, already moving when TPEM plans: its predicted sweep
    (v x 1 s horizon, the oracle's estimate) crosses the direct motion from home to GOAL_LEFT, then
    moves on past it."""
    x, y0, y_end = 0.8, 0.55, -0.5
    box = BoxObject(id="crosser", label="cart", shape="box", position=(x, y0, 0.0), size=INTRUDER_SIZE,
                    motion=Motion(velocity=(0.0, -speed, 0.0), start_s=0.0, stop_s=round((y0 - y_end) / speed, 4)))
    return make_scene("crossing", [box], [GOAL_LEFT])


def test_the_arm_waits_for_a_crossing_obstacle_instead_of_stopping():
    # the obstacle moves from t = 0: only the oracle knows its velocity before execution starts
    sc = crossing_scene()
    world, tpem = fresh(sc, tracker="oracle")
    out = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), request("RRTConnect", 0.5, 0.02, seed=0))
    assert out.plan["predicted_conflict"] is True
    assert out.plan["wait_s"] is not None and 0 < out.plan["wait_s"] <= DEFAULT_LIMITS.max_wait_s
    assert out.status == "reached", (out.status, out.stop_reason, out.stop_detail)
    assert not out.collided and out.min_true_clearance_m > 0.0
    # the arm stood still during the wait
    n_wait = int(round(out.plan["wait_s"] / world.model.opt.timestep))
    assert np.max(np.abs(out.executed_q[:n_wait] - out.executed_q[0])) < 1e-3
    assert independent_min_clearance(sc, out.executed_t, out.executed_q) > 0.0


def test_a_goal_a_mover_only_passes_through_is_judged_by_when_the_arm_gets_there():
    # a box moving away in +x stands over the goal when TPEM plans: against the scene as it is now
    # every IK solution of the goal is inside its inflation; planned around the static scene and
    # scheduled under the box's predicted motion, the arm goes (after a hold if needed), no contact
    goal = (0.55, -0.30, 0.15)
    box = BoxObject(id="leaver", label="cart", shape="box", position=(0.55, -0.30, 0.0), size=(0.10, 0.10, 0.30),
                    motion=Motion(velocity=(0.25, 0.0, 0.0), start_s=0.0, stop_s=4.0))
    sc = make_scene("leaving", [box], [goal])
    world, tpem = fresh(sc, tracker="oracle")
    prims = truth_prims(sc, world)
    now = tpem.plan_and_execute(prims, sc.goal(0), request("RRTConnect", 0.5, 0.02, seed=0))
    assert now.plan["scheduled"]["ok"] is True, now.plan.get("scheduled")
    assert now.status == "reached", (now.status, now.failure, now.stop_detail)
    assert not now.collided and now.min_true_clearance_m > 0.0
    assert independent_min_clearance(sc, now.executed_t, now.executed_q) > 0.0
    # the same box standing still there: the goal is refused, nothing is executed
    still = make_scene("standing", [BoxObject(id="leaver", label="cart", shape="box", position=(0.55, -0.30, 0.0),
                                              size=(0.10, 0.10, 0.30))], [goal])
    world2, tpem2 = fresh(still, tracker="oracle")
    out = tpem2.plan_and_execute(truth_prims(still, world2), still.goal(0), request("RRTConnect", 0.5, 0.02, seed=0))
    assert out.status == "refused" and out.failure.kind.value == "goal_in_collision"
    assert len(out.executed_q) == 0


def test_a_wait_sized_by_the_predicted_crossing_ends_with_the_corridor_clear():
    """``TPEM.crossing_wait_s``: with a box crossing the arm's corridor to the goal, the predicted
    time until it is past is positive; after holding that long (the oracle moving it truly), the same
    prediction finds nothing left in the corridor."""
    sc = crossing_scene(speed=0.2)
    world, tpem = fresh(sc, tracker="oracle")
    prims = truth_prims(sc, world)
    assert tpem.crossing_wait_s(GOAL_LEFT) is None          # no call has run a tracker yet
    tpem.hold(prims, 0.2)
    wait = tpem.crossing_wait_s(GOAL_LEFT)
    assert wait is not None and 0.0 < wait <= DEFAULT_LIMITS.max_wait_s
    out = tpem.hold(prims, wait)
    assert not out.collided
    # what is left: the last tracker update came up to one period (0.1 s) before the hold's end, and
    # the prediction's grid step
    assert tpem.crossing_wait_s(GOAL_LEFT) <= 0.1 + STEP_S + 1e-9


def test_a_refusal_names_a_tracked_mover_that_stopped_in_the_way():
    """What makes a ``wait`` worth it once nothing moves any more: a box seen sliding (the
    perception tracker follows it) stops over the goal. The goal is refused naming the object the
    tracker follows, though no tracked object is moving now: it may go on, so the agent may wait
    (``AgentLoop._wait_useful``), where before only a moving track allowed it."""
    from robonav.agent.observe import mentioned

    goal = (0.45, -0.30, 0.15)
    box = BoxObject(id="stopper", label="tote", shape="box", position=(0.45, -0.62, 0.0), size=(0.16, 0.14, 0.30),
                    motion=Motion(velocity=(0.0, 0.10, 0.0), start_s=0.2, stop_s=3.4))
    sc = make_scene("stopper", [box], [goal])
    world, tpem = fresh(sc)                            # the perception tracker (the default)
    prims = truth_prims(sc, world)                     # perceived before it moved
    held = tpem.hold(prims, 5.0)
    assert not held.collided
    assert tpem.moving_obstacles() == 0
    out = tpem.plan_and_execute(prims, sc.goal(0), request("RRTConnect", 0.5, 0.02, seed=0))
    assert out.status == "refused" and out.failure.kind.value == "goal_in_collision", (out.status, out.failure)
    assert len(out.executed_q) == 0
    assert mentioned(tpem.tracked_ids(), out.failure.message), (tpem.tracked_ids(), out.failure.message)
    # the same refusal does not name what the tracker does not follow
    assert not mentioned({"stopper_elsewhere", "p9"}, out.failure.message)
