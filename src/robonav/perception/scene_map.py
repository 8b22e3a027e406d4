"""What the robot knows after one or more views: fused detections plus the volumetric belief.

The views of an episode are fused into one :class:`robonav.perception.occupancy.OccupancyMap`
(perceive each frame with ``occupancy=scene_map.occupancy``; :meth:`SceneMap.perceive_world` does
it). After each view (:meth:`update`, a :class:`robonav.perception.pipeline.Perception` taken with
the arm at ``q``):

* an object detected again (support centres within ``SAME_OBJECT_M``, or one's centre inside the
  other's footprint) keeps the estimate from the view that saw more of its points: the arm may
  cover part of it now;
* objects detected now replace what was known of their surroundings;
* a detection of this view whose measured points lie (all but ``1 - FRAGMENT_INSIDE`` of them)
  within the uncertainty of another planned object seen with more points is a piece of that
  object, cut out of it in the image by something in front (the arm across a tall box leaves its
  top and its foot as two segments), and is dropped: fitted on its own, such a piece is completed
  into a block of the unseen space behind it (GAPS seed 2 #1: a box's foot became a 24 cm block
  beside the goal). Nothing measured is lost -- its points are inside what planning avoids around
  the other object -- and the space its completion filled is unknown space again, boxed as such;
* an object detected in an earlier view and not now is kept while the map has not seen its
  centre free (the arm moved in front of it, it did not vanish), or when it lies within
  ``ARM_NEAR_M`` of the robot;
* an object whose primitive is mostly space the map has seen free and this view sees through (a
  shelf: its sides, its board, the objects on it and the gap under it, enclosed by one box;
  :func:`robonav.perception.belief.hollow`; where the arm hides it from this view, as an earlier
  view judged it) stays in the scene report but is planned as the map's cells: it explains no
  cell of the belief;
* the rest of the belief (:func:`robonav.perception.belief.belief_obstacles`): occupied cells no
  (planned) object explains, and the unknown space of the fused map within the union of the
  views' fields of view -- the arm's shadow (which a view from elsewhere reveals: ``observe``), the shadows
  objects cast from the fixed camera (which no view of that camera reveals), the inside of what
  was not seen.

``obstacles`` = known objects (but the hollow ones) + occupied boxes + unknown boxes: what
planning must avoid.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from robonav.perception.belief import belief_obstacles, hollow, in_view, robot_shadow
from robonav.perception.occupancy import FREE, UNKNOWN, OccupancyMap
from robonav.perception.pipeline import perceive_world
from robonav.perception.robot_volume import RobotVolume
from robonav.perception.zones import footprint_radius
from robonav.sensing.camera import backproject
from robonav.world.primitives import Primitive

#: Two detections in different views are the same object when their support centres are this close [m].
SAME_OBJECT_M = 0.06
#: An object of an earlier view that no current detection matches is kept when it lies this close
#: to the robot [m]: an arm next to an object hides or cuts it in the image (it may vanish or come
#: back as a smaller, misplaced fit), and what the arm stands next to has not moved away (static
#: objects; moving ones are tracked by TPEM).
ARM_NEAR_M = 0.10
#: A detection is a fragment of another object when at least this fraction of its measured points
#: lies within that object's ``uncertainty_m`` (see the module docstring).
FRAGMENT_INSIDE = 0.98
#: Measured points lie within this of their own fit's bounding sphere [m] (a bound, not a tolerance:
#: it only skips the objects that cannot hold them).
FRAGMENT_SLACK_M = 0.05
#: Id prefix of an object kept from an earlier view (``k<view>_<id>``): not measured in the latest one.
KEPT_PREFIX = "k"
#: Which unknown space planning avoids: ``all`` of it, or only what some view had behind the robot.
SHADOW_POLICIES = ("all", "robot")


class SceneMap:
    """``robot``: the robot model (default: the project's); ``unknown_space=False`` plans around
    objects and measured occupied space only (an ablation). ``robot_shadow``: the union of the
    views' cells behind the robot, kept only with ``shadows="robot"`` (None otherwise)."""

    def __init__(self, robot=None, unknown_space: bool = True, shadows: str = "all"):
        if shadows not in SHADOW_POLICIES:
            raise ValueError(f"shadows: {shadows!r} (valid: {', '.join(SHADOW_POLICIES)})")
        self.robot = robot
        self.unknown_space = bool(unknown_space)
        self.shadows = shadows
        self.robot_shadow: np.ndarray | None = None
        self.occupancy = OccupancyMap(robot)
        self.view_mask: np.ndarray | None = None
        self.objects: list[Primitive] = []
        self.hollow: list[Primitive] = []
        self.occupied: list[Primitive] = []
        self.unknown: list[Primitive] = []
        self.views = 0
        self.timings: dict[str, float] = {}

    def perceive_world(self, world, q, goal, **kw):
        """``robonav.perception.perceive_world`` fused into this map, then :meth:`update`; returns
        the perception."""
        p = perceive_world(world, q, goal, occupancy=self.occupancy, **kw)
        self.update(p, q)
        return p

    def forget(self, ids) -> list[str]:
        """Objects of earlier views (ids of :attr:`objects`) that a tracker saw move: their estimates
        are of where they were, so they are dropped, and the map's cells in and around them are
        unknown again (:meth:`OccupancyMap.forget`) until a view labels them afresh. (Kept, such a
        copy stood in the planning scene beside the tracked object itself: the map had not yet seen
        its old place free, and the arm, next to it, hid it.) Returns the ids dropped."""
        ids = set(ids)
        gone = [o for o in self.objects if o.id in ids]
        if gone:
            self.objects = [o for o in self.objects if o.id not in ids]
            self.occupancy.forget(gone)
        return [o.id for o in gone]

    def _near_robot(self, o: Primitive, vol: RobotVolume) -> bool:
        """Any of 27 points of ``o``'s bounding cylinder (centre, edges; bottom, middle, top) lies
        within ``ARM_NEAR_M`` of the robot."""
        r = max(o.dims[0], o.dims[1]) / 2 if o.shape == "box" else o.dims[0]
        c = np.asarray(o.position, dtype=float)
        pts = np.array([c + (dx, dy, dz) for dx in (-r, 0.0, r) for dy in (-r, 0.0, r) for dz in (0.0, 0.5 * o.height, o.height)])
        return float(np.min(vol.sdf(pts))) < ARM_NEAR_M

    def update(self, perception, q) -> list[Primitive]:
        """Fuse one view (perceived into this map, or the first view of a fresh map); returns the
        obstacles for planning."""
        if perception.occupancy is not self.occupancy:
            if self.views or perception.occupancy is None:
                raise ValueError("SceneMap.update: perceive the frame with occupancy=scene_map.occupancy")
            self.occupancy = perception.occupancy          # the first view's own map becomes ours
        t0, c0 = time.perf_counter(), time.process_time()
        grid = perception.grid
        f = perception.frame
        seen = in_view(grid, f.intrinsics, f.T_base_cam)
        self.view_mask = seen if self.view_mask is None else (self.view_mask | seen)
        if self.shadows == "robot":      # the robot's shadows are only kept for the policy that uses them
            rs = robot_shadow(grid, f.intrinsics, f.T_base_cam, perception.self_mask.robot,
                              perception.self_mask.robot_depth_m)
            self.robot_shadow = rs if self.robot_shadow is None else (self.robot_shadow | rs)
        vol = RobotVolume(self.robot, np.asarray(q, float))
        current = list(perception.primitives)
        measured = set(range(len(current)))       # detections holding this view's own fit
        kept = []
        for o in self.objects:
            match = next((i for i, c in enumerate(current) if _same_object(o, c)), None)
            if match is not None:
                # seen again: keep the view that saw more of it (the arm may cover part of it now)
                if o.points > current[match].points:
                    current[match] = replace(o, id=current[match].id)
                    measured.discard(match)
                continue
            if grid.label_at(o.centroid[None])[0] != FREE or self._near_robot(o, vol):
                kept.append(o if is_kept(o) else replace(o, id=f"{KEPT_PREFIX}{self.views}_{o.id}"))
        self.objects = current + kept
        before, self.hollow = self.hollow, []
        for o in self.objects:
            h = hollow(grid, o, f, perception.robot_mask)
            if h is None:   # this view cannot tell (the arm in front of it): as an earlier view judged it
                h = any(_same_object(o, b) for b in before)
            if h:
                self.hollow.append(o)
        pieces = self._fragments(perception, measured)
        if pieces:
            self.objects = [o for o in self.objects if o.id not in pieces]
            self.hollow = [o for o in self.hollow if o.id not in pieces]
        self.occupied, self.unknown = belief_obstacles(grid, self.planned_objects, self.view_mask,
                                                       vol, unknown=self.unknown_space,
                                                       shadow_mask=self.robot_shadow if self.shadows == "robot" else None)
        self.views += 1
        self.timings["belief"] = time.perf_counter() - t0
        self.timings["belief_cpu"] = time.process_time() - c0
        return self.obstacles

    def _fragments(self, perception, measured: set[int]) -> set[str]:
        """Ids of this view's detections (indices ``measured`` into ``perception.primitives``) that
        are pieces of another planned object seen with more points (see the module docstring)."""
        planned = self.planned_objects
        f = perception.frame
        pieces: set[str] = set()
        for i in sorted(measured, key=lambda i: (perception.primitives[i].points, i)):
            c = perception.primitives[i]
            # objects that could hold its points: those within reach of its bounding sphere
            reach = np.hypot(footprint_radius(c.shape, c.dims), c.height / 2) + FRAGMENT_SLACK_M
            others = [o for o in planned if o.id != c.id and o.id not in pieces and o.points > c.points
                      and float(o.signed_distance(c.centroid[None])[0]) <= reach + o.uncertainty_m]
            if not others:
                continue
            pts = backproject(f.depth_m, f.intrinsics, f.T_base_cam, mask=perception.instance_mask == i)
            if not len(pts):
                continue
            if any(np.mean(o.signed_distance(pts) <= o.uncertainty_m) >= FRAGMENT_INSIDE for o in others):
                pieces.add(c.id)
        return pieces

    @property
    def planned_objects(self) -> list[Primitive]:
        """The objects planning avoids as primitives (all known objects but the hollow ones)."""
        gone = {o.id for o in self.hollow}
        return [o for o in self.objects if o.id not in gone]

    @property
    def obstacles(self) -> list[Primitive]:
        return self.planned_objects + self.occupied + self.unknown

    def summary(self) -> dict:
        g = self.occupancy.grid
        out = {"views": self.views, "resolution_m": g.resolution_m, "unknown_boxes": len(self.unknown),
               "occupied_boxes": len(self.occupied),
               "planned_as_cells": [o.id for o in self.hollow],
               "kept_from_earlier_views": sum(is_kept(o) for o in self.objects)}
        if self.view_mask is not None:
            k0 = g.floor_layer
            unk = (g.labels[:, :, k0:] == UNKNOWN) & self.view_mask[:, :, k0:]
            out["unknown_volume_m3"] = round(float(unk.sum()) * g.resolution_m ** 3, 5)
            out["unknown_area_m2"] = round(float(unk.any(axis=2).sum()) * g.resolution_m ** 2, 4)
        return out


def is_kept(p) -> bool:
    """``p`` is an object kept from an earlier view (:meth:`SceneMap.update`), not measured in the
    latest one: the arm may hide it, or it may have gone."""
    return str(getattr(p, "id", "")).startswith(KEPT_PREFIX)


def _inside_footprint(p: Primitive, xy) -> bool:
    d = np.asarray(xy, float) - np.asarray(p.position[:2], float)
    if p.shape != "box":
        return float(np.hypot(*d)) <= p.dims[0]          # cylinder / sphere: dims[0] is the radius
    c, s = np.cos(p.yaw), np.sin(p.yaw)
    return abs(c * d[0] + s * d[1]) <= p.dims[0] / 2 and abs(-s * d[0] + c * d[1]) <= p.dims[1] / 2


def _same_object(a: Primitive, b: Primitive) -> bool:
    """Support centres within ``SAME_OBJECT_M``, or either centre inside the other's footprint."""
    if float(np.linalg.norm(np.asarray(a.position[:2]) - np.asarray(b.position[:2]))) < SAME_OBJECT_M:
        return True
    return _inside_footprint(a, b.position[:2]) or _inside_footprint(b, a.position[:2])
