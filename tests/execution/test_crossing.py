"""How long a wait lasts: until the tracked movers are predicted out of the arm's corridor for good."""

from __future__ import annotations

import numpy as np
import pytest

from robonav.execution.crossing import ARM_CORRIDOR_M, STEP_S, crossing_clear_s
from robonav.world.primitives import Primitive

GOAL = np.array([0.0, 0.6])
TOOL = np.array([0.4, 0.0])


def mover(xy, v, r=0.05):
    return Primitive(id="m", label="ball", shape="cylinder", position=np.array([*xy, 0.0]), dims=(r, 0.2),
                     velocity=np.array([*v, 0.0]))


def sigma(p):
    return 0.04


def test_a_mover_crossing_the_goal_corridor_is_waited_out_until_it_is_past():
    # crossing the base-to-goal segment (x = 0, y in [0, 0.6]) along +x at 0.1 m/s from x = -0.5
    m = mover((-0.5, 0.3), (0.1, 0.0))
    t = crossing_clear_s([m], GOAL, TOOL, sigma, max_s=20.0)
    thr = 0.05 + 0.04 + ARM_CORRIDOR_M
    # it leaves the corridor when x > thr (the tool segment runs along y = 0, farther below)
    assert t == pytest.approx((0.5 + thr) / 0.1, abs=2 * STEP_S)
    # and that is the first time at which it is out for good
    x = -0.5 + 0.1 * t
    assert x >= thr - 1e-9


def test_movers_going_away_or_at_rest_or_passing_wide_need_no_wait():
    away = mover((-0.5, 0.3), (-0.1, 0.0))
    rest = mover((0.0, 0.3), (0.0, 0.005))       # in the corridor, but waiting does not move it
    wide = mover((-0.5, 1.2), (0.1, 0.0))        # passes 0.6 m beyond the goal
    assert crossing_clear_s([away, rest, wide], GOAL, TOOL, sigma, max_s=5.0) == 0.0


def test_a_crossing_longer_than_the_longest_wait_says_so():
    slow = mover((-0.5, 0.3), (0.03, 0.0))
    assert crossing_clear_s([slow], GOAL, TOOL, sigma, max_s=5.0) is None
    # the slowest of several decides
    fast = mover((-0.5, 0.3), (0.2, 0.0))
    t_fast = crossing_clear_s([fast], GOAL, TOOL, sigma, max_s=20.0)
    assert crossing_clear_s([fast, slow], GOAL, TOOL, sigma, max_s=30.0) > t_fast


def test_a_mover_heading_into_the_tool_counts_too():
    # coming down toward the tool's segment (y = 0, x in [0, 0.4]) and across it
    m = mover((0.3, 0.5), (0.0, -0.2))
    t = crossing_clear_s([m], np.array([-0.6, 0.0]), TOOL, sigma, max_s=20.0)
    assert t is not None and t > 0.5 / 0.2
