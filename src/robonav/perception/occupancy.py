"""The volumetric belief: free / occupied / unknown space from the depth rays, fused over views.

An OctoMap octree (``octomap-python``: OctoMap 1.10, the map MoveIt's occupancy map monitor uses)
does the ray casting and the probabilistic fusion; this module decides which rays go in and reads
the result back as a dense grid over the map box.

* **Map**: ``RESOLUTION_M`` = 2 cm cells over ``MAP_LO_M`` .. ``MAP_HI_M`` (base frame: the workspace,
  the space around and behind the base, 4 cm below the floor; out to x = 1.10 m and |y| = 1.08 m,
  beyond the arm's reach with the gripper: about 1.01 m from the base axis at the floor, 1.05 m at
  shoulder height); cell ``(i, j, k)`` spans
  ``lo + (i, j, k) * res`` to ``lo + (i + 1, j + 1, k + 1) * res`` (the box corners are multiples
  of the resolution, so cells are OctoMap's cells). OctoMap's sensor model: hit probability 0.7,
  miss 0.4, clamping 0.12 / 0.97, occupied at >= 0.5 (MoveIt's defaults). Ray insertion uses the
  bounding-box limit (the map box and the camera) so that no ray is traced beyond it.
* **Rays per view** (``insert``), from the measured frame after the self filter:

  - *obstacle* pixels (above the floor, not explained by the robot): every full-resolution
    endpoint in the map is counted per cell; cells with at least ``MIN_HITS`` points (at
    640 x 480) and ``HIT_FRACTION`` of what a cell facing the camera would hold are *hits* (stray
    pixels and noise clumps are not obstacles); rays to them are cast at
    ``RAY_STRIDE`` (``FIRST_RAY_STRIDE`` for a map's first view, with an offset that rotates over
    the stride's pixel phases in later views, so the sparse rays of successive views interleave);
    the other hit cells get their hit without a ray;
  - *floor* pixels (within the floor's noise band): the ray is continued to ``FLOOR_PUSH_M`` / 2
    below the floor plane z = 0, so the lowest cell layer above the floor is carved free where the
    floor is seen (a cell boundary lies at z = 0; an obstacle lower than the floor band is not one
    here, as in the detectors);
  - *flat-object* pixels (within the floor band, but not of the floor's colour:
    :mod:`robonav.perception.flat`): obstacle endpoints placed where the pixel's ray crosses
    ``FLAT_HIT_Z_M``, in the lowest cell layer above the floor, counted like the other obstacle
    points (instead of a floor ray that would carve that layer free); those whose cell is not a
    hit stay floor rays (without a ray the space in front of them would stay unknown: in S5 such
    pixels at objects' feet left unknown columns next to goals);
  - *robot* pixels (explained by the robot model, :mod:`robonav.perception.selffilter`): the ray
    is cast to ``ROBOT_RAY_STOP_M`` in front of the measured robot surface and its endpoint cell
    is then given a miss instead of the hit (MoveIt's self filtering clears the ray and never
    marks the robot occupied), unless an obstacle hit lies in that cell;
  - rays that leave the map before their endpoint are cast as free space up to where they leave;
  - optionally (``RAY_PER_CELL``, off by default) only one of the sparse rays that end in the
    same map cell is cast (the first in the order obstacle, floor, robot): leaving the others
    out can only leave a cell unknown that they would have freed, never free one; it cuts the
    rays of a first view by about 40 % but OctoMap's cost is mostly the ~150 000 distinct cells
    a view updates (about 0.65 us each), so it saved only about 10 % of the map's CPU.
* **The robot's own volume** at the view's joint state is free: cells whose centre lies within
  ``ROBOT_FREE_M`` of the robot's collision geometry get OctoMap's strongest free value (nothing
  else can be where the robot is), unless they hold obstacle hits. In a map's first view the cells
  within ``START_FREE_M`` of the robot get one miss: the robot starts in free space (the arm's own
  shadow lies against it from the camera, and some links -- the shoulder on the base axis -- can
  never move out of it), *except* within ``EVIDENCE_M`` of an obstacle hit: an object the camera
  sees touching or approaching the robot keeps the space around it unknown. An object hidden
  entirely behind the arm and within ``START_FREE_M`` of it at the start is the one thing this
  map cannot hold (no view of a fixed camera sees it); every later view only frees the robot's
  own volume.
* **Read back** (``grid``): the tree's leaves are decoded from its own serialisation
  (:mod:`robonav.perception.octree_io`) into an ``OccupancyGrid`` of labels ``FREE`` (0),
  ``OCCUPIED`` (1), ``UNKNOWN`` (-1) per cell.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import octomap
from scipy.spatial import cKDTree

from robonav.perception.octree_io import KEY_CENTER, TREE_DEPTH, read_leaves
from robonav.perception.robot_volume import RobotVolume
from robonav.perception.zones import footprint_radius
from robonav.robot.model import RobotModel

RESOLUTION_M = 0.02
#: (The box reached x = 1.00 m and |y| = 0.96 m until the eighth session: S6 objects beyond it were
#: not covered by the belief. y grew by an even number of cells, so that the 2 x 2-cell unknown
#: columns of the belief keep their alignment: an odd shift regrouped them and changed the boxes
#: next to goals.)
MAP_LO_M = (-0.32, -1.08, -0.04)
MAP_HI_M = (1.10, 1.08, 0.76)
PROB_HIT = 0.7
PROB_MISS = 0.4
CLAMP_MIN = 0.12
CLAMP_MAX = 0.97
OCCUPANCY_THRESHOLD = 0.5
FIRST_RAY_STRIDE = 4
#: Cast only one ray per endpoint cell of the sparse set (see ``insert``). Off: measured on
#: S4 + GAPS/SHELF/BEHIND/MANY (15 frames), it saved about 10 % of the map's CPU but left ~350
#: cells per view unknown that were free, and the unknown boxes rose from 85 to 124 (median).
RAY_PER_CELL = False
RAY_STRIDE = 6
#: Full-resolution points a cell needs in one view to count as an obstacle hit: at least
#: MIN_HITS (at 640 x 480) and HIT_FRACTION of the pixels a cell facing the camera covers at the
#: points' range ((res f / range)^2): correlated depth noise makes clumps of a few pixels.
MIN_HITS = 3
HIT_FRACTION = 0.15
FLOOR_PUSH_M = RESOLUTION_M
#: Height [m] a flat object's pixels are placed at: the middle of the lowest cell layer above the
#: floor (a cell boundary lies at z = 0).
FLAT_HIT_Z_M = RESOLUTION_M / 2
ROBOT_RAY_STOP_M = 0.02
ROBOT_FREE_M = 0.005
START_FREE_M = 0.06
EVIDENCE_M = 0.03

FREE, OCCUPIED, UNKNOWN = 0, 1, -1
#: ``OccupancyGrid.label_at`` for points outside the map box.
OUTSIDE = -2


@dataclass(frozen=True)
class OccupancyGrid:
    """Dense labels of the map box. ``lo`` (3,) [m]: corner of cell (0, 0, 0); ``labels``
    (nx, ny, nz) int8: ``FREE`` / ``OCCUPIED`` / ``UNKNOWN``; ``views``: frames fused so far."""

    lo: np.ndarray
    resolution_m: float
    labels: np.ndarray
    views: int = 0

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.labels.shape)

    @property
    def hi(self) -> np.ndarray:
        return self.lo + np.asarray(self.labels.shape) * self.resolution_m

    def index(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices (N, 3) of base-frame points (N, 3) [m] and whether each is inside the map."""
        idx = np.floor((np.asarray(points, dtype=float).reshape(-1, 3) - self.lo) / self.resolution_m).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.asarray(self.labels.shape)), axis=1)
        return idx, inside

    def label_at(self, points: np.ndarray) -> np.ndarray:
        """(N,) label of the cell holding each point; ``OUTSIDE`` beyond the map box."""
        idx, inside = self.index(points)
        out = np.full(len(idx), OUTSIDE, np.int8)
        out[inside] = self.labels[tuple(idx[inside].T)]
        return out

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell-centre coordinates [m] along x, y and z."""
        return tuple(self.lo[a] + (np.arange(n) + 0.5) * self.resolution_m for a, n in enumerate(self.labels.shape))

    def centres(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Centres (M, 3) [m] of the cells where ``mask`` (grid-shaped bool) is set (all, in C
        order, when None)."""
        if mask is None:
            return np.stack(np.meshgrid(*self.axes(), indexing="ij"), axis=-1).reshape(-1, 3)
        return self.lo + (np.argwhere(mask) + 0.5) * self.resolution_m

    def count(self, label: int, above_floor: bool = True) -> int:
        """Cells with ``label`` (above z = 0 only when ``above_floor``)."""
        k0 = self.floor_layer if above_floor else 0
        return int(np.count_nonzero(self.labels[:, :, k0:] == label))

    @property
    def floor_layer(self) -> int:
        """Index of the first cell layer above z = 0."""
        return int(round(-self.lo[2] / self.resolution_m))


@dataclass
class InsertStats:
    """What one ``insert`` did: ray counts, hit cells and CPU times [s] of its parts."""

    rays: int = 0
    rays_leaving: int = 0
    hit_cells: int = 0
    robot_rays: int = 0
    freed_robot_cells: int = 0
    flat_pixels: int = 0
    timings: dict = field(default_factory=dict)


class OccupancyMap:
    """One OctoMap octree fused over the views of an episode (see the module docstring).

    Not thread-safe. ``robot``: the robot model whose volume is free (default: the project's)."""

    def __init__(self, robot: RobotModel | None = None, resolution_m: float = RESOLUTION_M,
                 lo=MAP_LO_M, hi=MAP_HI_M):
        if not resolution_m > 0:
            raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
        self.robot = robot
        self.res = float(resolution_m)
        self.lo = np.round(np.asarray(lo, dtype=float) / self.res) * self.res
        self.hi = np.round(np.asarray(hi, dtype=float) / self.res) * self.res
        self.shape = tuple(int(v) for v in np.round((self.hi - self.lo) / self.res))
        self.tree = octomap.OcTree(self.res)
        self.tree.setProbHit(PROB_HIT)
        self.tree.setProbMiss(PROB_MISS)
        self.tree.setClampingThresMin(CLAMP_MIN)
        self.tree.setClampingThresMax(CLAMP_MAX)
        self.tree.setOccupancyThres(OCCUPANCY_THRESHOLD)
        self._hit_log = self.tree.getProbHitLog()
        self._miss_log = self.tree.getProbMissLog()
        self._occ_log = self.tree.getOccupancyThresLog()
        self._strong_free = self.tree.getClampingThresMinLog() - self.tree.getClampingThresMaxLog()
        self._key0 = np.floor(self.lo / self.res + 0.5).astype(np.int64) + KEY_CENTER
        self.views = 0
        self.grid = OccupancyGrid(self.lo.copy(), self.res, np.full(self.shape, UNKNOWN, np.int8), 0)
        self.last = InsertStats()

    # ------------------------------------------------------------------ helpers
    def _cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat cell index of each point (N,) and whether it lies in the map box."""
        idx = np.floor((points - self.lo) / self.res).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=1)
        flat = np.ravel_multi_index(tuple(np.clip(idx, 0, np.asarray(self.shape) - 1).T), self.shape)
        return flat, inside

    def _flat_centres(self, flat: np.ndarray) -> np.ndarray:
        return self.lo + (np.column_stack(np.unravel_index(flat, self.shape)) + 0.5) * self.res

    def ray_phase(self, stride: int) -> tuple[int, int]:
        """(row, column) offset of this view's sparse rays: cycles through the stride's pixel phases."""
        if self.views == 0:
            return 0, 0
        k = (self.views * 7) % (stride * stride)      # 7 is coprime to 36 and 16: every phase in turn
        return (k // stride + stride // 2) % stride, (k % stride + stride // 2) % stride

    # ------------------------------------------------------------------ insertion
    def insert(self, points_base: np.ndarray, obstacle: np.ndarray, floor: np.ndarray, robot: np.ndarray,
               T_base_cam: np.ndarray, q: np.ndarray, focal_px: float = 385.0,
               flat: np.ndarray | None = None) -> OccupancyGrid:
        """Fuse one view: ``points_base`` (H, W, 3) [m] (NaN = no depth) and the pixel classes
        ``obstacle`` / ``floor`` / ``robot`` (H, W) bool from perception; ``T_base_cam`` (4, 4) the
        camera pose, ``q`` (7,) [rad] the joint state at the capture, ``focal_px`` the focal length
        of the image [px]; ``flat`` (H, W) bool: pixels of a flat object lower than the floor band
        (:mod:`robonav.perception.flat`), obstacle points placed where their ray crosses
        ``FLAT_HIT_Z_M`` (the lowest cell layer above the floor) instead of floor rays where their
        cell is a hit (elsewhere they stay what they were). Returns the new grid."""
        st = InsertStats()
        c0 = time.process_time()
        h, w = points_base.shape[:2]
        scale = (w / 640.0) ** 2                        # pixel-area scale of the point counts
        origin = np.asarray(T_base_cam, dtype=float)[:3, 3]
        pts = points_base.reshape(-1, 3)
        valid = np.isfinite(pts[:, 0])
        obstacle, floor, robot = obstacle.ravel() & valid, floor.ravel() & valid, robot.ravel() & valid
        measured, floor_measured = pts, floor.copy()
        flat = flat.ravel() & valid & ~obstacle if flat is not None else np.zeros(len(pts), bool)
        if flat.any():
            pts = pts.copy()
            fp = pts[flat].astype(np.float64)
            t = (FLAT_HIT_Z_M - origin[2]) / np.minimum(fp[:, 2] - origin[2], -1e-6)
            pts[flat] = origin + (fp - origin) * t[:, None]
            obstacle = obstacle | flat
        floor &= ~obstacle
        robot &= ~obstacle & ~floor

        # obstacle hits: every full-resolution endpoint, counted per cell
        o_idx = np.flatnonzero(obstacle)
        op = pts[o_idx].astype(np.float64)
        o_flat, o_in = self._cells(op)
        cells, inv, counts = np.unique(o_flat[o_in], return_inverse=True, return_counts=True)
        rng_sum = np.bincount(inv.ravel(), weights=np.linalg.norm(op[o_in] - origin, axis=1), minlength=len(cells))
        facing = (self.res * focal_px * math.sqrt(scale) / np.maximum(rng_sum / np.maximum(counts, 1), 0.1)) ** 2
        hit_cells = cells[counts >= np.maximum(MIN_HITS * scale, HIT_FRACTION * facing)]
        st.hit_cells = len(hit_cells)
        if flat.any():
            # flat pixels outside the hit cells are what they were (floor rays: they free the space
            # in front of them as before; a pixel without a ray would leave it unknown)
            fi = np.flatnonzero(flat)
            f_cell, f_in = self._cells(pts[fi].astype(np.float64))
            back = fi[~(f_in & np.isin(f_cell, hit_cells))]
            obstacle[back], floor[back], flat[back] = False, floor_measured[back], False
            pts[back] = measured[back]
            o_idx = np.flatnonzero(obstacle)
            op = pts[o_idx].astype(np.float64)
            o_flat, o_in = self._cells(op)
            st.flat_pixels = int(flat.sum())

        # sparse rays
        stride = FIRST_RAY_STRIDE if self.views == 0 else RAY_STRIDE
        dv, du = self.ray_phase(stride)
        sub = np.zeros((h, w), bool)
        sub[dv::stride, du::stride] = True
        sub = sub.ravel() & valid
        ends = []
        # obstacle rays: only to cells that are hits (a lone stray point casts no ray)
        so = o_idx[sub[o_idx] & o_in]
        so = so[np.isin(o_flat[sub[o_idx] & o_in], hit_cells)]
        out_o = o_idx[sub[o_idx] & ~o_in]            # obstacle points outside the map: rays that leave
        ends.append(pts[so].astype(np.float64))
        ray_hit_cells = self._cells(ends[0])[0] if len(so) else np.zeros(0, np.int64)
        fl = np.flatnonzero(floor & sub)
        fp = pts[fl].astype(np.float64)
        d = fp - origin
        below = -FLOOR_PUSH_M / 2 - fp[:, 2]          # continue the ray to under the floor plane z = 0
        fp = fp + d * np.clip(below / np.minimum(d[:, 2], -1e-6), 0.0, None)[:, None]
        ends.append(fp)
        rb = np.flatnonzero(robot & sub)
        rp = pts[rb].astype(np.float64)
        d = rp - origin
        rp = rp - ROBOT_RAY_STOP_M * d / np.linalg.norm(d, axis=1, keepdims=True)
        ends.append(rp)
        other = np.flatnonzero(sub & ~obstacle & ~floor & ~robot)
        ends.append(pts[np.concatenate([other, out_o])].astype(np.float64))
        end = np.concatenate(ends)
        kind = np.concatenate([np.full(len(e), k, np.int8) for k, e in enumerate(ends)])
        flat, inside = self._cells(end)
        keep = (kind != 3) | ~inside               # unclassified pixels: only as rays that leave the map
        end, kind, flat, inside = end[keep], kind[keep], flat[keep], inside[keep]
        robot_end = np.setdiff1d(flat[(kind == 2) & inside], hit_cells)
        if RAY_PER_CELL:
            # one ray per endpoint cell (the first: obstacle before floor before robot): the other
            # rays ending in that cell cross nearly the same cells (a subset of their free cells
            # is lost, never a cell freed that they did not free)
            ii = np.flatnonzero(inside)
            _, first = np.unique(flat[ii], return_index=True)
            sel = np.concatenate([ii[first], np.flatnonzero(~inside)])
            end, kind, flat, inside = end[sel], kind[sel], flat[sel], inside[sel]
        # endpoints outside the map box: free space only, up to where the ray leaves the box
        leaving = ~inside
        dist = np.linalg.norm(end - origin, axis=1)
        maxrange = float(dist.max()) if len(dist) else -1.0
        end[leaving] = origin + (end[leaving] - origin) * (2.0 * maxrange / np.maximum(dist[leaving, None], 1e-6))
        st.rays, st.rays_leaving, st.robot_rays = len(end), int(leaving.sum()), len(rb)
        st.timings["prepare"] = time.process_time() - c0

        c = time.process_time()
        t = self.tree
        bb_lo, bb_hi = np.minimum(self.lo, origin - self.res), np.maximum(self.hi, origin + self.res)
        t.setBBXMin(bb_lo)
        t.setBBXMax(bb_hi)
        t.useBBXLimit(True)
        if len(end):
            t.insertPointCloud(np.ascontiguousarray(end), origin, maxrange=maxrange, lazy_eval=True)
        st.timings["rays"] = time.process_time() - c

        c = time.process_time()
        rest = np.setdiff1d(hit_cells, ray_hit_cells)
        if len(rest):
            t.updateNodes(np.ascontiguousarray(self._flat_centres(rest)), True, True)
        # robot rays: their endpoint cell gets a miss instead of the hit the insertion gave it
        if len(robot_end):
            t.updateNodes(np.ascontiguousarray(self._flat_centres(robot_end)), float(self._miss_log - self._hit_log), True)
        st.freed_robot_cells = self._free_robot_volume(q, hit_cells)
        t.updateInnerOccupancy()
        st.timings["updates"] = time.process_time() - c

        c = time.process_time()
        self.views += 1
        self.grid = self._read_grid()
        st.timings["read"] = time.process_time() - c
        st.timings["total"] = time.process_time() - c0
        self.last = st
        return self.grid

    def forget(self, primitives) -> int:
        """Make the cells within one cell of each primitive (``Primitive``: anything with
        ``signed_distance``) unknown again: the map's evidence there is of an object that has since
        moved (the tracker saw it go); the next views label those cells afresh, and until one sees
        them they are unknown space, not the object's old place. Returns the cells forgotten."""
        n = 0
        for p in primitives:
            c = np.asarray(p.centroid, dtype=float)
            r = footprint_radius(p.shape, p.dims)
            half = np.array([r, r, 0.5 * p.height]) + 2 * self.res
            lo = np.clip(np.floor((c - half - self.lo) / self.res).astype(int), 0, np.asarray(self.shape))
            hi = np.clip(np.ceil((c + half - self.lo) / self.res).astype(int), 0, np.asarray(self.shape))
            if np.any(hi <= lo):
                continue
            ii = np.stack(np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi)], indexing="ij"), axis=-1).reshape(-1, 3)
            centres = self.lo + (ii + 0.5) * self.res
            for x in centres[p.signed_distance(centres) <= self.res]:
                self.tree.deleteNode(x, 0)
                n += 1
        if n:
            self.tree.updateInnerOccupancy()
            self.grid = self._read_grid()
        return n

    def _free_robot_volume(self, q: np.ndarray, hit_cells: np.ndarray) -> int:
        """Free the cells the robot's volume fills at ``q`` and, in the first view, the shell
        around it (see the module docstring); returns the number of cells updated."""
        vol = RobotVolume(self.robot, q)
        pad = START_FREE_M if self.views == 0 else ROBOT_FREE_M
        cell_sdf = vol.cells_sdf(self.lo, self.res, self.shape, pad)
        ii = np.argwhere(cell_sdf <= pad)
        if not len(ii):
            return 0
        centres = self.lo + (ii + 0.5) * self.res
        sdf = cell_sdf[tuple(ii.T)]
        keep_out = np.isin(np.ravel_multi_index(tuple(ii.T), self.shape), hit_cells)
        own = (sdf <= ROBOT_FREE_M) & ~keep_out
        if own.any():
            self.tree.updateNodes(np.ascontiguousarray(centres[own]), float(self._strong_free), True)
        n = int(own.sum())
        if self.views == 0:
            shell = (sdf > ROBOT_FREE_M) & (sdf <= START_FREE_M) & ~keep_out
            if len(hit_cells) and shell.any():
                idx = np.flatnonzero(shell)
                near = cKDTree(self._flat_centres(hit_cells)).query(centres[idx], distance_upper_bound=EVIDENCE_M + 1e-9)[0]
                shell[idx[near <= EVIDENCE_M]] = False
            if shell.any():
                self.tree.updateNodes(np.ascontiguousarray(centres[shell]), float(self._miss_log), True)
                n += int(shell.sum())
        return n

    # ------------------------------------------------------------------ read back
    def _read_grid(self) -> OccupancyGrid:
        leaves = read_leaves(self.tree.write())
        labels = np.full(self.shape, UNKNOWN, np.int8)
        lab = np.where(leaves.log_odds >= self._occ_log, OCCUPIED, FREE).astype(np.int8)
        fine = leaves.depth == TREE_DEPTH
        flat = np.zeros(len(fine), np.int64)                          # C-order cell index
        ok = fine.copy()
        for a in range(3):
            i = leaves.axis(a) - int(self._key0[a])
            ok &= (i >= 0) & (i < self.shape[a])
            flat = flat * self.shape[a] + i
        labels.reshape(-1)[flat[ok]] = lab[ok]
        coarse = ~fine
        for k, dep, v in zip(leaves.keys[coarse], leaves.depth[coarse], lab[coarse]):   # pruned leaves (rare)
            half = 1 << (TREE_DEPTH - 1 - int(dep))
            a = np.clip(k - half - self._key0, 0, np.asarray(self.shape))
            b = np.clip(k + half - self._key0, 0, np.asarray(self.shape))
            if np.all(b > a):
                labels[a[0]:b[0], a[1]:b[1], a[2]:b[2]] = v
        return OccupancyGrid(self.lo.copy(), self.res, labels, self.views)
