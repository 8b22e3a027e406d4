"""Obstacles as geometric primitives: the hand-off type between perception and planning.

A :class:`Primitive` uses the scene file's geometry conventions (base frame, ``position`` = centre
of the bottom face, box ``size`` = full extents before ``yaw``, cylinder axis vertical) plus what
planning needs to inflate it: the perception uncertainty ``uncertainty_m`` (the lambda_i
contribution), the ``zone`` and, for a moving obstacle, its estimated ``velocity``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from robonav.world.scene import BoxObject, CylinderObject, Scene, SphereObject

Shape = Literal["box", "cylinder", "sphere"]
Zone = Literal["inside", "outside", "critical"]


@dataclass(frozen=True)
class Primitive:
    """One obstacle. ``dims``: box (sx, sy, sz) full extents; cylinder (radius, height);
    sphere (radius,). All metres; ``yaw`` rad about z (boxes); ``velocity`` m/s."""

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


def primitive_from_object(obj, t_exec: float = 0.0, zone: Zone = "inside") -> Primitive:
    """The true geometry of a scene object at execution time ``t_exec`` (ground truth)."""
    velocity = np.zeros(3)
    if obj.motion is not None and obj.motion.start_s <= t_exec < obj.motion.stop_s:
        velocity = np.array(obj.motion.velocity, dtype=float)
    common = dict(id=obj.id, label=obj.label, position=obj.position_at(t_exec), zone=zone, velocity=velocity)
    if isinstance(obj, BoxObject):
        return Primitive(shape="box", dims=tuple(obj.size), yaw=obj.yaw, **common)
    if isinstance(obj, CylinderObject):
        return Primitive(shape="cylinder", dims=(obj.radius, obj.height), **common)
    if isinstance(obj, SphereObject):
        return Primitive(shape="sphere", dims=(obj.radius,), **common)
    raise TypeError(type(obj).__name__)


def primitives_from_scene(scene: Scene, t_exec: float = 0.0) -> list[Primitive]:
    """Ground-truth primitives of every object (for the oracle path, tests and ablations only)."""
    return [primitive_from_object(o, t_exec) for o in scene.objects]
