"""The reachable workspace: one definition used by scenarios (goals, object placement) and by
perception (zones).

The workspace is an annular sector around the base's z axis, in the base frame:

* horizontal radius ``R_MIN_M <= r <= R_MAX_M`` (0.25 .. 0.80 m),
* azimuth ``|atan2(y, x)| <= AZIMUTH_MAX_RAD`` (90 deg: the half space in front of the base,
  x >= 0, where the fixed camera behind the robot looks),
* height ``0 <= z <= Z_MAX_M`` (0.60 m).

Goals (tool centre points) are drawn from the narrower *goal region* that the Gen3 reaches with
the default grasp orientation: r in [0.30, 0.75] m, z in [0.05, 0.40] m, same azimuths.

An object is *inside* the workspace when its footprint (the disc of its footprint radius around
its support point) overlaps the annular sector and its bottom is below ``Z_MAX_M``; otherwise it
is *outside*.
"""

from __future__ import annotations

import math

import numpy as np

R_MIN_M = 0.25
R_MAX_M = 0.80
AZIMUTH_MAX_RAD = math.radians(90.0)
Z_MAX_M = 0.60

GOAL_R_RANGE_M = (0.30, 0.75)
GOAL_Z_RANGE_M = (0.05, 0.40)


def polar(xy) -> tuple[float, float]:
    """Horizontal radius [m] and azimuth [rad] of a point (x, y, ...)."""
    return math.hypot(xy[0], xy[1]), math.atan2(xy[1], xy[0])


def point_in_workspace(p) -> bool:
    return bool(points_in_workspace(np.asarray(p, dtype=float)[None])[0])


def points_in_workspace(points: np.ndarray) -> np.ndarray:
    """(N,) bool: which base-frame points (N, 2) or (N, 3) [m] lie in the workspace (a point
    without z is at z = 0; NaN is outside)."""
    p = np.asarray(points, dtype=float).reshape(len(points), -1)
    r, az = np.hypot(p[:, 0], p[:, 1]), np.arctan2(p[:, 1], p[:, 0])
    z = p[:, 2] if p.shape[1] > 2 else np.zeros(len(p))
    return (R_MIN_M <= r) & (r <= R_MAX_M) & (np.abs(az) <= AZIMUTH_MAX_RAD) & (0.0 <= z) & (z <= Z_MAX_M)


def point_in_goal_region(p) -> bool:
    r, az = polar(p)
    return (GOAL_R_RANGE_M[0] <= r <= GOAL_R_RANGE_M[1] and abs(az) <= AZIMUTH_MAX_RAD
            and GOAL_Z_RANGE_M[0] <= p[2] <= GOAL_Z_RANGE_M[1])


def footprint_in_workspace(center_xy, footprint_radius: float, bottom_z: float = 0.0) -> bool:
    """True when a disc footprint overlaps the workspace sector (the *inside* zone test)."""
    if bottom_z > Z_MAX_M:
        return False
    r, az = polar(center_xy)
    if r + footprint_radius < R_MIN_M or r - footprint_radius > R_MAX_M:
        return False
    if abs(az) <= AZIMUTH_MAX_RAD:
        return True
    # beyond the azimuth edge: overlap if the disc reaches the boundary ray
    edge = math.copysign(AZIMUTH_MAX_RAD, az)
    ray = np.array([math.cos(edge), math.sin(edge)])
    c = np.asarray(center_xy[:2], dtype=float)
    t = float(np.clip(c @ ray, R_MIN_M, R_MAX_M))
    return float(np.linalg.norm(c - t * ray)) <= footprint_radius


def sample_goal(rng: np.random.Generator) -> np.ndarray:
    """A goal position [m] drawn uniformly (by area) from the goal region."""
    r_lo, r_hi = GOAL_R_RANGE_M
    r = math.sqrt(rng.uniform(r_lo**2, r_hi**2))
    az = rng.uniform(-AZIMUTH_MAX_RAD, AZIMUTH_MAX_RAD)
    z = rng.uniform(*GOAL_Z_RANGE_M)
    return np.array([r * math.cos(az), r * math.sin(az), z])
