"""Completion bounded by what was seen: a fitted primitive may not fill space that a ray has
observed free, nor the robot's own volume; where it reaches into unknown space it may extend.

Each fitted primitive (``bound_primitive``) is checked against the fused occupancy grid
(:mod:`robonav.perception.occupancy`) and the robot's collision geometry at the view's joint
state (:class:`robonav.perception.robot_volume.RobotVolume`):

* **Carving** (boxes: each of the six faces; cylinders: the radius and the top): the outermost
  ``STEP_M`` slab of the primitive is sampled (about every centimetre); while at least
  ``CARVE_FRACTION`` of its samples lie in cells seen free or inside the robot, or any sample lies
  inside the robot, the face moves in by ``STEP_M``. A face never moves past the object's own
  measured points (they are evidence of the object), so what is carved is only completion: the
  symmetric back of a footprint, the growth of :mod:`robonav.perception.occlusion`, a fit
  error.
* **Robot clip**: a primitive that still reaches into the robot's collision geometry after that
  (its measured points lie within the sensor noise of the robot's surface, or the carving step
  was too coarse) has the one face (box: a side or the top; cylinder: the radius or the top) moved
  in that takes it out with the smallest move, at most ``ROBOT_CLIP_MAX_M`` (about the depth
  noise at the workspace's far end: a measured point that deep inside the robot cannot be the
  object's). The robot's volume is known; whatever touches it is outside it. A primitive that
  would need more than that is reported as it is (the robot is then touching what it measured:
  planning refuses or escapes).
* **Extension down** (boxes, cylinders whose bottom is above the floor): an object seen only by
  its top -- its body hidden behind another -- stands on something. While the slab under its
  bottom is mostly unknown (at least ``EXTEND_UNKNOWN_FRACTION``) and hardly seen free (at most
  ``EXTEND_MAX_FREE_FRACTION``), the bottom moves down by ``STEP_M``, to the floor at most.
* The amount a primitive reaches beyond its measured points into unknown space (``extended_m``:
  the extension down plus the completion kept) feeds its ``uncertainty_m``
  (:mod:`robonav.perception.uncertainty`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robonav.perception.occupancy import FREE, UNKNOWN, OccupancyGrid
from robonav.perception.robot_volume import RobotVolume

STEP_M = 0.01
CARVE_FRACTION = 0.5
EXTEND_UNKNOWN_FRACTION = 0.5
EXTEND_MAX_FREE_FRACTION = 0.2
#: A bottom within this of the floor rests on it [m].
FLOOR_SNAP_M = 0.015
#: Samples per side of a slab at most (spacing about a centimetre below this).
MAX_SAMPLES_PER_SIDE = 24
MIN_EXTENT_M = 0.01
#: The robot clip moves a face in by at most this [m] ...
ROBOT_CLIP_MAX_M = 0.015
#: ... checking the primitive's volume on a grid this fine [m] (coarser for large primitives,
#: at most ``CLIP_SAMPLES_PER_SIDE`` samples per side).
CLIP_SPACING_M = 0.004
CLIP_SAMPLES_PER_SIDE = 40


@dataclass(frozen=True)
class Bounded:
    """A primitive after bounding (scene-file conventions: ``position`` = bottom centre [m],
    ``dims`` as :class:`robonav.world.primitives.Primitive`), with ``carved_m`` (sum of the face
    moves inwards), ``extended_m`` (how far it reaches beyond its measured points into unknown
    space) [m]."""

    shape: str
    position: np.ndarray
    dims: tuple[float, ...]
    yaw: float
    carved_m: float = 0.0
    extended_m: float = 0.0


def _lin(a: float, b: float) -> np.ndarray:
    n = int(min(MAX_SAMPLES_PER_SIDE, max(2, math.ceil((b - a) / STEP_M) + 1)))
    return np.linspace(a, b, n)


class _Space:
    """Labels of base-frame points: seen free or inside the robot ("blocked"), unknown, robot."""

    def __init__(self, grid: OccupancyGrid, robot: RobotVolume | None):
        self.grid, self.robot = grid, robot

    def classify(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lab = self.grid.label_at(pts)
        inside_robot = self.robot.near(pts, 0.0) if self.robot is not None else np.zeros(len(pts), bool)
        return (lab == FREE) | inside_robot, lab == UNKNOWN, inside_robot


def _box_to_base(c: np.ndarray, yaw: float, local: np.ndarray, z0: float) -> np.ndarray:
    cs, sn = math.cos(yaw), math.sin(yaw)
    x = c[0] + cs * local[:, 0] - sn * local[:, 1]
    y = c[1] + sn * local[:, 0] + cs * local[:, 1]
    return np.column_stack([x, y, z0 + local[:, 2]])


def _bound_box(space: _Space, pos, dims, yaw, points) -> Bounded:
    c = np.asarray(pos[:2], dtype=float)
    z0 = float(pos[2])
    lo = np.array([-dims[0] / 2, -dims[1] / 2, 0.0])
    hi = np.array([dims[0] / 2, dims[1] / 2, float(dims[2])])
    cs, sn = math.cos(yaw), math.sin(yaw)
    if len(points):
        d = np.asarray(points, dtype=float)[:, :2] - c
        pl = np.column_stack([cs * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + cs * d[:, 1], points[:, 2] - z0])
        plo, phi = pl.min(axis=0), pl.max(axis=0)
    else:
        plo, phi = (lo + hi) / 2, (lo + hi) / 2
    carved = 0.0
    for axis in (0, 1, 2):
        for sign in (1.0, -1.0):
            while True:
                face = hi[axis] if sign > 0 else lo[axis]
                inner = face - sign * STEP_M
                limit = phi[axis] if sign > 0 else plo[axis]
                if (sign > 0 and inner < limit) or (sign < 0 and inner > limit) or hi[axis] - lo[axis] - STEP_M < MIN_EXTENT_M:
                    break
                grids = [_lin(lo[a], hi[a]) if a != axis else np.array([face - sign * STEP_M / 2]) for a in range(3)]
                local = np.stack(np.meshgrid(*grids, indexing="ij"), -1).reshape(-1, 3)
                blocked, _, robot = space.classify(_box_to_base(c, yaw, local, z0))
                if not (robot.any() or blocked.mean() >= CARVE_FRACTION):
                    break
                if sign > 0:
                    hi[axis] = inner
                else:
                    lo[axis] = inner
                carved += STEP_M
    extended = 0.0
    while z0 + lo[2] > FLOOR_SNAP_M:
        zb = z0 + lo[2]
        step = min(STEP_M, zb)
        local = np.stack(np.meshgrid(_lin(lo[0], hi[0]), _lin(lo[1], hi[1]), [lo[2] - step / 2], indexing="ij"), -1).reshape(-1, 3)
        blocked, unknown, _ = space.classify(_box_to_base(c, yaw, local, z0))
        if unknown.mean() < EXTEND_UNKNOWN_FRACTION or blocked.mean() > EXTEND_MAX_FREE_FRACTION:
            break
        lo[2] -= step
        extended += step
    if z0 + lo[2] <= FLOOR_SNAP_M and extended > 0:
        extended += z0 + lo[2]
        lo[2] = -z0
    carved += _clip_box_from_robot(space, c, yaw, z0, lo, hi)
    mid = (lo[:2] + hi[:2]) / 2
    centre = c + np.array([cs * mid[0] - sn * mid[1], sn * mid[0] + cs * mid[1]])
    ext = hi - lo
    # completion kept beyond the measured points (the symmetric back, the occlusion growth)
    beyond = float(np.sum(np.maximum(hi[:2] - phi[:2], 0) + np.maximum(plo[:2] - lo[:2], 0))) if len(points) else 0.0
    return Bounded("box", np.array([centre[0], centre[1], z0 + lo[2]]), (float(ext[0]), float(ext[1]), float(ext[2])),
                   float(yaw), carved, extended + 0.5 * beyond)


def _bound_cylinder(space: _Space, pos, dims, points) -> Bounded:
    c = np.asarray(pos[:2], dtype=float)
    z0 = float(pos[2])
    r, top, bot = float(dims[0]), float(dims[1]), 0.0
    if len(points):
        p = np.asarray(points, dtype=float)
        rmax = float(np.max(np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])))
        ztop = float(p[:, 2].max() - z0)
    else:
        rmax, ztop = 0.0, 0.0
    carved = 0.0
    ang = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    while r - STEP_M >= max(rmax, MIN_EXTENT_M):
        rr = r - STEP_M / 2
        zz = _lin(bot, top)
        pts = np.array([[c[0] + rr * math.cos(a), c[1] + rr * math.sin(a), z0 + z] for a in ang for z in zz])
        blocked, _, robot = space.classify(pts)
        if not (robot.any() or blocked.mean() >= CARVE_FRACTION):
            break
        r -= STEP_M
        carved += STEP_M
    disc = np.array([[c[0] + rr * math.cos(a), c[1] + rr * math.sin(a)] for rr in np.linspace(0, r, 4) for a in ang])
    while top - STEP_M >= max(ztop, MIN_EXTENT_M):
        pts = np.column_stack([disc, np.full(len(disc), z0 + top - STEP_M / 2)])
        blocked, _, robot = space.classify(pts)
        if not (robot.any() or blocked.mean() >= CARVE_FRACTION):
            break
        top -= STEP_M
        carved += STEP_M
    extended = 0.0
    while z0 + bot > FLOOR_SNAP_M:
        step = min(STEP_M, z0 + bot)
        pts = np.column_stack([disc, np.full(len(disc), z0 + bot - step / 2)])
        blocked, unknown, _ = space.classify(pts)
        if unknown.mean() < EXTEND_UNKNOWN_FRACTION or blocked.mean() > EXTEND_MAX_FREE_FRACTION:
            break
        bot -= step
        extended += step
    if z0 + bot <= FLOOR_SNAP_M and extended > 0:
        extended += z0 + bot
        bot = -z0
    r, top, clip = _clip_cylinder_from_robot(space, c, z0, r, bot, top)
    carved += clip
    return Bounded("cylinder", np.array([c[0], c[1], z0 + bot]), (r, top - bot), 0.0, carved, extended)


def _axis_samples(a: float, b: float) -> np.ndarray:
    n = int(min(CLIP_SAMPLES_PER_SIDE, max(2, math.ceil((b - a) / CLIP_SPACING_M) + 1)))
    return np.linspace(a, b, n)


def _clip_box_from_robot(space: _Space, c: np.ndarray, yaw: float, z0: float, lo: np.ndarray, hi: np.ndarray) -> float:
    """Robot clip of a box (``lo`` / ``hi`` (3,) local bounds, changed in place); returns the
    face move [m] (0 when the box is clear of the robot or would need more than the cap)."""
    if space.robot is None or not space.robot.may_reach(
            _box_to_base(c, yaw, ((lo + hi) / 2)[None], z0)[0], 0.5 * float(np.linalg.norm(hi - lo))):
        return 0.0
    moved = 0.0
    for _ in range(3):
        axes = [_axis_samples(lo[a], hi[a]) for a in range(3)]
        local = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        inside = space.robot.near(_box_to_base(c, yaw, local, z0), 0.0)
        if not inside.any():
            return moved
        li = local[inside]
        step = [float(np.max(np.diff(ax))) if len(ax) > 1 else 0.0 for ax in axes]
        # the move of each face that takes every sample inside the robot out of the box
        options = []
        for a in (0, 1, 2):
            options.append((hi[a] - li[:, a].min() + step[a], a, 1.0))
            if a < 2:   # the bottom stays (it rests on its support)
                options.append((li[:, a].max() - lo[a] + step[a], a, -1.0))
        options = [o for o in options if o[0] <= ROBOT_CLIP_MAX_M - moved and hi[o[1]] - lo[o[1]] - o[0] >= MIN_EXTENT_M]
        if not options:
            return moved
        dist, a, sign = min(options)
        if sign > 0:
            hi[a] -= dist
        else:
            lo[a] += dist
        moved += dist
    return moved


def _clip_cylinder_from_robot(space: _Space, c: np.ndarray, z0: float, r: float, bot: float,
                              top: float) -> tuple[float, float, float]:
    """Robot clip of a cylinder (radius ``r``, local ``bot`` .. ``top``): (r, top, face move [m])."""
    if space.robot is None or not space.robot.may_reach((c[0], c[1], z0 + (bot + top) / 2), math.hypot(r, (top - bot) / 2)):
        return r, top, 0.0
    moved = 0.0
    for _ in range(3):
        rr = _axis_samples(0.0, r)
        ang = np.linspace(0, 2 * math.pi, 48, endpoint=False)
        zz = _axis_samples(bot, top)
        R, A, Z = (g.ravel() for g in np.meshgrid(rr, ang, zz, indexing="ij"))
        pts = np.column_stack([c[0] + R * np.cos(A), c[1] + R * np.sin(A), z0 + Z])
        inside = space.robot.near(pts, 0.0)
        if not inside.any():
            break
        dr = float(np.max(np.diff(rr))) if len(rr) > 1 else 0.0
        dz = float(np.max(np.diff(zz))) if len(zz) > 1 else 0.0
        options = [(r - R[inside].min() + max(dr, r * 2 * math.pi / 48), "r"), (top - Z[inside].min() + dz, "top")]
        options = [o for o in options if o[0] <= ROBOT_CLIP_MAX_M - moved
                   and (r if o[1] == "r" else top - bot) - o[0] >= MIN_EXTENT_M]
        if not options:
            break
        dist, which = min(options)
        if which == "r":
            r -= dist
        else:
            top -= dist
        moved += dist
    return r, top, moved


def bound_primitive(shape: str, position, dims, yaw: float, grid: OccupancyGrid, robot: RobotVolume | None,
                    points: np.ndarray | None = None) -> Bounded:
    """``shape`` / ``position`` (bottom centre, base frame [m]) / ``dims`` / ``yaw`` bounded by
    ``grid`` and ``robot`` (see the module docstring); ``points`` (N, 3) [m]: the object's
    measured points. Spheres are returned unchanged."""
    pts = np.zeros((0, 3)) if points is None else np.asarray(points, dtype=float).reshape(-1, 3)
    space = _Space(grid, robot)
    if shape == "box":
        return _bound_box(space, position, dims, yaw, pts)
    if shape == "cylinder":
        return _bound_cylinder(space, position, dims, pts)
    return Bounded(shape, np.asarray(position, dtype=float), tuple(float(v) for v in dims), float(yaw))
