"""Placing objects for the families of issue 11 (scenes the S1-S5 generator never makes).

``Layout`` collects a family's objects, refuses one whose footprint comes closer than a gap to
another (``fits``; stacked or supporting objects are added with ``force``), whose centroid the
camera does not see, or that comes within ``START_CLEARANCE_M`` of the robot at home; ``scene``
samples the goals (:func:`robonav.world.scene_tools.sample_goals`: each with an IK solution that
keeps the family's clearance from every object) and returns the ``Scene``.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.robot.model import load_robot
from robonav.world import workspace as ws
from robonav.world.scene import Scene
from robonav.world.scene_tools import ClearanceChecker, in_camera_view, make_object, sample_goals, spec_height
from robonav.world.scene_tools import spec_footprint_radius as footprint_radius

#: No object within this of the robot at home [m] (as S1-S5).
START_CLEARANCE_M = 0.05
#: Every family goal has an IK solution this far from every object [m].
GOAL_CLEARANCE_M = 0.02


def box_spec(oid: str, label: str, size, yaw: float = 0.0) -> dict:
    return dict(id=oid, label=label, shape="box", size=tuple(round(float(v), 3) for v in size), yaw=round(float(yaw), 3))


def cylinder_spec(oid: str, label: str, radius: float, height: float) -> dict:
    return dict(id=oid, label=label, shape="cylinder", radius=round(float(radius), 3), height=round(float(height), 3))


def sphere_spec(oid: str, label: str, radius: float) -> dict:
    return dict(id=oid, label=label, shape="sphere", radius=round(float(radius), 3))


def polar_xy(r: float, az: float) -> np.ndarray:
    return np.array([r * math.cos(az), r * math.sin(az)])


class Layout:
    """A family's objects under construction."""

    def __init__(self, name: str):
        self.name = name
        self.robot = load_robot()
        self.objects: list = []
        self._discs: list[tuple[np.ndarray, float, float, float]] = []   # xy, radius, bottom, top

    def next_id(self) -> str:
        return f"o{len(self.objects) + 1}"

    def _start_ok(self, obj) -> bool:
        return ClearanceChecker([obj], f"{self.name}_probe").clearance(self.robot.home) >= START_CLEARANCE_M

    def fits(self, spec: dict, xy, gap_m: float, z: float = 0.0) -> bool:
        """``spec`` standing at ``xy`` (bottom at ``z``) keeps ``gap_m`` from every object whose
        height range overlaps its own."""
        r, top = footprint_radius(spec), z + spec_height(spec)
        for c, rr, b, t in self._discs:
            if b < top and z < t and math.dist(xy, c) - r - rr < gap_m:
                return False
        return True

    def add(self, spec: dict, xy, *, gap_m: float = 0.03, z: float = 0.0, force: bool = False,
            visible: bool = True):
        """Add ``spec`` at ``xy`` (bottom at ``z``) if it fits (or ``force``), the camera sees its
        centroid (unless ``visible`` is False: objects meant to hide behind others) and it keeps
        clear of the robot at home; returns the object or None."""
        xy = np.asarray(xy, dtype=float)
        h = spec_height(spec)
        if not force and not self.fits(spec, xy, gap_m, z):
            return None
        if visible and not in_camera_view((xy[0], xy[1], z + h / 2)):
            return None
        if math.hypot(*xy) > ws.R_MAX_M + 0.25:
            return None
        obj = make_object(spec, xy, z=round(float(z), 4))
        if not self._start_ok(obj):
            return None
        self.objects.append(obj)
        self._discs.append((xy, footprint_radius(spec), z, z + h))
        return obj

    def scene(self, rng: np.random.Generator, seed: int, n_goals: int, clearance_m: float = GOAL_CLEARANCE_M) -> Scene:
        checker = ClearanceChecker(self.objects, f"{self.name}_goals")
        goals = sample_goals(rng, checker, self.robot, n_goals, clearance_m, f"{self.name} seed {seed}")
        return Scene(format="robonav-scene/1", name=f"{self.name.lower()}_seed{seed}", start="home", goals=goals,
                     objects=self.objects)
