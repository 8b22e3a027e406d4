"""When a predicted moving-obstacle crossing has passed: how long a wait should last.

A tracker reports each moving obstacle at the centre of its predicted sweep over the margins'
horizon, with its velocity and inflation (:mod:`robonav.execution.tracking`). Under the same
constant-velocity prediction, :func:`crossing_clear_s` finds the first time at which every mover's
inflated footprint is out of the arm's *corridor* -- the floor-plane segments from the base axis to
the goal and to the tool where it stands, widened by ``ARM_CORRIDOR_M`` -- and stays out (the
distance from a point moving on a line to a convex set is convex in time, so once it grows past
the threshold it never comes back). All in the base frame [m], times from now [s].

It judges the floor plane only and the arm by a corridor, not by its links: it sizes a wait, and the
wait's end is judged again by perception and planning like any other start.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from robonav.perception.zones import footprint_radius
from robonav.world.primitives import Primitive

#: half-width [m] of the arm's corridor: a Gen3 link's radius and the gripper's half-width, about
ARM_CORRIDOR_M = 0.12
#: time step [s] of the prediction grid
STEP_S = 0.1
#: a tracked obstacle slower than this [m/s] is at rest: waiting does not move it
MIN_SPEED_MPS = 0.02


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``points`` (N, 2) to the segment ``a``-``b`` (2,)."""
    ab = b - a
    s = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def crossing_clear_s(tracked: Sequence[Primitive], goal_xy, tool_xy, sigma: Callable[[Primitive], float],
                     max_s: float, base_xy=(0.0, 0.0)) -> float | None:
    """Seconds from now until every moving obstacle of ``tracked`` (speed above ``MIN_SPEED_MPS``)
    is predicted clear of the arm's corridor to ``goal_xy`` and ``tool_xy`` (2,) [m] for good: its
    footprint radius + ``sigma(p)`` (its inflation [m]) + ``ARM_CORRIDOR_M`` from both segments.
    0.0 when none is in it now or later; None when some mover is still in it at ``max_s`` (the
    crossing does not end within the longest wait)."""
    base = np.asarray(base_xy, dtype=float)
    segs = [(base, np.asarray(goal_xy, dtype=float)[:2]), (base, np.asarray(tool_xy, dtype=float)[:2])]
    # far enough ahead that a mover still closing in at max_s is seen to be
    t = np.arange(0.0, 2.0 * max_s + STEP_S, STEP_S)
    clear_at = 0.0
    for p in tracked:
        v = np.asarray(p.velocity, dtype=float)[:2]
        if float(np.hypot(*v)) <= MIN_SPEED_MPS:
            continue
        xy = np.asarray(p.position, dtype=float)[:2] + t[:, None] * v
        d = np.min([_segment_distance(xy, a, b) for a, b in segs], axis=0)
        inside = d <= footprint_radius(p.shape, p.dims) + sigma(p) + ARM_CORRIDOR_M
        if not inside.any():
            continue
        last = int(np.flatnonzero(inside)[-1])
        clear_at = max(clear_at, float(t[last]) + STEP_S)
    return clear_at if clear_at <= max_s else None
