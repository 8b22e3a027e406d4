"""A moving obstacle's predicted conflict stops the arm only within the conflict horizon
(``Limits.conflict_horizon_s``): a conflict farther ahead is re-judged at the next updates, and the
arm still stops before contact, never earlier than without the horizon's deferral."""

from __future__ import annotations

import re

import numpy as np
import pytest
from planning_helpers import robot
from tpem_helpers import fresh, independent_min_clearance, intruder_scene, request, truth_prims

from robonav.execution import execute
from robonav.execution.tracking import make_tracker
from robonav.limits import DEFAULT_LIMITS
from robonav.planning import SafetyMargins, build_planning_scene, time_parameterize

SLOW = 0.15


def _run(sc, path, horizon):
    world, _ = fresh(sc)
    prims = truth_prims(sc, world)
    tracker = make_tracker("oracle", world, prims, rate_hz=10.0, horizon_s=1.0)
    scene = build_planning_scene(tracker.primitives, robot(), SafetyMargins(0.02))
    traj = time_parameterize(path, robot(), SLOW, dt_s=float(world.model.opt.timestep), scene=scene)
    res = execute(world, traj, scene, tracker, conflict_horizon_s=horizon)
    return traj, res


@pytest.fixture(scope="module")
def runs():
    sc = intruder_scene(speed=0.1)
    world, tpem = fresh(sc, tracker="oracle")
    first = tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), request("RRTConnect", 0.5, 0.02, seed=0))
    return sc, {h: _run(sc, first.path, h) for h in (None, DEFAULT_LIMITS.conflict_horizon_s)}


def test_the_default_horizon_lies_beyond_update_period_plus_braking():
    assert DEFAULT_LIMITS.conflict_horizon_s >= 0.1 + 0.9


def test_deferred_conflicts_still_stop_the_arm_before_contact(runs):
    sc, by_h = runs
    H = DEFAULT_LIMITS.conflict_horizon_s
    traj0, whole = by_h[None]
    traj, deferred = by_h[H]
    assert whole.stopped and whole.n_deferred_conflicts == 0
    assert deferred.stopped, "the box ends across the path: the arm must stop"
    for res in (whole, deferred):
        assert not res.collided and not res.contacts, res.contacts
        assert res.min_true_clearance_m > 0.0
        assert independent_min_clearance(sc, res.t, res.q, every=25) > 0.0
    # the slow trajectory sees the conflict farther ahead than the horizon first
    assert deferred.n_deferred_conflicts > 0
    assert deferred.stop_index >= whole.stop_index
    if deferred.stop_reason == "path_invalid":
        k = int(re.search(r"at sample (\d+)", deferred.stop_detail).group(1))
        assert traj.t[k] - traj.t[deferred.stop_index] <= H + 1e-9
    assert np.max(np.abs(deferred.q[-1] - deferred.q[-2])) < 1e-3     # at rest at the end
