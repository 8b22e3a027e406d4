"""Collision primitives fitted to link mesh vertices (used by ``gen_robot_mjcf.py``).

Every fit encloses all the vertices it is given (the maximum is taken over the convex hull's
vertices, which is where a convex distance peaks) and sizes are rounded *up* to 0.1 mm, so the
written primitives enclose the meshes' vertices exactly (0 mm outside, before float rounding).
Frames: all points and results are in the frame of the body that holds the mesh, metres.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from robonav.world.primitives import box_sdf, cylinder_sdf  # noqa: E402

ROUND_M = 1e-4


def read_stl(path: Path, scale: float = 1.0) -> np.ndarray:
    """Unique vertices (N, 3) of a binary STL file, times ``scale`` (robosuite's finger parts are mm)."""
    raw = Path(path).read_bytes()
    n = int.from_bytes(raw[80:84], "little")
    if len(raw) != 84 + 50 * n:
        raise ValueError(f"{path}: not a binary STL ({len(raw)} bytes for {n} triangles)")
    tri = np.frombuffer(raw[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return np.unique(tri["v"].reshape(-1, 3).astype(float), axis=0) * scale


def hull(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    return points[ConvexHull(points).vertices]


def _ceil(x: float) -> float:
    return float(np.ceil(x / ROUND_M - 1e-9) * ROUND_M)


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + np.outer(t, ab)), axis=1)


@dataclass(frozen=True)
class Fitted:
    """One collision primitive in its body's frame: ``kind`` capsule (``a``-``b`` segment,
    ``size = (radius,)``), box (centre ``pos``, rotation ``rot`` (3, 3), half extents ``size``) or
    cylinder (centre ``pos``, axis = body z, ``size = (radius, half height)``)."""

    kind: str
    size: tuple[float, ...]
    pos: np.ndarray = None
    rot: np.ndarray = None
    a: np.ndarray = None
    b: np.ndarray = None

    @property
    def volume(self) -> float:
        if self.kind == "capsule":
            r = self.size[0]
            return float(np.pi * r * r * np.linalg.norm(self.b - self.a) + 4 / 3 * np.pi * r ** 3)
        if self.kind == "box":
            return float(8 * np.prod(self.size))
        return float(2 * np.pi * self.size[0] ** 2 * self.size[1])

    def outside(self, points: np.ndarray) -> np.ndarray:
        """How far [m] each point (N, 3) lies outside (negative: inside)."""
        if self.kind == "capsule":
            return _segment_distance(points, self.a, self.b) - self.size[0]
        local = (points - self.pos) @ (self.rot if self.rot is not None else np.eye(3))
        if self.kind == "box":
            return box_sdf(local, np.asarray(self.size))
        return cylinder_sdf(np.hypot(local[:, 0], local[:, 1]), local[:, 2], *self.size)

    def xml(self) -> str:
        """MJCF attributes of the geom (type, size and placement in the body frame)."""
        f = lambda v: " ".join(f"{float(x):.6g}" for x in v)  # noqa: E731
        if self.kind == "capsule":
            return f'type="capsule" size="{self.size[0]:.4f}" fromto="{f(self.a)} {f(self.b)}"'
        x, y, z, w = Rotation.from_matrix(self.rot if self.rot is not None else np.eye(3)).as_quat()
        size = " ".join(f"{s:.4f}" for s in self.size)
        return f'type="{self.kind}" size="{size}" pos="{f(self.pos)}" quat="{f([w, x, y, z])}"'


def fit_capsule(points: np.ndarray, a0, b0, min_radius: float = 0.0) -> Fitted:
    """The capsule of least volume (Nelder-Mead on its segment's ends, from ``a0``-``b0``) whose
    radius is the largest vertex distance to the segment (at least ``min_radius``)."""
    h = hull(points)
    a0, b0 = np.asarray(a0, dtype=float), np.asarray(b0, dtype=float)

    def volume(x):
        a, b = x[:3], x[3:]
        r = _segment_distance(h, a, b).max()
        return np.pi * r * r * np.linalg.norm(b - a) + 4 / 3 * np.pi * r ** 3

    res = minimize(volume, np.concatenate([a0, b0]), method="Nelder-Mead",
                   options={"xatol": 1e-5, "fatol": 1e-10, "maxiter": 4000, "maxfev": 8000})
    a, b = res.x[:3], res.x[3:]
    return Fitted("capsule", (max(_ceil(_segment_distance(h, a, b).max()), min_radius),), a=a, b=b)


def fit_box(points: np.ndarray, step_deg: float = 1.0) -> Fitted:
    """The oriented box of least volume among rotations about each body axis in ``step_deg`` steps."""
    h = hull(points)
    best = None
    for axis in "xyz":
        for ang in np.arange(0.0, 90.0, step_deg):
            R = Rotation.from_euler(axis, ang, degrees=True).as_matrix()
            local = h @ R
            lo, hi = local.min(axis=0), local.max(axis=0)
            vol = float(np.prod(hi - lo))
            if best is None or vol < best[0]:
                best = (vol, R, lo, hi)
    _, R, lo, hi = best
    half = tuple(_ceil((u - v) / 2) for u, v in zip(hi, lo))
    return Fitted("box", half, pos=R @ ((lo + hi) / 2), rot=R)


def fit_cylinder_z(points: np.ndarray) -> Fitted:
    """The cylinder along the body z axis through the body origin's vertical that encloses the points."""
    lo, hi = points[:, 2].min(), points[:, 2].max()
    r = np.hypot(points[:, 0], points[:, 1]).max()
    return Fitted("cylinder", (_ceil(r), _ceil((hi - lo) / 2)), pos=np.array([0.0, 0.0, (lo + hi) / 2]))


def fit_best(points: np.ndarray, a0, b0) -> Fitted:
    """The smaller of the fitted capsule (from ``a0``-``b0``) and the fitted box."""
    return min(fit_capsule(points, a0, b0), fit_box(points), key=lambda f: f.volume)


def max_outside(fits: list[Fitted], points: np.ndarray) -> float:
    """Largest distance [m] of any point outside every one of ``fits``."""
    return float(np.min(np.stack([f.outside(points) for f in fits]), axis=0).max())
