"""The support plane (floor / table): RANSAC plane fit to the depth points, then least squares.

Model: unit normal ``n`` (pointing up) and offset ``d`` with ``n . p + d = 0`` on the plane, so
``n . p + d`` is a point's height above it [m]. The search is restricted to planes whose normal is
within ``max_tilt_rad`` of the base frame's +z (the camera is calibrated; this is PCL's
``SACMODEL_PERPENDICULAR_PLANE``) and to points below ``max_height_m`` (a table top or the floor,
not a shelf). Scoring is MSAC (truncated squared residuals), with the inlier threshold growing
with range like the sensor noise. The fit is vectorised: all hypotheses are scored in one matrix
product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Plane:
    """``normal`` (3,) unit, up; ``offset`` [m]: height(p) = normal . p + offset."""

    normal: np.ndarray
    offset: float
    inliers: int
    rms_m: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed height [m] of points (..., 3) above the plane."""
        return points @ self.normal + self.offset

    def z_at(self, x, y) -> np.ndarray:
        """Base-frame z [m] of the plane at (x, y)."""
        n = self.normal
        return -(self.offset + n[0] * np.asarray(x) + n[1] * np.asarray(y)) / n[2]

    @property
    def tilt_rad(self) -> float:
        return float(np.arccos(np.clip(self.normal[2], -1.0, 1.0)))


#: The calibrated floor (z = 0), used when too few points support a fitted plane.
NOMINAL_FLOOR = Plane(np.array([0.0, 0.0, 1.0]), 0.0, 0, 0.0)


def fit_floor(points: np.ndarray, sigma_m: np.ndarray, rng: np.random.Generator, *,
              n_hypotheses: int = 120, n_sample: int = 2000, max_tilt_rad: float = np.deg2rad(10.0),
              max_height_m: float = 0.30, min_inliers: int = 500) -> Plane | None:
    """RANSAC/MSAC plane fit. ``points`` (N, 3) [m] base frame, ``sigma_m`` (N,) per-point depth
    noise [m] (sets the inlier threshold). Returns None when no plane has ``min_inliers`` support."""
    points = np.asarray(points, dtype=np.float64)
    sigma_m = np.asarray(sigma_m, dtype=np.float64)
    keep = np.abs(points[:, 2]) < max_height_m
    pts, sig = points[keep], sigma_m[keep]
    if len(pts) < max(min_inliers, 3):
        return None
    idx = rng.choice(len(pts), size=min(n_sample, len(pts)), replace=False)
    sp, ss = pts[idx], sig[idx]
    thr = np.maximum(0.006, 2.5 * ss)  # inlier band [m]

    tri = rng.integers(0, len(sp), size=(n_hypotheses, 3))
    a, b, c = sp[tri[:, 0]], sp[tri[:, 1]], sp[tri[:, 2]]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-9
    n[ok] /= norm[ok, None]
    n *= np.sign(n[:, 2:3] + 1e-12)
    ok &= n[:, 2] >= np.cos(max_tilt_rad)
    if not ok.any():
        return None
    n, a = n[ok], a[ok]
    off = -np.einsum("ij,ij->i", n, a)
    res = np.abs(sp @ n.T + off[None, :])                      # (S, H)
    cost = np.minimum(res, thr[:, None]) ** 2 / thr[:, None] ** 2
    best = int(np.argmin(cost.sum(axis=0)))

    # least-squares refinement on the inliers of the best hypothesis (a larger random subset)
    if len(pts) > 8000:
        sub = rng.choice(len(pts), size=8000, replace=False)
        pts, sig = pts[sub], sig[sub]
    nb, ob = n[best], off[best]
    for _ in range(2):
        r = np.abs(pts @ nb + ob)
        inl = r < np.maximum(0.006, 2.5 * sig)
        if inl.sum() < min_inliers:
            return None
        q = pts[inl]
        centre = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - centre, full_matrices=False)
        nb = vt[-1] * np.sign(vt[-1][2] + 1e-12)
        if nb[2] < np.cos(max_tilt_rad):
            return None
        ob = -float(nb @ centre)
    r = pts @ nb + ob
    inl = np.abs(r) < np.maximum(0.006, 2.5 * sig)
    return Plane(nb, ob, int(inl.sum()), float(np.sqrt(np.mean(r[inl] ** 2))))
