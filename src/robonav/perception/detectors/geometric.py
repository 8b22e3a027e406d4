"""``geometric`` detector (the default; needs no learned weights).

Pipeline, on the measured frame only (never the simulator's segmentation):

1. The self filter and the RANSAC floor fit have already run (``DetectorInput.usable`` excludes the
   robot's pixels; ``above_floor`` marks pixels higher above the floor than its noise band).
2. The above-floor points are voxelised (``VOXEL_M`` = 8 mm) and clustered by DBSCAN on the voxel
   centres (``eps`` = ``CLUSTER_EPS_M`` = 1.8 cm, voxel point counts as sample weights, a core
   voxel has ``MIN_WEIGHT`` points within ``eps``), computed with scipy: the KD-tree radius graph
   (``cKDTree.query_pairs``) and ``csgraph.connected_components`` over core voxels, border voxels
   joining a neighbouring core's cluster (the same result as scikit-learn's weighted DBSCAN,
   several times faster here because scikit-learn sums the weights in a Python loop). Objects in
   the scenarios stand at least 3 cm apart, more than ``eps``.
3. Clusters with fewer than ``MIN_POINTS`` pixels (given at 640 x 480, scaled with the area of a
   pixel at the processing resolution), or whose top (98th percentile of the height)
   is below ``MIN_HEIGHT_M`` = 2 cm or below twice the local floor band (the floor's noise
   threshold there), are dropped: correlated depth noise on the floor makes such low blobs.
4. Occlusion repair: a nearer occluder (the arm, another object) can cut one object's image in
   two. Two clusters are merged when both border the same occluder region in the image, their tops
   are at the same height, the footprint of the union covers no visible floor (free space
   seen through it would prove they are separate objects), and the camera does not see past both
   between them on most lines across their gap (``_seen_between``: an occluder fills that gap with
   nearer pixels; two objects side by side show what is behind them), and, with a volumetric
   map (``DetectorInput.seen_free``), the map has not seen the floor between them free on most
   of the lines joining their nearest points (``_gap_seen_free``): what an occluder hides in this
   view, an earlier view may have seen. Without it an arm lying over many small objects merged
   them in a chain into one 0.4 x 0.7 m box (MANY seed 4, its viewpoint move), which then held
   the arm inside its inflation zone.

5. Crease repair: far away (sparse points, edge dropouts along the top edge) a box's top face can
   come apart from its sides. A *floating* cluster (its low end ``STACK_GAP_M`` above the other's)
   whose low end is at the other cluster's top height (within ``STACK_GAP_M`` + noise), within
   ``CREASE_XY_M`` of it horizontally, is merged with it when the union's footprint covers no
   visible floor: one obstacle from the floor to the top (objects stacked on each other become one
   envelope, which is conservative for planning).

Labels are left to geometry ("label by shape").
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from robonav.perception.detectors.base import Detection, DetectorInput
from robonav.perception.fitting import fit_rectangle

VOXEL_M = 0.008
CLUSTER_EPS_M = 0.018
MIN_WEIGHT = 6
MIN_POINTS = 40
MIN_HEIGHT_M = 0.02
#: Merge test: tops within this [m] (plus noise), union footprint at most this large [m].
MERGE_TOP_TOL_M = 0.02
MERGE_MAX_EXTENT_M = 0.45
STACK_GAP_M = 0.03
CREASE_XY_M = 0.04
#: Separate objects, not one split by an occluder: the camera sees past both between them along
#: more than this share of the lines across their gap (``_seen_between``), of at most
#: ``GAP_LINES`` lines, within ``GAP_NEAR_PX`` [px] of the narrowest, a pixel ``GAP_BEYOND_M`` [m]
#: deeper than both ends
OPEN_GAP_SHARE = 0.5
GAP_LINES = 40
GAP_NEAR_PX = 3.0
GAP_BEYOND_M = 0.05
#: Map test of a gap (``_gap_seen_free``): a line between two clusters is open when at least
#: ``FREE_LINE_FRACTION`` of its samples (every ``GAP_STEP_M`` along it, leaving out ``GAP_END_M``
#: at each end, at ``GAP_FLOOR_Z_M``: the floor's cell layer, carved free where the floor is seen)
#: lie in space the map has seen free; lines shorter than ``2 * GAP_END_M + GAP_STEP_M`` are
#: closed (no evidence).
FREE_LINE_FRACTION = 0.5
GAP_STEP_M = 0.01
GAP_END_M = 0.02
GAP_FLOOR_Z_M = 0.01
#: Visible floor grid for the free-space test: cell size [m].
FLOOR_CELL_M = 0.01


class GeometricDetector:
    name = "geometric"
    needs_segmentation = False

    def detect(self, frame: DetectorInput) -> list[Detection]:
        cand = frame.above_floor
        px = frame.intrinsics.width / 640.0  # pixel-unit constants are given at 640 x 480
        min_points = max(8, int(round(MIN_POINTS * px * px)))
        vv, uu = np.nonzero(cand)
        if len(vv) < min_points:
            return []
        pts = frame.points_base[vv, uu]
        keys = np.floor(pts / VOXEL_M).astype(np.int64)
        keys -= keys.min(axis=0)
        span = keys.max(axis=0) + 1
        flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
        _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        centres = np.stack([np.bincount(inverse, weights=pts[:, k]) for k in range(3)], axis=1) / counts[:, None]
        labels_vox = weighted_dbscan(centres, counts, CLUSTER_EPS_M, MIN_WEIGHT)
        labels = labels_vox[inverse]

        h, w = cand.shape
        flat_px = vv * w + uu
        order = np.argsort(labels, kind="stable")
        bounds = np.searchsorted(labels[order], np.arange(-1, labels_vox.max() + 2))
        hflat = frame.height_m.ravel()
        clusters = []
        for k in range(labels_vox.max() + 1):
            sel = order[bounds[k + 1]:bounds[k + 2]]
            if len(sel) < min_points:
                continue
            px = flat_px[sel]
            band = float(np.median(frame.floor_threshold_m.ravel()[px]))
            if np.percentile(hflat[px], 98) < max(MIN_HEIGHT_M, 2.0 * band):
                continue
            clusters.append(np.sort(flat_px[sel]))
        clusters = _merge_occlusion_splits(clusters, frame)
        out = []
        for idx in clusters:
            m = np.zeros(h * w, bool)
            m[idx] = True
            out.append(Detection(mask=m.reshape(h, w), label="", score=1.0, source=self.name))
        return out


def weighted_dbscan(points: np.ndarray, weights: np.ndarray, eps: float, min_weight: float) -> np.ndarray:
    """DBSCAN labels (-1 = noise) of ``points`` (N, d) with sample ``weights`` (N,), via scipy."""
    n = len(points)
    pairs = cKDTree(points).query_pairs(eps, output_type="ndarray")
    i, j = (pairs[:, 0], pairs[:, 1]) if len(pairs) else (np.zeros(0, int), np.zeros(0, int))
    wsum = weights.astype(float) + np.bincount(i, weights=weights[j], minlength=n) + np.bincount(j, weights=weights[i], minlength=n)
    core = wsum >= min_weight
    both = core[i] & core[j]
    graph = coo_matrix((np.ones(both.sum()), (i[both], j[both])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    labels = np.where(core, comp, -1)
    # border points: join the cluster of a core neighbour
    for a, b in ((i, j), (j, i)):
        sel = ~core[a] & core[b]
        labels[a[sel]] = comp[b[sel]]
    # renumber to 0..K-1
    uniq, inv = np.unique(labels, return_inverse=True)
    inv = inv.ravel()
    if len(uniq) and uniq[0] == -1:
        return inv - 1
    return inv


# ----------------------------------------------------------------------------- occlusion repair
def _floor_grid(frame: DetectorInput):
    """Occupancy grid (bool) of XY cells where the floor itself was seen, and its origin [m]."""
    floor_px = frame.usable & ~frame.above_floor & np.isfinite(frame.height_m)
    xy = frame.points_base[floor_px][:, :2]
    if len(xy) == 0:
        return None
    lo = xy.min(axis=0)
    idx = np.floor((xy - lo) / FLOOR_CELL_M).astype(np.int64)
    shape = idx.max(axis=0) + 1
    counts = np.bincount(idx[:, 0] * shape[1] + idx[:, 1], minlength=int(shape[0] * shape[1]))
    return counts.reshape(shape) >= 2, lo


def _floor_cells_inside(grid_info, centre, ext, yaw, shrink_m: float = 0.015) -> int:
    """Number of seen-floor cells inside the rectangle (shrunk by ``shrink_m`` per side)."""
    if grid_info is None:
        return 0
    grid, lo = grid_info
    ax, ay = max(ext[0] / 2 - shrink_m, 0.0), max(ext[1] / 2 - shrink_m, 0.0)
    if ax <= 0 or ay <= 0:
        return 0
    rad = math.hypot(ax, ay)
    i0 = np.floor((centre - rad - lo) / FLOOR_CELL_M).astype(int)
    i1 = np.floor((centre + rad - lo) / FLOOR_CELL_M).astype(int) + 1
    i0 = np.maximum(i0, 0)
    i1 = np.minimum(i1, grid.shape)
    if np.any(i1 <= i0):
        return 0
    sub = grid[i0[0]:i1[0], i0[1]:i1[1]]
    gx, gy = np.nonzero(sub)
    if len(gx) == 0:
        return 0
    cells = lo + (np.column_stack([gx + i0[0], gy + i0[1]]) + 0.5) * FLOOR_CELL_M
    c, s = math.cos(yaw), math.sin(yaw)
    d = cells - centre
    lx = d[:, 0] * c + d[:, 1] * s
    ly = -d[:, 0] * s + d[:, 1] * c
    return int(np.sum((np.abs(lx) <= ax) & (np.abs(ly) <= ay)))


def _gap_lines(pa: np.ndarray, pb: np.ndarray, slack: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lines across the gap between two point sets (N, 2) and (M, 2): each point of ``pa``
    joined to its nearest of ``pb``, those within 1.5 x the least such length + ``slack``, at
    most ``GAP_LINES`` (evenly picked); (starts, ends, lengths)."""
    d, k = cKDTree(pb).query(pa)
    near = d <= 1.5 * d.min() + slack
    starts, ends, lengths = pa[near], pb[k[near]], d[near]
    if len(starts) > GAP_LINES:
        pick = np.linspace(0, len(starts) - 1, GAP_LINES).round().astype(int)
        starts, ends, lengths = starts[pick], ends[pick], lengths[pick]
    return starts, ends, lengths


def _seen_between(a: np.ndarray, b: np.ndarray, ia: int, ib: int, lab: np.ndarray, frame: DetectorInput) -> float:
    """Share of the image lines across the gap between clusters ``a`` and ``b`` (flat pixel
    indices; ``ia``, ``ib`` their labels in ``lab``) along which the camera sees past both: a
    pixel between them deeper than both ends (by ``GAP_BEYOND_M`` plus 3 sigma). An occluder that
    cut one object in two fills the gap with nearer pixels; two objects side by side show what is
    behind them. The lines join each pixel of ``a`` (subsampled) to its nearest of ``b``, those
    within 1.5 x the least such distance + ``GAP_NEAR_PX``; lines with no pixel between count as
    closed."""
    shape = frame.depth_m.shape
    w = shape[1]
    pa = np.column_stack(np.divmod(a[:: max(1, len(a) // 400)], w)).astype(float)
    pb = np.column_stack(np.divmod(b, w)).astype(float)
    starts, ends, _ = _gap_lines(pa, pb, GAP_NEAR_PX)
    depth, sigma = frame.depth_m, frame.sigma_m
    lflat = lab.reshape(shape)
    open_lines = 0
    for s, e in zip(starts, ends):
        n = int(np.ceil(np.abs(e - s).max()))
        if n < 2:
            continue
        f = np.linspace(0.0, 1.0, n + 1)[1:-1, None]
        vu = np.unique(np.round(s + f * (e - s)).astype(int), axis=0)
        v, u = vu[:, 0], vu[:, 1]
        between = (lflat[v, u] != ia) & (lflat[v, u] != ib)
        v, u = v[between], u[between]
        if len(v) == 0:
            continue
        far = max(depth[int(s[0]), int(s[1])], depth[int(e[0]), int(e[1])])
        dz = depth[v, u]
        beyond = (dz > 0) & (dz > far + GAP_BEYOND_M + 3.0 * sigma[v, u])
        open_lines += int(beyond.sum() >= 2)
    return open_lines / max(len(starts), 1)


def _gap_seen_free(a: np.ndarray, b: np.ndarray, seen_free) -> float:
    """Share of the lines across the gap between two clusters (points (N, 3) [m], base frame)
    along which the map has seen the floor free (see ``FREE_LINE_FRACTION``), the lines of
    ``_gap_lines`` in XY (both subsampled, 1 cm slack). One solid object split by an occluder
    stands on the floor between its pieces; seen floor between two clusters means no object
    stands there (an object bridging it -- a board on legs -- is then two pieces, and what joins
    them is in the map: occupied where seen, unknown where not)."""
    starts, ends, lengths = _gap_lines(a[:: max(1, len(a) // 400), :2], b[:: max(1, len(b) // 400), :2], 0.01)
    open_lines = 0
    for s, e, length in zip(starts, ends, lengths):
        if length < 2 * GAP_END_M + GAP_STEP_M:
            continue
        t = np.arange(GAP_END_M, length - GAP_END_M + 1e-9, GAP_STEP_M) / length
        xy = s + t[:, None] * (e - s)
        open_lines += int(np.mean(seen_free(np.column_stack([xy, np.full(len(xy), GAP_FLOOR_Z_M)]))) >= FREE_LINE_FRACTION)
    return open_lines / max(len(starts), 1)


def _ring(idx: np.ndarray, shape: tuple[int, int], width: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat pixel indices within ``width`` of the pixels ``idx`` but not among them."""
    h, w = shape
    vv, uu = np.divmod(idx, w)
    v0, v1 = max(vv.min() - width, 0), min(vv.max() + width + 1, h)
    u0, u1 = max(uu.min() - width, 0), min(uu.max() + width + 1, w)
    sub = np.zeros((v1 - v0, u1 - u0), bool)
    sub[vv - v0, uu - u0] = True
    ring = ndimage.binary_dilation(sub, iterations=width) & ~sub
    rv, ru = np.nonzero(ring)
    return (rv + v0) * w + (ru + u0)


def _merge_occlusion_splits(clusters: list[np.ndarray], frame: DetectorInput) -> list[np.ndarray]:
    """Merge clusters (flat pixel index arrays) that one occluder split (see the module docstring)."""
    if len(clusters) < 2:
        return clusters
    shape = frame.depth_m.shape
    px = frame.intrinsics.width / 640.0
    ring_px = max(2, int(round(4 * px)))
    # connected regions of the (slightly dilated) arm mask, computed on its bounding box
    it = max(1, int(round(2 * px)))
    arm_lab = np.zeros(shape, np.int32)
    av, au = np.nonzero(frame.self_removed)
    if len(av):
        v0, v1 = max(av.min() - it, 0), min(av.max() + it + 1, shape[0])
        u0, u1 = max(au.min() - it, 0), min(au.max() + it + 1, shape[1])
        arm_lab[v0:v1, u0:u1], _ = ndimage.label(ndimage.binary_dilation(frame.self_removed[v0:v1, u0:u1], iterations=it))
    arm_flat = arm_lab.ravel()
    lab = np.full(shape[0] * shape[1], -1, np.int32)
    for k, idx in enumerate(clusters):
        lab[idx] = k
    hflat, dflat, sflat = frame.height_m.ravel(), frame.depth_m.ravel(), frame.sigma_m.ravel()
    pflat = frame.points_base.reshape(-1, 3)
    stats = []
    for idx in clusters:
        ring = _ring(idx, shape, ring_px)
        pts = pflat[idx]
        stats.append(dict(arms=set(np.unique(arm_flat[ring]).tolist()) - {0},
                          neighbours=set(np.unique(lab[ring]).tolist()) - {-1},
                          top=float(np.percentile(hflat[idx], 95)), low=float(np.percentile(hflat[idx], 5)),
                          pts=pts, tree=cKDTree(pts[:: max(1, len(pts) // 300), :2]),
                          sigma=float(np.median(sflat[idx])), depth=float(np.median(dflat[idx]))))
    grid_info = None
    parent = list(range(len(clusters)))  # union-find

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(clusters)):
        for j in range(i + 1, len(clusters)):
            a, b = stats[i], stats[j]
            upper, lower = (a, b) if a["low"] > b["low"] else (b, a)
            noise = 3 * max(a["sigma"], b["sigma"])
            if (upper["low"] > lower["low"] + STACK_GAP_M and abs(upper["low"] - lower["top"]) < STACK_GAP_M + noise
                    and upper["tree"].sparse_distance_matrix(lower["tree"], CREASE_XY_M).nnz > 0):
                xy = np.vstack([a["pts"][::max(1, len(a["pts"]) // 400), :2], b["pts"][::max(1, len(b["pts"]) // 400), :2]])
                centre, ext, yaw = fit_rectangle(xy, max(a["sigma"], b["sigma"]))
                if grid_info is None:
                    grid_info = _floor_grid(frame)
                if _floor_cells_inside(grid_info, centre, ext, yaw) <= 3:
                    parent[root(j)] = root(i)
                    continue
            occluded = bool(a["arms"] & b["arms"])
            if not occluded:
                nearer = min(a["depth"], b["depth"])
                occluded = any(stats[k]["depth"] < nearer for k in (a["neighbours"] & b["neighbours"]) - {i, j})
            if not occluded:
                continue
            if abs(a["top"] - b["top"]) > MERGE_TOP_TOL_M + 3 * max(a["sigma"], b["sigma"]):
                continue
            xy = np.vstack([a["pts"][::max(1, len(a["pts"]) // 400), :2], b["pts"][::max(1, len(b["pts"]) // 400), :2]])
            if np.ptp(xy[:, 0]) > MERGE_MAX_EXTENT_M * 1.5 or np.ptp(xy[:, 1]) > MERGE_MAX_EXTENT_M * 1.5:
                continue
            centre, ext, yaw = fit_rectangle(xy, max(a["sigma"], b["sigma"]))
            if ext.max() > MERGE_MAX_EXTENT_M:
                continue
            if grid_info is None:
                grid_info = _floor_grid(frame)
            if _floor_cells_inside(grid_info, centre, ext, yaw) > 3:
                continue
            if _seen_between(clusters[i], clusters[j], i, j, lab, frame) > OPEN_GAP_SHARE:
                continue
            if frame.seen_free is not None and _gap_seen_free(a["pts"], b["pts"], frame.seen_free) > OPEN_GAP_SHARE:
                continue
            parent[root(j)] = root(i)
    groups: dict[int, list[np.ndarray]] = {}
    for i, idx in enumerate(clusters):
        groups.setdefault(root(i), []).append(idx)
    return [np.sort(np.concatenate(g)) for g in groups.values()]
