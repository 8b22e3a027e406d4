"""What planning avoids: the perceived objects plus the cells of the volumetric map that no object
explains -- measured surfaces no primitive covers, and space no ray has reached.

``belief_obstacles(grid, objects, ...)`` returns, besides the object primitives themselves:

* **occupied boxes** (ids ``v*``, label ``OCCUPIED_LABEL``): occupied cells above the floor that
  lie outside every object grown by ``EXPLAINED_M`` (+ its ``uncertainty_m``): a surface the
  detector missed (too few points, touching the robot, a thin board edge);
* **unknown boxes** (ids ``u*``, label ``robonav.perception.visibility.UNKNOWN_LABEL``):
  unknown cells above the floor, up to ``UNKNOWN_TOP_M``, inside the camera's field of view, not
  inside an object (an object's inside is never seen), within ``REACH_M`` of the base axis.

Occupied cells become boxes by an exact greedy merge (``merge_cells``: runs along x, then
rectangles along y, then boxes along z): every cell is covered and no box covers a cell outside
the set. Unknown space is boxed as floor-standing columns of ``UNKNOWN_BLOCK`` x
``UNKNOWN_BLOCK`` cells, from the floor up to the column's highest unknown cell, heights rounded
up to ``HEIGHT_QUANTUM_M`` and neighbouring columns merged when their heights differ by at most
that (the hidden space on a table is shadows reaching down to it; the column reading is
conservative and gives tens of boxes instead of hundreds: the planner checks every box at every
state). Within ``FINE_NEAR_ROBOT_M`` of the robot (blocks that reach there) unknown cells are boxed
exactly instead, each split into ``NEAR_SPLIT``^3 sub-cells of which those closer than
``ROBOT_SHELL_M`` to the robot's collision geometry are dropped, so that no unknown box overlaps
the arm standing next to unknown space; a column never grows into that zone.
Where the arm stands next to unknown space (after a move, where no earlier view saw), it leaves
its start by an escape motion that does not approach it (``robonav.planning.escape``). The boxes are ``Primitive`` boxes with
``uncertainty_m`` 0 and ``kind`` "occupied" / "unknown": planning inflates occupied boxes like
objects and unknown boxes by the margin floor (:mod:`robonav.planning.margins`).

Unknown space within ``KEEP_CLEAR_RADIUS_M`` of the base axis is free unless measured evidence
lies within ``EVIDENCE_M`` (the keep-clear zone around the base, hidden by the base itself in every
view; an object seen there keeps its surroundings unknown). Space outside the camera's field of
view is not judged (as before this map: the scenario
generators keep objects in view). Unknown space above ``UNKNOWN_TOP_M`` (0.45 m: the tallest
object that could stand hidden there) is not planned against: the camera looks down on it, and
what is left unknown there is the sky beyond the floor's end or the arm's own shadow above the
workspace.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from robonav.perception.cloud import project
from robonav.perception.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from robonav.perception.robot_volume import RobotVolume
from robonav.perception.visibility import UNKNOWN_LABEL
from robonav.sensing.camera import CameraIntrinsics
from robonav.world.primitives import Primitive
from robonav.world.workspace import R_MIN_M

EXPLAINED_M = 0.02
#: Unknown cells closer than this to the base axis are free unless measured evidence (an
#: occupied cell or an object) lies within ``EVIDENCE_M``: the workspace's inner radius, the
#: base's keep-clear zone where no object may stand, which the base and shoulder hide a wedge of
#: from the camera behind the robot in every view [m].
KEEP_CLEAR_RADIUS_M = R_MIN_M
EVIDENCE_M = 0.03
UNKNOWN_TOP_M = 0.45
#: Unknown space farther than this from the base axis is not planned against [m]: beyond the arm's
#: reach with the gripper (about 1.05 m at shoulder height), inside the map box.
REACH_M = 1.08
UNKNOWN_BLOCK = 2
#: Heights of unknown columns are rounded up to multiples of this [m] (fewer, larger boxes).
HEIGHT_QUANTUM_M = 0.06
#: Unknown cells this close to the robot are split into ``NEAR_SPLIT``^3 sub-cells [m] ...
FINE_NEAR_ROBOT_M = 0.06
NEAR_SPLIT = 2
#: ... and a sub-cell is dropped when it comes closer than this to the robot's geometry [m]: the
#: robot stands there without contact (its own volume and a thin shell around it are free).
ROBOT_SHELL_M = 0.005
OCCUPIED_LABEL = "occupied space (measured, no object fitted)"
#: An object is *hollow* (:func:`hollow`) when at least this fraction of the map cells whose centre
#: lies inside its primitive are free, in the map and in the latest view (first views of the
#: generated scenes, seeds 0-5: solid boxes and cylinders of GAPS, BEHIND, MANY, S3-S6, MOVERS,
#: PARK at most 0.06; the SHELF family's shelves 0.39-0.62) ...
HOLLOW_FREE_FRACTION = 0.3
#: ... and its primitive is large enough for 2 cm cells to resolve what is free inside it: both
#: horizontal extents (a cylinder's diameter) at least ``HOLLOW_MIN_EXTENT_M``, its height at least
#: ``HOLLOW_MIN_HEIGHT_M`` [m] (thin boards, poles and low bowls stay primitives: their cells are
#: mostly their boundary).
HOLLOW_MIN_EXTENT_M = 0.08
HOLLOW_MIN_HEIGHT_M = 0.10
#: A cell counts as free for :func:`hollow` only where the latest view sees this far beyond it [m]
#: (a cell: not the cells just in front of a measured surface).
HOLLOW_SEEN_THROUGH_M = 0.02
#: The latest view judges an object when it judges at least this fraction of its cells (else the
#: arm stands in front of it: an earlier view's judgement holds, ``SceneMap.update``).
HOLLOW_MIN_JUDGED_FRACTION = 0.5
#: A cell is in the field of view when its centre projects this many pixels inside the image.
VIEW_MARGIN_PX = 2.0


_PROJECTIONS: dict = {}


def _projected(grid: OccupancyGrid, intrinsics: CameraIntrinsics, T_base_cam: np.ndarray):
    """(u, v, z) of every cell centre in the camera (cached per grid geometry and camera pose:
    the camera is fixed)."""
    key = (grid.shape, np.round(grid.lo, 9).tobytes(), grid.resolution_m, intrinsics,
           np.round(np.asarray(T_base_cam, dtype=float), 9).tobytes())
    hit = _PROJECTIONS.get(key)
    if hit is None:
        if len(_PROJECTIONS) > 4:
            _PROJECTIONS.clear()
        hit = _PROJECTIONS[key] = project(grid.centres(), intrinsics, T_base_cam)
    return hit


def in_view(grid: OccupancyGrid, intrinsics: CameraIntrinsics, T_base_cam: np.ndarray) -> np.ndarray:
    """Grid-shaped bool: cells whose centre projects into the image (in front of the camera)."""
    u, v, z = _projected(grid, intrinsics, T_base_cam)
    m = VIEW_MARGIN_PX
    ok = (z > 0.05) & (u >= m) & (u <= intrinsics.width - 1 - m) & (v >= m) & (v <= intrinsics.height - 1 - m)
    return ok.reshape(grid.shape)


def merge_cells(mask: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Exact cover of the set cells of a 3-D bool array by boxes: ``(lo, hi)`` index corners
    (inclusive lo, exclusive hi), greedy: runs along x, merged along y, then along z."""
    if not mask.any():
        return []
    nx, ny, nz = mask.shape
    # runs along x for every (y, z) column
    m = np.zeros((nx + 2, ny, nz), np.int8)
    m[1:-1] = mask
    d = np.diff(m, axis=0)
    sx, sy, sz = np.nonzero(d == 1)
    ex, ey, ez = np.nonzero(d == -1)
    o1 = np.lexsort((sx, sy, sz))
    o2 = np.lexsort((ex, ey, ez))
    runs = np.column_stack([sz[o1], sy[o1], sx[o1], ex[o2]])  # z, y, x0, x1 sorted by z, y, x
    # rectangles: identical x-runs in consecutive y rows of the same z slab
    rects = []                                    # (z, y0, y1, x0, x1)
    open_r: dict = {}
    cur_key = None
    for z, y, x0, x1 in runs.tolist():
        if cur_key != (z, y):
            if cur_key is not None and cur_key[0] != z:
                rects.extend((cur_key[0], *v, *k) for k, v in open_r.items())
                open_r = {}
            cur_key = (z, y)
        k = (x0, x1)
        r = open_r.get(k)
        if r is not None and r[1] == y:
            open_r[k] = (r[0], y + 1)
        else:
            if r is not None:
                rects.append((z, r[0], r[1], x0, x1))
            open_r[k] = (y, y + 1)
    rects.extend((cur_key[0], *v, *k) for k, v in open_r.items())
    # boxes: identical rectangles in consecutive z slabs
    rects.sort(key=lambda r: (r[3], r[4], r[1], r[2], r[0]))
    boxes = []
    prev = None
    for z, y0, y1, x0, x1 in rects:
        if prev is not None and prev[1:5] == (x0, x1, y0, y1) and prev[5] == z:
            prev = (prev[0], x0, x1, y0, y1, z + 1)
            continue
        if prev is not None:
            boxes.append(prev)
        prev = (z, x0, x1, y0, y1, z + 1)
    boxes.append(prev)
    return [(np.array([b[1], b[3], b[0]]), np.array([b[2], b[4], b[5]])) for b in boxes]


def hollow(grid: OccupancyGrid, o: Primitive, frame, robot_mask: np.ndarray | None) -> bool | None:
    """``o`` is mostly space seen free (``HOLLOW_FREE_FRACTION`` of the cells inside its primitive,
    for a primitive of at least ``HOLLOW_MIN_EXTENT_M`` x ``HOLLOW_MIN_EXTENT_M`` x
    ``HOLLOW_MIN_HEIGHT_M``, inside the map box): a composite or open object (a shelf with its
    board, the objects on it and the gap under it) that one box or cylinder encloses but does not
    model. Planning then avoids the map's cells instead of the primitive: the measured surfaces as
    occupied boxes, the unseen space as unknown boxes, and the free space between them stays free.

    ``frame`` (the latest view, :class:`robonav.sensing.frame.Frame`; ``robot_mask``: its robot
    pixels, or None): a cell counts as free only if that view also sees through it now (its pixel's depth
    lies beyond it by more than ``HOLLOW_SEEN_THROUGH_M``): free space the map holds from earlier
    views is stale where an object has arrived since, and an object standing there is not hollow.
    The fraction is then taken over the cells the view judges (pixel in the image, with a return,
    not the robot's); of an object of which it judges fewer than ``HOLLOW_MIN_JUDGED_FRACTION``
    (the arm in front of it) the view cannot tell: None."""
    if o.kind != "object" or o.shape == "sphere":
        return False
    extent = (o.dims[0], o.dims[1]) if o.shape == "box" else (2 * o.dims[0], 2 * o.dims[0])
    if min(extent) < HOLLOW_MIN_EXTENT_M or o.height < HOLLOW_MIN_HEIGHT_M:
        return False
    r = 0.5 * float(np.hypot(*extent))
    lo = np.asarray(o.position, dtype=float) - (r, r, 0.0)
    hi = np.asarray(o.position, dtype=float) + (r, r, o.height)
    i0 = np.floor((lo - grid.lo) / grid.resolution_m).astype(int)
    i1 = np.ceil((hi - grid.lo) / grid.resolution_m).astype(int)
    if np.any(i0 < 0) or np.any(i1 > np.asarray(grid.shape)):
        return False                      # reaching beyond the map box: not judged
    block = grid.labels[i0[0]:i1[0], i0[1]:i1[1], i0[2]:i1[2]]
    idx = np.argwhere(np.ones(block.shape, bool))
    centres = grid.lo + (idx + i0 + 0.5) * grid.resolution_m
    inside = o.signed_distance(centres) < 0.0
    if not inside.any():
        return False
    free = block.reshape(-1)[inside] == FREE
    through, judged = _seen_through(centres[inside], frame, robot_mask)
    if judged.mean() < HOLLOW_MIN_JUDGED_FRACTION:
        return None                       # the view sees too little of it (the arm in front)
    return float((free & through)[judged].mean()) >= HOLLOW_FREE_FRACTION


def _seen_through(points: np.ndarray, frame, robot_mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(N,) bool each: ``frame``'s depth at each point's pixel lies beyond the point by more than
    ``HOLLOW_SEEN_THROUGH_M`` (the view's rays passed it); the point is *judged* by the view (its
    pixel is in the image, has a return and is not the robot's: ``robot_mask``)."""
    u, v, z = project(points, frame.intrinsics, frame.T_base_cam)
    h, w = frame.depth_m.shape
    ui, vi = np.round(u).astype(int), np.round(v).astype(int)
    ok = (z > 0.05) & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    d = np.zeros(len(points))
    d[ok] = frame.depth_m[vi[ok], ui[ok]]
    ok &= d > 0
    if robot_mask is not None:
        ok[ok] &= ~robot_mask[vi[ok], ui[ok]]
    return ok & (d > z + HOLLOW_SEEN_THROUGH_M), ok


def _explained(grid: OccupancyGrid, objects: list[Primitive], mask: np.ndarray) -> np.ndarray:
    """Grid-shaped bool: cells of ``mask`` whose centre lies inside an object grown by
    ``EXPLAINED_M`` plus its uncertainty."""
    out = np.zeros(grid.shape, bool)
    if not objects or not mask.any():
        return out
    idx = np.argwhere(mask)
    centres = grid.lo + (idx + 0.5) * grid.resolution_m
    hit = np.zeros(len(idx), bool)
    for o in objects:
        grow = EXPLAINED_M + float(o.uncertainty_m)
        r = max(o.dims[0], o.dims[1]) if o.shape == "box" else o.dims[0]
        near = np.all(np.abs(centres[:, :2] - np.asarray(o.position[:2])) <= r + grow, axis=1)
        near &= (centres[:, 2] >= o.position[2] - grow) & (centres[:, 2] <= o.position[2] + o.height + grow)
        k = np.flatnonzero(near & ~hit)
        if len(k):
            hit[k[o.signed_distance(centres[k]) <= grow]] = True
    out[tuple(idx[hit].T)] = True
    return out


def _near_evidence(grid: OccupancyGrid, objects: list[Primitive], mask: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """Grid-shaped bool: cells of ``mask`` within ``EVIDENCE_M`` of an occupied cell or an object."""
    idx = np.argwhere(mask)
    centres = grid.lo + (idx + 0.5) * grid.resolution_m
    near = np.zeros(len(idx), bool)
    occ = grid.centres(occupied)
    if len(occ):
        near |= cKDTree(occ).query(centres, distance_upper_bound=EVIDENCE_M + 1e-9)[0] <= EVIDENCE_M
    for o in objects:
        near |= o.signed_distance(centres) <= EVIDENCE_M
    out = np.zeros(grid.shape, bool)
    out[tuple(idx[near].T)] = True
    return out


def _boxes(grid: OccupancyGrid, mask: np.ndarray, block: int, label: str, prefix: str, k0: int,
           kind: str = "unknown") -> list[Primitive]:
    """Primitive boxes covering ``mask`` (cells above layer ``k0``), coarsened to ``block`` cells."""
    if block > 1:
        pad = [(0, (-s) % block) for s in mask.shape]
        m = np.pad(mask, pad)
        sh = [s // block for s in m.shape]
        m = m.reshape(sh[0], block, sh[1], block, sh[2], block).any(axis=(1, 3, 5))
    else:
        m = mask
    out = []
    res = grid.resolution_m * block
    hi_limit = grid.hi
    for lo, hi in merge_cells(m):
        a = grid.lo + lo * res
        b = np.minimum(grid.lo + hi * res, hi_limit)
        a[2] = max(a[2], grid.lo[2] + k0 * grid.resolution_m)
        if np.any(b - a <= 1e-9):
            continue
        c = (a + b) / 2
        out.append(Primitive(id=f"{prefix}{len(out)}", label=label, shape="box",
                             position=np.array([c[0], c[1], a[2]]), dims=tuple(float(v) for v in (b - a)),
                             zone="inside", uncertainty_m=0.0, kind=kind))
    return out


def _robot_zone(grid: OccupancyGrid, robot: RobotVolume) -> np.ndarray:
    """Grid-shaped bool: the cells whose centre lies within ``FINE_NEAR_ROBOT_M`` of the robot."""
    return robot.cells_near(grid.lo, grid.resolution_m, grid.shape, FINE_NEAR_ROBOT_M)


def _merge_columns(height: np.ndarray, quantum: float, cap: np.ndarray) -> list[tuple[int, int, int, int, float]]:
    """Rectangles ``(i0, i1, j0, j1, h)`` (exclusive ends) covering every column with
    ``height > 0``; neighbouring columns merge when their heights differ by at most ``quantum``
    and the tallest stays within every member's ``cap``, the rectangle taking the tallest (so it
    only ever over-covers, by less than that)."""
    nx, ny = height.shape
    used = np.zeros(height.shape, bool)
    out = []

    def fits(i0: int, i1: int, j0: int, j1: int) -> bool:
        block = height[i0:i1, j0:j1]
        return bool(np.all(block > 0) and block.max() - block.min() <= quantum + 1e-9
                    and block.max() <= cap[i0:i1, j0:j1].min() + 1e-9)

    for i in range(nx):
        for j in range(ny):
            if height[i, j] <= 0 or used[i, j]:
                continue
            j2 = j
            while j2 + 1 < ny and not used[i, j2 + 1] and fits(i, i + 1, j, j2 + 2):
                j2 += 1
            i2 = i
            while i2 + 1 < nx and not used[i2 + 1, j:j2 + 1].any() and fits(i, i2 + 2, j, j2 + 1):
                i2 += 1
            used[i:i2 + 1, j:j2 + 1] = True
            out.append((i, i2 + 1, j, j2 + 1, float(height[i:i2 + 1, j:j2 + 1].max())))
    return out


def _column_boxes(grid: OccupancyGrid, mask: np.ndarray, zone: np.ndarray, k0: int) -> list[Primitive]:
    """Boxes covering ``mask`` (unknown cells away from the robot) as floor-standing columns of
    ``UNKNOWN_BLOCK`` x ``UNKNOWN_BLOCK`` cells: a column is unknown from the floor up to its
    highest unknown cell, heights rounded up to ``HEIGHT_QUANTUM_M``, but never into ``zone`` (the
    robot's vicinity): unknown cells above it are boxed exactly."""
    b = UNKNOWN_BLOCK
    pad = [(0, (-mask.shape[0]) % b), (0, (-mask.shape[1]) % b), (0, 0)]
    m, f = np.pad(mask, pad), np.pad(zone, pad)
    sh = (m.shape[0] // b, m.shape[1] // b, m.shape[2])
    mc = m.reshape(sh[0], b, sh[1], b, sh[2]).any(axis=(1, 3))[:, :, k0:]
    fc = f.reshape(sh[0], b, sh[1], b, sh[2]).any(axis=(1, 3))[:, :, k0:]
    nz = mc.shape[2]
    cap = np.where(fc.any(axis=2), np.argmax(fc, axis=2), nz)            # first layer of the robot's vicinity
    below = mc & (np.arange(nz)[None, None, :] < cap[:, :, None])
    top = np.where(below.any(axis=2), nz - np.argmax(below[:, :, ::-1], axis=2), 0)   # layers from the floor
    res = grid.resolution_m
    height = np.minimum(np.ceil(top * res / HEIGHT_QUANTUM_M - 1e-9) * HEIGHT_QUANTUM_M,
                        np.minimum(cap, np.ceil(UNKNOWN_TOP_M / res - 1e-9)) * res)
    out = []
    x0, y0, z0 = grid.lo[0], grid.lo[1], grid.lo[2] + k0 * res
    for i0, i1, j0, j1, h in _merge_columns(height, HEIGHT_QUANTUM_M, cap * res):
        a = np.array([x0 + i0 * b * res, y0 + j0 * b * res])
        e = np.array([x0 + i1 * b * res, y0 + j1 * b * res])
        e = np.minimum(e, grid.hi[:2])
        c = (a + e) / 2
        out.append(Primitive(id="u", label=UNKNOWN_LABEL, shape="box", position=np.array([c[0], c[1], z0]),
                             dims=(float(e[0] - a[0]), float(e[1] - a[1]), float(h)), zone="inside", kind="unknown"))
    over = mc & ~below                                                    # unknown above the robot's vicinity
    if over.any():
        full = np.zeros(mask.shape, bool)
        full[:, :, k0:] = np.repeat(np.repeat(over, b, axis=0), b, axis=1)[:mask.shape[0], :mask.shape[1]]
        out += _boxes(grid, full & mask, 1, UNKNOWN_LABEL, "u", k0)
    return out


def _near_robot_boxes(grid: OccupancyGrid, mask: np.ndarray, robot: RobotVolume, k0: int) -> list[Primitive]:
    """Boxes of the sub-cells of ``mask`` that keep ``ROBOT_SHELL_M`` from the robot."""
    n = NEAR_SPLIT
    sub = np.zeros(tuple(s * n for s in grid.shape), bool)
    idx = np.argwhere(mask)
    off = np.argwhere(np.ones((n, n, n), bool))
    sidx = (idx[:, None, :] * n + off[None, :, :]).reshape(-1, 3)
    h = grid.resolution_m / n
    centres = grid.lo + (sidx + 0.5) * h
    keep = robot.sdf(centres) >= ROBOT_SHELL_M + h * np.sqrt(3) / 2
    sub[tuple(sidx[keep].T)] = True
    fine_grid = OccupancyGrid(grid.lo, h, np.zeros(sub.shape, np.int8), grid.views)
    return _boxes(fine_grid, sub, 1, UNKNOWN_LABEL, "u", k0 * n)


def robot_shadow(grid: OccupancyGrid, intrinsics: CameraIntrinsics, T_base_cam: np.ndarray, robot_mask: np.ndarray,
                 robot_depth_m: np.ndarray, dilate_px: int = 3) -> np.ndarray:
    """Grid-shaped bool: cells behind the robot in this view (their centre projects onto a robot
    pixel, the mask grown by ``dilate_px``, farther than the robot's nearest depth there)."""
    from scipy import ndimage

    u, v, z = _projected(grid, intrinsics, T_base_cam)
    ui, vi = np.round(u).astype(int), np.round(v).astype(int)
    ok = (z > 0.05) & (ui >= 0) & (ui < robot_mask.shape[1]) & (vi >= 0) & (vi < robot_mask.shape[0])
    mask = ndimage.binary_dilation(robot_mask, iterations=dilate_px)
    near = ndimage.minimum_filter(np.where(robot_mask, robot_depth_m, np.inf), size=2 * dilate_px + 1)
    out = np.zeros(len(z), bool)
    out[ok] = mask[vi[ok], ui[ok]] & (z[ok] > near[vi[ok], ui[ok]])
    return out.reshape(grid.shape)


def belief_obstacles(grid: OccupancyGrid, objects: list[Primitive], view_mask: np.ndarray | None = None,
                     robot: RobotVolume | None = None, unknown: bool = True,
                     shadow_mask: np.ndarray | None = None) -> tuple[list[Primitive], list[Primitive]]:
    """(occupied boxes, unknown boxes) the ``objects`` do not explain (see the module docstring).
    ``view_mask``: grid-shaped bool of the cells any view has had in its field of view (None: all);
    ``robot``: the robot posed now (unknown cells near it stay fine); ``unknown=False``: no
    unknown boxes (the detections-and-measurements-only ablation); ``shadow_mask``: when given,
    only unknown cells in it count (e.g. those some view had behind the robot)."""
    k0 = grid.floor_layer
    lab = grid.labels
    xs, ys, zs = grid.axes()
    r_xy = np.hypot(xs[:, None], ys[None, :])[:, :, None]
    z3 = zs[None, None, :]
    region = (r_xy <= REACH_M) & (np.arange(grid.shape[2]) >= k0)[None, None, :]
    occ = (lab == OCCUPIED) & region
    occ &= ~_explained(grid, objects, occ)
    occupied = _boxes(grid, occ, 1, OCCUPIED_LABEL, "v", k0, kind="occupied")
    if not unknown:
        return occupied, []
    unk = (lab == UNKNOWN) & region & (z3 <= UNKNOWN_TOP_M)
    if view_mask is not None:
        unk &= view_mask
    if shadow_mask is not None:
        unk &= shadow_mask
    unk &= ~_explained(grid, objects, unk)
    keep_clear = unk & (r_xy < KEEP_CLEAR_RADIUS_M)
    if keep_clear.any():
        evidence = _near_evidence(grid, objects, keep_clear, lab == OCCUPIED)
        unk &= ~(keep_clear & ~evidence)
    zone = _robot_zone(grid, robot) if robot is not None else np.zeros(grid.shape, bool)
    fine = unk & zone
    boxes = _column_boxes(grid, unk & ~fine, zone, k0)
    if fine.any():
        # cells whose box may come within ROBOT_SHELL_M of the robot: sub-cells; the others exactly
        idx = np.argwhere(fine)
        close = robot.sdf(grid.lo + (idx + 0.5) * grid.resolution_m) < ROBOT_SHELL_M + grid.resolution_m * np.sqrt(3) / 2
        near = np.zeros(grid.shape, bool)
        near[tuple(idx[close].T)] = True
        boxes += _boxes(grid, fine & ~near, 1, UNKNOWN_LABEL, "u", k0)
        if near.any():
            boxes += _near_robot_boxes(grid, near, robot, k0)
    return occupied, [replace(b, id=f"u{i}") for i, b in enumerate(boxes)]
