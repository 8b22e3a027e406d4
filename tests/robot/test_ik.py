"""IK: solutions reach the goal, respect limits, are sorted by distance to the start."""

from __future__ import annotations

import numpy as np

from robonav.robot.kinematics import DEFAULT_TOOL_QUAT_WXYZ


def _angle(q1, q2):
    return 2 * np.arccos(min(1.0, abs(float(np.dot(q1, q2)))))


def test_ik_solutions_reach_goal_within_limits(kin, robot):
    rng = np.random.default_rng(11)
    for goal in [(0.36, 0.64, 0.10), (0.5, -0.2, 0.25), (0.45, 0.0, 0.05), (0.3, -0.5, 0.35)]:
        res = kin.ik(np.array(goal), rng=rng)
        assert res.reachable, goal
        dists = [np.linalg.norm(s - robot.home) for s in res.solutions]
        assert dists == sorted(dists)
        for s in res.solutions:
            pos, quat = kin.fk(s)
            assert np.linalg.norm(pos - goal) < 1e-3
            assert _angle(quat, DEFAULT_TOOL_QUAT_WXYZ) < 0.01
            assert robot.within_limits(s)


def test_ik_with_given_orientation(kin):
    target_quat = np.array([0.0, 1.0, 0.0, 0.0])  # tool straight down, fingers along y
    res = kin.ik(np.array([0.45, 0.1, 0.2]), quat_wxyz=target_quat, rng=np.random.default_rng(2))
    assert res.reachable
    pos, quat = kin.fk(res.solutions[0])
    assert np.linalg.norm(pos - [0.45, 0.1, 0.2]) < 1e-3 and _angle(quat, target_quat) < 0.01


def test_unreachable_goal_is_reported_not_raised(kin):
    res = kin.ik(np.array([1.6, 0.0, 0.2]), n_seeds=3, rng=np.random.default_rng(0))
    assert not res.reachable and res.solutions == [] and res.best_position_error_m > 0.3
