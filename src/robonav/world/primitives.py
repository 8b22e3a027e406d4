"""Obstacles as geometric primitives: the hand-off type between perception and planning.

A :class:`Primitive` uses the scene file's geometry conventions (base frame, ``position`` = centre
of the bottom face, box ``size`` = full extents before ``yaw``, cylinder axis vertical) plus what
planning needs to inflate it: the perception uncertainty ``uncertainty_m`` (the lambda_i
contribution), the ``zone`` and, for a moving obstacle, its estimated ``velocity``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np

from robonav.world.scene import BoxObject, CylinderObject, MeshObject, Scene, SphereObject

Shape = Literal["box", "cylinder", "sphere"]
Zone = Literal["inside", "outside", "critical"]
#: What an obstacle is: a perceived (or true) ``object``; ``occupied`` space measured by the depth
#: rays that no object explains; ``unknown`` space no ray has reached (perception's volumetric
#: belief, :mod:`robonav.perception.belief`).
Kind = Literal["object", "occupied", "unknown"]


@dataclass(frozen=True)
class Primitive:
    """One obstacle. ``dims``: box (sx, sy, sz) full extents; cylinder (radius, height);
    sphere (radius,). All metres; ``yaw`` rad about z (boxes); ``velocity`` m/s; ``kind``
    (:data:`Kind`) says whether it is an object or a piece of the volumetric belief; ``track_std_m``:
    see the field."""

    id: str
    label: str
    shape: Shape
    position: np.ndarray
    dims: tuple[float, ...]
    yaw: float = 0.0
    zone: Zone = "inside"
    uncertainty_m: float = 0.0
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    points: int = 0
    fit_residual_m: float = 0.0
    kind: Kind = "object"
    #: set by a moving-obstacle tracker: ``position`` is then the centre of the obstacle's predicted
    #: sweep over the margins' horizon (estimate + velocity x horizon / 2) and this is the 1-sigma
    #: horizontal position uncertainty [m] at the horizon; None: not tracked (speed x horizon rule)
    track_std_m: float | None = None

    def __post_init__(self):
        expected = {"box": 3, "cylinder": 2, "sphere": 1}[self.shape]
        if len(self.dims) != expected or min(self.dims) <= 0:
            raise ValueError(f"primitive {self.id}: {self.shape} needs {expected} positive dims, got {self.dims}")

    @property
    def height(self) -> float:
        return {"box": lambda d: d[2], "cylinder": lambda d: d[1], "sphere": lambda d: 2 * d[0]}[self.shape](self.dims)

    @property
    def centroid(self) -> np.ndarray:
        return np.asarray(self.position, dtype=float) + np.array([0.0, 0.0, self.height / 2])

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.velocity))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance [m] from base-frame ``points`` (N, 3) to this primitive (negative inside)."""
        return primitive_sdf(points, self.shape, self.position, self.dims, self.yaw)


# ----------------------------------------------------------------------------- signed distances
def box_sdf(local: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points (N, 3) in a box's centred frame to the box with half extents (3,)."""
    q = np.abs(local) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def cylinder_sdf(rho: np.ndarray, hz: np.ndarray, radius: float, half_height: float) -> np.ndarray:
    """Signed distance [m] to a vertical cylinder; ``rho`` radial distance, ``hz`` height from its middle."""
    q = np.stack([rho - radius, np.abs(hz) - half_height], axis=-1)
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def primitive_sdf(points: np.ndarray, shape: str, position, dims, yaw: float = 0.0) -> np.ndarray:
    """Exact signed distance [m] from base-frame points (N, 3) to a primitive given scene-file
    style (``position`` = centre of the bottom face, box ``dims`` = full extents, ``yaw`` about z)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(position, dtype=float)
    if shape == "box":
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.column_stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1], p[:, 2] - dims[2] / 2])
        return box_sdf(local, np.asarray(dims, dtype=float) / 2)
    if shape == "cylinder":
        r, h = dims
        return cylinder_sdf(np.hypot(p[:, 0], p[:, 1]), p[:, 2] - h / 2, r, h / 2)
    if shape == "sphere":
        r = dims[0]
        return np.linalg.norm(p - np.array([0.0, 0.0, r]), axis=1) - r
    raise ValueError(f"unknown shape {shape!r}")


def obstacle_distance(points: np.ndarray, prims: Sequence[Primitive]) -> np.ndarray:
    """Signed distance [m] from each point (N, 3) to the nearest primitive (inf when there is none)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if not prims:
        return np.full(len(points), np.inf)
    return np.min(np.stack([p.signed_distance(points) for p in prims]), axis=0)


def primitive_from_object(obj, t_exec: float = 0.0, zone: Zone = "inside") -> Primitive:
    """The true geometry of a scene object at execution time ``t_exec`` (ground truth; a mesh
    object: its axis-aligned bounding box, which encloses it)."""
    velocity = obj.velocity_at(t_exec)
    common = dict(id=obj.id, label=obj.label, position=obj.position_at(t_exec), zone=zone, velocity=velocity)
    if isinstance(obj, BoxObject):
        return Primitive(shape="box", dims=tuple(obj.size), yaw=obj.yaw, **common)
    if isinstance(obj, CylinderObject):
        return Primitive(shape="cylinder", dims=(obj.radius, obj.height), **common)
    if isinstance(obj, SphereObject):
        return Primitive(shape="sphere", dims=(obj.radius,), **common)
    if isinstance(obj, MeshObject):
        v = obj.placement.local_vertices
        return Primitive(shape="box", dims=tuple(float(x) for x in v.max(axis=0) - v.min(axis=0)), **common)
    raise TypeError(type(obj).__name__)


def primitives_from_scene(scene: Scene, t_exec: float = 0.0) -> list[Primitive]:
    """Ground-truth primitives of every object (for the oracle path, tests and ablations only)."""
    return [primitive_from_object(o, t_exec) for o in scene.objects]
