"""The validation guarantee: conservative advancement never accepts a motion through a thin wall,
and every accepted path, densely resampled by the test, keeps clearance >= sigma_i."""

import numpy as np
import pytest
from planning_helpers import IndependentClearance, dense, goal_configs, robot, scene_of, wall_primitives

from robonav.limits import DEFAULT_LIMITS
from robonav.planning import SafetyMargins, build_planning_scene, check_samples, check_segment, plan, validate_path
from robonav.world.primitives import primitives_from_scene
from robonav.world.scenarios import generate_scenario


@pytest.fixture(scope="module")
def wall():
    r = robot()
    prims = wall_primitives()
    ps = build_planning_scene(prims, r, SafetyMargins(0.02))
    qa = goal_configs(ps, (0.38, 0.0, 0.08))[0]
    # 9 cm high beyond the wall (8 cm before the real 2F-85 and vision module: their fitted
    # primitives then come within sigma of the wall's top)
    qb = min(goal_configs(ps, (0.62, 0.0, 0.09)), key=lambda q: float(np.linalg.norm(q - qa)))
    return prims, ps, qa, qb


def _assert_keeps_sigma(ind: IndependentClearance, ps, Q):
    sig = ps.sigmas
    worst = np.inf
    for q in Q:
        d = ind.at(q)
        for oid, s in sig.items():
            assert d[oid] >= s - 1e-6, f"{oid}: {d[oid]:.4f} m < sigma {s:.4f} m"
            worst = min(worst, d[oid] - s)
        assert d["floor"] >= DEFAULT_LIMITS.floor_clearance_m - 1e-6
    return worst


def test_ca_rejects_the_straight_motion_through_a_1cm_wall(wall):
    prims, ps, qa, qb = wall
    assert ps.is_valid(qa) and ps.is_valid(qb)           # both ends are fine ...
    assert not check_segment(ps, qa, qb)                 # ... the motion is not
    assert not validate_path(ps, [qa, qb]).ok
    # a discrete check that samples only the ends accepts it; CA finds where it fails
    rep = validate_path(ps, [qa, qb])
    assert rep.reason in ("wall", "uncertified") and rep.failed_q is not None


@pytest.mark.parametrize("planner", ["RRTConnect", "BiTRRT", "PRM"])
def test_planned_path_never_crosses_the_wall(wall, planner):
    prims, ps, qa, qb = wall
    res = plan(qa, [qb], ps, time_budget=3.0, seed=0, planner=planner)
    assert res.ok, res.message
    assert not res.direct
    Q = dense(res.path, 0.002)
    ind = IndependentClearance(scene_of(prims))
    _assert_keeps_sigma(ind, ps, Q)
    # the tool went over the wall: it never is on the far side below the wall's top + sigma
    xs = np.array([ps.tcp_position(q) for q in Q[:: max(1, len(Q) // 400)]])
    crossing = np.flatnonzero(np.diff(np.sign(xs[:, 0] - 0.5)) != 0)
    assert len(crossing) >= 1
    assert np.all(xs[crossing, 2] > 0.15)


def test_accepted_s4_paths_keep_sigma_when_densely_resampled():
    sc = generate_scenario("S4", 1)
    prims = primitives_from_scene(sc)
    r = robot()
    ps = build_planning_scene(prims, r, SafetyMargins(0.025))
    ind = IndependentClearance(sc)
    checked = 0
    for gi in range(6):
        goals = goal_configs(ps, sc.goal(gi).position)
        if not goals:
            continue
        res = plan(r.home, goals, ps, time_budget=2.0, seed=gi, planner="RRTConnect", try_direct=False)
        assert res.status in ("exact", "timeout")
        if not res.ok:
            continue
        assert res.validation.ok
        _assert_keeps_sigma(ind, ps, dense(res.path, 0.003))
        checked += 1
    assert checked >= 4


def test_check_samples_certifies_between_samples(wall):
    """Two samples on either side of the wall: each valid, the interpolated motion is not."""
    prims, ps, qa, qb = wall
    Q = np.array([qa, qb])
    rep = check_samples(ps, Q, np.array([0.0, 0.002]))
    assert not rep.ok
    fine = np.array([qa + (qb - qa) * s for s in np.linspace(0, 1, 400)])
    assert not check_samples(ps, fine, np.arange(400) * 0.002).ok


def test_validation_report_fields(wall):
    prims, ps, qa, qb = wall
    ok = validate_path(ps, [qa, qa + 0.01])
    assert ok.ok and ok.n_states >= 1 and ok.failed_index is None
    bad = validate_path(ps, [qa, qb])
    assert not bad.ok and bad.failed_index == 0 and bad.reason in ("wall", "uncertified")


def test_a_fast_mover_far_away_does_not_block_a_close_pass_by_a_static_object(wall):
    """The timed check adds a mover's travel only to its own pairs: a trajectory that grazes the
    wall's inflation is certified with a fast mover far away with the same work as without it (the
    wall's pairs used to be charged the mover's travel too: twice the states at 0.8 m/s, and a
    close pass "uncertified"), and a mover predicted to drive into the arm's way still fails it."""
    from robonav.planning.timing import time_parameterize
    from robonav.planning.validation import ObstaclePrediction
    from robonav.world.primitives import Primitive

    prims, _, qa, qb = wall
    mover = Primitive(id="cart", label="cart", shape="cylinder", position=np.array([-0.9, -0.9, 0.0]), dims=(0.1, 0.4),
                      velocity=np.array([-0.8, 0.0, 0.0]))
    ps = build_planning_scene(prims + [mover], robot(), SafetyMargins(0.02))
    res = plan(qa, [qb], ps, time_budget=5.0, seed=1, planner="RRTConnect")
    assert res.ok, res.message
    traj = time_parameterize(res.path, robot(), 0.5, dt_s=0.002, scene=ps)
    static = check_samples(ps, traj.q, traj.t)
    assert static.ok
    i = ps.obstacles.index(next(o for o in ps.obstacles if o.primitive.id == "cart"))
    away = ObstaclePrediction(t0_s=0.0, positions0={i: np.array([-0.9, -0.9, 0.0])}, velocities={i: np.array([-0.8, 0.0, 0.0])})
    rep = check_samples(ps, traj.q, traj.t, away)
    assert rep.ok, rep.reason
    assert rep.n_states <= 1.05 * static.n_states, (rep.n_states, static.n_states)
    # the same mover predicted to cross the wall's top where the arm passes: rejected
    tcp_mid = ps.tcp_position(traj.q[len(traj.q) // 2])
    start = np.array([tcp_mid[0], tcp_mid[1] - 0.4 - traj.duration_s * 0.2, 0.0])
    into = ObstaclePrediction(t0_s=0.0, positions0={i: start}, velocities={i: np.array([0.0, 0.4, 0.0])})
    assert not check_samples(ps, traj.q, traj.t, into).ok
