"""Time parameterisation: limits at every sample, rest to rest, near the time optimum, certified blends."""

import numpy as np
import pytest
from planning_helpers import IndependentClearance, goal_configs, robot, scene_of, wall_primitives

from robonav.planning import (SafetyMargins, build_planning_scene, check_samples, limit_violation, plan,
                              time_parameterize)
from robonav.planning.timing import rest_to_rest_min_time


def _paths():
    r = robot()
    rng = np.random.default_rng(5)
    out = []
    for n in (2, 3, 5):
        P = [r.home]
        for _ in range(n - 1):
            P.append(np.clip(P[-1] + rng.normal(scale=0.5, size=7), r.q_lower * 0.9, r.q_upper * 0.9))
        out.append(P)
    return out


@pytest.mark.parametrize("scale", [1.0, 0.5, 0.2])
@pytest.mark.parametrize("k", [0, 1, 2])
def test_limits_hold_at_every_sample(scale, k):
    r = robot()
    P = _paths()[k]
    ps = build_planning_scene([], r)
    tr = time_parameterize(P, r, scale, dt_s=0.002, scene=ps)
    v = limit_violation(tr)
    assert v["velocity"] <= 1.0 + 1e-9 and v["acceleration"] <= 1.0 + 1e-9
    # the test's own finite differences of the sampled positions
    dt = np.diff(tr.t)
    qd = np.diff(tr.q, axis=0) / dt[:, None]
    assert np.all(np.abs(qd) <= tr.v_limit * (1 + 1e-3))
    qdd = np.diff(qd, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    assert np.all(np.abs(qdd) <= tr.a_limit * 1.02)
    assert np.allclose(tr.v_limit, r.v_max * scale) and np.allclose(tr.a_limit, r.a_max * scale)
    # rest to rest, exact end points, control-rate sampling
    assert np.allclose(tr.q[0], P[0]) and np.allclose(tr.q[-1], P[-1])
    assert np.allclose(tr.qd[0], 0) and np.allclose(tr.qd[-1], 0)
    assert np.allclose(dt[:-1], 0.002)
    # near the optimum of this path, never faster than the per-joint bound
    assert tr.duration_s >= tr.lower_bound_s - 1e-9
    assert tr.optimality_ratio <= 1.1


def test_single_segment_matches_the_analytic_optimum():
    r = robot()
    q0 = r.home
    q1 = q0 + np.array([1.0, 0, 0, 0, 0, 0, 0])
    tr = time_parameterize([q0, q1], r, 1.0)
    t_opt = rest_to_rest_min_time(1.0, r.v_max[0], r.a_max[0])
    assert tr.time_optimal_s == pytest.approx(t_opt, rel=1e-3)
    assert tr.lower_bound_s == pytest.approx(t_opt, rel=1e-9)
    assert tr.duration_s <= 1.05 * t_opt


def test_blended_trajectory_stays_certified_next_to_a_wall():
    """The corner blends are validated: the timed trajectory of a path around the 1 cm wall
    passes the control-step check and the test's own exact distance check."""
    r = robot()
    prims = wall_primitives()
    ps = build_planning_scene(prims, r, SafetyMargins(0.02))
    qa = goal_configs(ps, (0.38, 0.0, 0.08))[0]
    # 9 cm high beyond the wall (8 cm before the real 2F-85 and vision module: their fitted
    # primitives then come within sigma of the wall's top)
    qb = min(goal_configs(ps, (0.62, 0.0, 0.09)), key=lambda q: float(np.linalg.norm(q - qa)))
    res = plan(qa, [qb], ps, time_budget=3.0, seed=0)
    assert res.ok and len(res.path) >= 3
    tr = time_parameterize(res.path, r, 1.0, scene=ps)
    assert check_samples(ps, tr.q, tr.t).ok
    ind = IndependentClearance(scene_of(prims))
    for q in tr.q[::3]:
        assert ind.at(q)["wall"] >= ps.sigmas["wall"] - 1e-6
