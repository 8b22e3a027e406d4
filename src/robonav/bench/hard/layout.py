"""Building blocks of the hard planning problems: a placement frame on the floor, boxes in it,
TCP targets and their orientations.

A :class:`Placement` is a frame standing on the floor (z = 0) of the robot's base frame: origin
``origin_xy`` [m], local x axis ``u`` at azimuth ``yaw`` [rad] (pointing away from the robot for
furniture that faces it), local y axis ``v`` = z x u, local z = base z. Furniture is described in
that frame (a shelf's front face at local x = 0, its back at x = depth) and becomes
:class:`robonav.world.primitives.Primitive` boxes yawed by ``yaw``.

A :class:`Target` is a TCP pose in the base frame: position (3,) [m] and orientation (wxyz);
its IK solutions are a problem's goal (or start) configurations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from robonav.world.primitives import Primitive


@dataclass(frozen=True)
class Target:
    """A TCP pose: ``position`` (3,) [m] and ``quat_wxyz`` (4,) in the base frame; ``label`` names
    where it is (e.g. ``"shelf 1"``)."""

    label: str
    position: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]


@dataclass(frozen=True)
class Layout:
    """A generated scene: the obstacles and the TCP targets, and the queries between them.

    ``queries``: (start, goal) pairs; each side is a target index or a keyframe name (``"home"``,
    ``"retract"``: the robot's configurations of that name)."""

    primitives: tuple[Primitive, ...]
    targets: tuple[Target, ...]
    queries: tuple[tuple[int | str, int | str], ...]
    notes: dict = field(default_factory=dict)


def quat_from_axes(x_axis, y_axis, z_axis) -> tuple[float, float, float, float]:
    """wxyz quaternion of the rotation whose columns are the (orthonormal) tool axes."""
    R = np.column_stack([x_axis, y_axis, z_axis]).astype(float)
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError("tool axes must be right-handed and orthonormal")
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(-1))
    return tuple(float(v) for v in q)


def horizontal_approach(azimuth_rad: float, pitch_down_rad: float = 0.0, fingers_vertical: bool = False):
    """Tool orientation pointing horizontally along ``azimuth_rad`` (tilted down by ``pitch_down_rad``);
    fingers open horizontally (default) or vertically. The fingers open along the tool x axis
    (the 2F-85 mounted as Kinova mounts it)."""
    c, s = math.cos(azimuth_rad), math.sin(azimuth_rad)
    cp, sp = math.cos(pitch_down_rad), math.sin(pitch_down_rad)
    z = np.array([c * cp, s * cp, -sp])
    side = np.array([-s, c, 0.0])              # horizontal, perpendicular to the approach
    up = np.cross(z, side)                     # perpendicular to both, pointing up
    x = up if fingers_vertical else side
    return quat_from_axes(x, np.cross(z, x), z)


def downward_approach(fingers_azimuth_rad: float, lean_rad: float = 0.0):
    """Tool pointing down, fingers opening along the horizontal direction ``fingers_azimuth_rad``,
    leaning by ``lean_rad`` in the plane of the fingers (the tool tip towards +fingers); the
    fingers open along the tool x axis."""
    c, s = math.cos(fingers_azimuth_rad), math.sin(fingers_azimuth_rad)
    f = np.array([c, s, 0.0])
    cl, sl = math.cos(lean_rad), math.sin(lean_rad)
    z = np.array([0.0, 0.0, -cl]) + sl * f
    x = cl * f + sl * np.array([0.0, 0.0, 1.0])
    return quat_from_axes(x, np.cross(z, x), z)


@dataclass(frozen=True)
class Placement:
    """A frame on the floor: ``origin_xy`` [m], local x along azimuth ``yaw`` [rad]."""

    origin_xy: tuple[float, float]
    yaw: float

    @classmethod
    def facing_robot(cls, distance_m: float, azimuth_rad: float) -> "Placement":
        """Local x points away from the base along ``azimuth_rad``; origin ``distance_m`` from the base."""
        return cls((distance_m * math.cos(azimuth_rad), distance_m * math.sin(azimuth_rad)), azimuth_rad)

    @property
    def u(self) -> np.ndarray:
        return np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0])

    @property
    def v(self) -> np.ndarray:
        return np.array([-math.sin(self.yaw), math.cos(self.yaw), 0.0])

    def point(self, local) -> np.ndarray:
        """Base-frame point [m] of local coordinates (x, y, z)."""
        x, y, z = (float(a) for a in local)
        o = np.array([self.origin_xy[0], self.origin_xy[1], 0.0])
        return o + x * self.u + y * self.v + np.array([0.0, 0.0, z])

    def box(self, pid: str, label: str, lo, hi) -> Primitive:
        """The box spanning local ``lo`` .. ``hi`` (3,) [m] (edges along u, v, z)."""
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        if np.any(hi - lo <= 0):
            raise ValueError(f"box {pid}: empty extent {lo} .. {hi}")
        c = self.point(0.5 * (lo + hi))
        size = hi - lo
        return Primitive(id=pid, label=label, shape="box", position=np.array([c[0], c[1], lo[2]]),
                         dims=tuple(round(float(v), 4) for v in size), yaw=float(self.yaw))

    def target(self, label: str, local, quat_wxyz) -> Target:
        p = self.point(local)
        return Target(label, tuple(round(float(v), 4) for v in p), tuple(float(v) for v in quat_wxyz))


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def side_sign(rng: np.random.Generator) -> float:
    """+1 (left of the robot) or -1 (right), at random."""
    return 1.0 if rng.random() < 0.5 else -1.0
