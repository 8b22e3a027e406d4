"""A moving obstacle already crossing the path when TPEM plans: the arm holds its start until the
crossing has passed (certified under the constant-velocity prediction), then goes, without a stop."""

from __future__ import annotations

import numpy as np
from tpem_helpers import GOAL_LEFT, INTRUDER_SIZE, fresh, independent_min_clearance, make_scene, request, truth_prims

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
