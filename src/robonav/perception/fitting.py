"""Geometry of one segmented object: support point, footprint, dimensions and shape.

Input: the object's measured points in the base frame (N, 3) [m], the fitted floor and the
sensor's per-point RMS depth error. Heights are measured above the fitted floor (h = n . p + d).

* **Paper's estimator** (Section II): ground-support region ``B_i = {p : h(p) <= h_min + eps}``
  (``eps`` = ``PAPER_EPS_M`` = 1 cm) and ``p_i = mean(B_i)``. One view sees only the near side of an
  object, so ``p_i`` lies on the visible bottom edge, not under the object's centre.
* **Footprint estimator** (ours, the default): fit the full footprint in the XY plane and put the
  support point at its centre, on the floor. The camera sees the top face and the near side faces;
  their XY projection covers the whole footprint of a box (the top face) or the whole disc of a
  cylinder (top disc + the visible arc of the side), so the unseen back side is completed by the
  symmetry of the fitted rectangle / circle:

  - box: minimum-area rectangle of the convex hull of the XY projection of the top face (yaw from
    the rectangle's axes, i.e. the principal axes of the footprint), with noise-corrected extents
    (see ``fit_rectangle``); ``robonav.perception.occlusion`` then grows sides hidden by an occluder;
  - cylinder: circle fitted by robust least squares (Gauss-Newton with Huber weights) to the
    side-surface points, started from the top disc (centre = disc centroid, radius from the disc's
    second moment);
  - sphere: robust 3D sphere fit tangent to the floor (centre height = radius) when it rests on it;
    a grounded sphere whose top rises well above the points' top is no candidate (``SPHERE_TOP_BANDS``:
    the camera looks down on the objects, so a sphere's top is seen; a bowl fits a far taller ball);
  - each primitive holds its own points (``COVER_PERCENTILE``): the rectangle fitted to a box's top is
    grown to what stands out under it (a plate, a foot), a cylinder's radius to its points' spread
    (a bowl's rim, which a circle fitted between rim and lower wall leaves out).

* **Dimensions** ``Delta_i``: an orientation-aware bounding volume (vertical axis, yaw from the
  footprint) from the floor to the top face (median height of the top band).
* **Shape** ``g_i`` from fit residuals: every model is fitted, each point's distance to the fitted
  surface is measured, and the trimmed RMS over the object's points (normalised by its sensor
  noise) scores the model. Box and cylinder are told apart mainly by the *footprint residual*: the
  fraction of the points outside the ellipse inscribed in the footprint rectangle (about 21 % for a
  filled rectangle, near 0 for a disc); small spheres, which a cylinder fits within the noise, by
  the image outline as well (``silhouette_fill``). See ``classify_shape`` and its constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from robonav.perception.floor import Plane
from robonav.world.primitives import box_sdf, cylinder_sdf

#: Tolerance of the paper's ground-support region [m].
PAPER_EPS_M = 0.01
#: An object whose lowest visible point is within this of the floor threshold rests on the floor [m].
GROUNDED_TOL_M = 0.03
#: Points used for least-squares fits (a seeded subsample beyond this).
MAX_FIT_POINTS = 400
#: Shape rule (tuned on S3/S4 seeds 0-19 with noise; the benchmark also runs held-out seeds):
#: sphere when ln(sphere score / best flat-topped score) + SILHOUETTE_WEIGHT * (silhouette fill -
#: SILHOUETTE_REF) < SPHERE_LOG_RATIO and the footprint is round (corner fraction <
#: SPHERE_MAX_CORNER_FRACTION); otherwise box when corner_fraction - BOX_SCORE_WEIGHT *
#: ln(box score / cylinder score) > BOX_CORNER_FRACTION, else cylinder. (Small spheres fit a
#: cylinder within the noise; their round image outline tells them apart.)
SPHERE_LOG_RATIO = -0.2
SILHOUETTE_WEIGHT = 4.0
SILHOUETTE_REF = 0.78
SPHERE_MAX_CORNER_FRACTION = 0.11
#: A fitted sphere may be at most this times the points' smaller horizontal extent in radius.
ROUND_MAX_RADIUS_PER_EXTENT = 0.75
#: A grounded sphere's top may rise at most this many height bands above the points' top: the
#: camera looks down on the objects, so a sphere's top is in view, and a taller sphere fills space
#: the rays passed through (a low, wide object -- a bowl, a plate -- fits a sphere far taller than it).
SPHERE_TOP_BANDS = 2.0
#: A fitted primitive holds its own points: a cylinder's radius covers this percentile of their
#: distances from its axis, a box's footprint this percentile of their coordinates along each of its
#: axes (less twice the noise): a circle fitted between a bowl's rim and its lower wall, or a
#: rectangle fitted to the top of an L, would leave the rest of the object out.
COVER_PERCENTILE = 98.0
BOX_CORNER_FRACTION = 0.07
BOX_SCORE_WEIGHT = 0.08


@dataclass(frozen=True)
class ShapeFit:
    """One fitted primitive. ``center_xy`` (2,) [m]; ``bottom_h`` height of the bottom above the
    floor [m]; ``dims``: box (sx, sy, sz), cylinder (r, h), sphere (r,) [m]; ``yaw`` [rad] (box);
    ``residual_m`` trimmed RMS point-to-surface distance [m]; ``score`` = residual / noise."""

    shape: str
    center_xy: np.ndarray
    bottom_h: float
    dims: tuple[float, ...]
    yaw: float
    residual_m: float
    score: float
    features: dict = field(default_factory=dict)

    @property
    def height(self) -> float:
        return {"box": lambda d: d[2], "cylinder": lambda d: d[1], "sphere": lambda d: 2 * d[0]}[self.shape](self.dims)

    @property
    def footprint_radius(self) -> float:
        if self.shape == "box":
            return 0.5 * math.hypot(self.dims[0], self.dims[1])
        return self.dims[0]


@dataclass(frozen=True)
class ObjectGeometry:
    """Everything measured about one object (base frame, metres)."""

    fit: ShapeFit
    alternatives: dict[str, ShapeFit]
    points: int
    grounded: bool
    support_footprint: np.ndarray
    support_paper: np.ndarray
    sigma_m: float
    corner_fraction: float
    top_h: float
    extras: dict = field(default_factory=dict)

    @property
    def support(self) -> np.ndarray:
        return self.support_footprint


# ----------------------------------------------------------------------------- distances
def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _features(res: np.ndarray, sigma: float) -> dict:
    """Diagnostics of a fit: untrimmed RMS residual over the noise sigma."""
    return {"rms100": float(np.sqrt(np.mean((res / sigma) ** 2)))}


def _trimmed_rms(res: np.ndarray, keep: float = 0.9) -> float:
    a = np.sort(np.abs(res))
    n = max(1, int(math.ceil(keep * len(a))))
    return float(np.sqrt(np.mean(a[:n] ** 2)))


# ----------------------------------------------------------------------------- footprints
def min_area_rectangle(xy: np.ndarray) -> tuple[float, np.ndarray]:
    """Yaw [rad] in [0, pi/2) of the minimum-area rectangle of points (N, 2), and their hull."""
    try:
        hull = xy[ConvexHull(xy).vertices]
    except (QhullError, ValueError):
        return 0.0, xy
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), math.pi / 2))
    c, s = np.cos(angles), np.sin(angles)
    # hull points in every candidate frame at once: (K, H)
    x = hull[:, 0][None, :] * c[:, None] + hull[:, 1][None, :] * s[:, None]
    y = -hull[:, 0][None, :] * s[:, None] + hull[:, 1][None, :] * c[:, None]
    area = np.ptp(x, axis=1) * np.ptp(y, axis=1)
    return float(angles[int(np.argmin(area))]), hull


def _edge_fraction(width: float, sigma: float) -> float:
    """Mass of a uniform [0, width] distribution blurred by N(0, sigma^2) that lies beyond one edge."""
    return float(np.clip(sigma / (max(width, 1e-6) * math.sqrt(2 * math.pi)), 0.0, 0.2))


def fit_rectangle(xy: np.ndarray, sigma_xy: float, noise_dir_xy: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Oriented footprint rectangle: centre (2,), full extents (2,), yaw [rad] of the first extent.

    Yaw from the minimum-area rectangle of the hull, refined by the robust area. Extents along each axis from percentiles of
    the points' coordinates: blurring a uniform face of width W by depth noise of RMS s along the
    axis puts a mass s / (W sqrt(2 pi)) beyond each true edge, so the percentiles at that level
    are unbiased edge estimates (two iterations, starting from the 1 / 99 percentiles). Depth noise
    acts along the viewing ray: ``noise_dir_xy`` (2,) is the horizontal part of the unit ray, and the
    noise along an axis a is ``sigma_xy * |noise_dir_xy . a|`` (isotropic when None)."""
    yaw0, _ = min_area_rectangle(xy)
    # the hull's rectangle follows stray noisy points: refine the yaw by the robust (2 / 98
    # percentile) area over +-4 deg, all candidate angles at once
    cand = yaw0 + np.deg2rad(np.arange(-4.0, 4.01, 0.5))
    c, s = np.cos(cand), np.sin(cand)
    rx = xy[:, 0][None, :] * c[:, None] + xy[:, 1][None, :] * s[:, None]
    ry = -xy[:, 0][None, :] * s[:, None] + xy[:, 1][None, :] * c[:, None]
    qx = np.percentile(rx, [2.0, 98.0], axis=1)
    qy = np.percentile(ry, [2.0, 98.0], axis=1)
    yaw = float(cand[int(np.argmin((qx[1] - qx[0]) * (qy[1] - qy[0])))])
    R = _rot(yaw)
    r = xy @ R
    lo, hi = np.percentile(r, [1.0, 99.0], axis=0)
    for k in range(2):
        s_axis = sigma_xy if noise_dir_xy is None else sigma_xy * abs(float(noise_dir_xy @ R[:, k]))
        for _ in range(2):
            f = _edge_fraction(hi[k] - lo[k], s_axis)
            lo[k], hi[k] = np.percentile(r[:, k], [100 * f, 100 * (1 - f)])
    ext = np.maximum(hi - lo, 0.01)
    centre = R @ ((lo + hi) / 2)
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2
    return centre, ext, float(yaw)


def _cover_rectangle(rect, xy: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray, float]:
    """``rect`` (fitted to the top's points) grown, side by side, to hold ``COVER_PERCENTILE`` of all
    the object's points ``xy`` (less twice the noise): what stands out under the top -- a foot, a
    flange, the lower arm of an L -- is the object too."""
    centre, ext, yaw = rect
    R = _rot(yaw)
    r = (xy - centre) @ R
    lo_p, hi_p = np.percentile(r, [100.0 - COVER_PERCENTILE, COVER_PERCENTILE], axis=0)
    lo = np.minimum(-ext / 2, lo_p + 2.0 * sigma)
    hi = np.maximum(ext / 2, hi_p - 2.0 * sigma)
    return centre + R @ ((lo + hi) / 2), hi - lo, yaw


def spread_rectangle(xy: np.ndarray, sigma_xy: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The rectangle that holds the points' whole noisy spread (0.5 / 99.5 percentiles + half a
    sigma per side), the reference for the footprint residual ``corner_fraction``."""
    yaw, _ = min_area_rectangle(xy)
    R = _rot(yaw)
    lo, hi = np.percentile(xy @ R, [0.5, 99.5], axis=0)
    lo, hi = lo - 0.5 * sigma_xy, hi + 0.5 * sigma_xy
    return R @ ((lo + hi) / 2), np.maximum(hi - lo, 0.01), float(yaw)


def corner_fraction(xy: np.ndarray, centre: np.ndarray, ext: np.ndarray, yaw: float) -> float:
    """Fraction of points outside the ellipse inscribed in the rectangle (footprint residual)."""
    r = (xy - centre) @ _rot(yaw)
    e = (r[:, 0] / (ext[0] / 2)) ** 2 + (r[:, 1] / (ext[1] / 2)) ** 2
    return float(np.mean(e > 1.0))


def fit_circle_kasa(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic (Kasa) circle fit: centre (2,), radius."""
    A = np.column_stack([2 * xy, np.ones(len(xy))])
    b = (xy ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2]
    return c, float(math.sqrt(max(sol[2] + c @ c, 1e-8)))


def _huber_weights(res: np.ndarray, scale: float) -> np.ndarray:
    a = np.abs(res)
    return np.where(a <= scale, 1.0, scale / np.maximum(a, 1e-12))


def fit_circle_robust(xy: np.ndarray, c0: np.ndarray, r0: float, scale: float, iters: int = 8) -> tuple[np.ndarray, float]:
    """Geometric circle fit (Gauss-Newton with Huber weights, i.e. IRLS) from ``(c0, r0)``."""
    x = np.array([c0[0], c0[1], r0], dtype=float)
    for _ in range(iters):
        d = xy - x[:2]
        rho = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
        res = rho - x[2]
        J = np.column_stack([-d[:, 0] / rho, -d[:, 1] / rho, -np.ones(len(xy))])
        w = _huber_weights(res, scale)
        JW = J * w[:, None]
        try:
            step = np.linalg.solve(JW.T @ J + 1e-9 * np.eye(3), -JW.T @ res)
        except np.linalg.LinAlgError:
            break
        x += step
        if np.linalg.norm(step) < 1e-5:
            break
    return x[:2], float(abs(x[2]))


def fit_sphere_robust(P: np.ndarray, x0: np.ndarray, scale: float, bottom: float | None, iters: int = 10) -> np.ndarray:
    """Geometric sphere fit by IRLS. With ``bottom`` given the sphere rests on it (centre height =
    bottom + r; parameters cx, cy, r), else parameters cx, cy, cz, r."""
    x = np.array(x0, dtype=float)
    for _ in range(iters):
        if bottom is not None:
            c = np.array([x[0], x[1], bottom + x[2]])
        else:
            c = x[:3]
        d = P - c
        dist = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        res = dist - x[-1]
        u = d / dist[:, None]
        if bottom is not None:
            J = np.column_stack([-u[:, 0], -u[:, 1], -u[:, 2] - 1.0])
        else:
            J = np.column_stack([-u, -np.ones(len(P))])
        w = _huber_weights(res, scale)
        JW = J * w[:, None]
        try:
            step = np.linalg.solve(JW.T @ J + 1e-9 * np.eye(J.shape[1]), -JW.T @ res)
        except np.linalg.LinAlgError:
            break
        x += step
        x[-1] = max(x[-1], 0.005)
        if np.linalg.norm(step) < 1e-5:
            break
    return x


# ----------------------------------------------------------------------------- models
def _fit_box(P: np.ndarray, top: float, bottom: float, sigma: float, rect) -> ShapeFit:
    centre, ext, yaw = rect
    sz = max(top - bottom, 0.005)
    local_xy = (P[:, :2] - centre) @ _rot(yaw)
    local = np.column_stack([local_xy, P[:, 2] - (bottom + sz / 2)])
    res = box_sdf(local, np.array([ext[0] / 2, ext[1] / 2, sz / 2]))
    rms = _trimmed_rms(res)
    return ShapeFit("box", centre, bottom, (float(ext[0]), float(ext[1]), float(sz)), yaw, rms, rms / sigma,
                    _features(res, sigma))


def _fit_cylinder(P: np.ndarray, top: float, bottom: float, band: float, sigma: float) -> ShapeFit:
    H = max(top - bottom, 0.005)
    top_pts = P[P[:, 2] > top - band, :2]
    side = P[(P[:, 2] <= top - band), :2]
    if len(top_pts) >= 10:
        c0 = top_pts.mean(axis=0)
        r0 = math.sqrt(max(2.0 * np.mean(((top_pts - c0) ** 2).sum(axis=1)) - sigma ** 2, 1e-6))
    else:
        c0, r0 = fit_circle_kasa(P[:, :2])
    if len(side) >= 15:
        c, r = fit_circle_robust(side, c0, r0, max(1.5 * sigma, 1e-3))
        # a wild side fit (few, noisy side points): keep the top-disc estimate
        if np.linalg.norm(c - c0) > max(0.5 * r0, 0.02) or not 0.5 * r0 < r < 2.0 * r0:
            c, r = c0, r0
    else:
        c, r = c0, r0
    rho = np.hypot(P[:, 0] - c[0], P[:, 1] - c[1])
    # the cylinder holds what was seen of the object: a shape that narrows downward (a bowl, a
    # cup's flared rim) fits a circle between its rim and its lower wall, inside the rim
    r = max(float(r), float(np.percentile(rho, COVER_PERCENTILE)) - 2.0 * sigma)
    res = cylinder_sdf(rho, P[:, 2] - (bottom + H / 2), r, H / 2)
    rms = _trimmed_rms(res)
    return ShapeFit("cylinder", np.asarray(c, float), bottom, (r, float(H)), 0.0, rms, rms / sigma, _features(res, sigma))


def _fit_sphere(P: np.ndarray, top: float, bottom: float, grounded: bool, sigma: float, view_xy: np.ndarray) -> ShapeFit:
    r0 = max((top - bottom) / 2, 0.01)
    c_xy0 = P[:, :2].mean(axis=0) + 0.4 * r0 * view_xy  # visible cap is on the camera's side
    scale = max(1.5 * sigma, 1e-3)
    if grounded:
        x = fit_sphere_robust(P, [c_xy0[0], c_xy0[1], r0], scale, bottom)
        c = np.array([x[0], x[1], bottom + x[2]])
    else:
        x = fit_sphere_robust(P, [c_xy0[0], c_xy0[1], top - r0, r0], scale, None)
        c = x[:3]
    r = float(x[-1])
    cz = float(c[2])
    res = np.linalg.norm(P - c, axis=1) - r
    rms = _trimmed_rms(res)
    return ShapeFit("sphere", np.array(x[:2], float), cz - r, (r,), 0.0, rms, rms / sigma, _features(res, sigma))


def silhouette_fill(mask_v: np.ndarray, mask_u: np.ndarray) -> float:
    """Area of the convex hull of an object's image mask over its minimum-area bounding rectangle
    (rotated: the wide-angle camera tilts vertical edges): pi/4 = 0.785 for a sphere's elliptical
    outline, about 0.9 for an upright cylinder (straight sides between two elliptic caps). NaN for
    tiny masks."""
    if len(mask_v) < 30:
        return float("nan")
    # the hull of a mask is the hull of each row's leftmost and rightmost pixels (rows sorted)
    if np.all(np.diff(mask_v) >= 0) and np.all((np.diff(mask_u) > 0) | (np.diff(mask_v) > 0)):
        v, u = mask_v, mask_u  # already in row-major order (flat pixel indices sorted)
    else:
        order = np.lexsort((mask_u, mask_v))
        v, u = mask_v[order], mask_u[order]
    starts = np.flatnonzero(np.r_[True, np.diff(v) != 0])
    ends = np.r_[starts[1:] - 1, len(v) - 1]
    pts = np.column_stack([np.r_[u[starts], u[ends]], np.r_[v[starts], v[ends]]]).astype(float)
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return float("nan")
    hp = pts[hull.vertices]
    yaw, _ = min_area_rectangle(hp)
    r = hp @ _rot(yaw)
    bbox = (np.ptp(r[:, 0]) + 1) * (np.ptp(r[:, 1]) + 1)
    return float(hull.volume / bbox)


def classify_shape(box_score: float, cylinder_score: float, sphere_score: float, corner_frac: float,
                   silhouette: float = float("nan")) -> str:
    """Shape from the fit residual scores, the footprint residual and the image outline."""
    flat = max(min(box_score, cylinder_score), 1e-9)
    sil = silhouette if math.isfinite(silhouette) else SILHOUETTE_REF
    sphere_evidence = math.log(max(sphere_score, 1e-9) / flat) + SILHOUETTE_WEIGHT * (sil - SILHOUETTE_REF)
    if sphere_evidence < SPHERE_LOG_RATIO and corner_frac < SPHERE_MAX_CORNER_FRACTION:
        return "sphere"
    z = corner_frac - BOX_SCORE_WEIGHT * math.log(max(box_score, 1e-9) / max(cylinder_score, 1e-9))
    return "box" if z > BOX_CORNER_FRACTION else "cylinder"


def fit_object(points: np.ndarray, floor: Plane, sigma_m: np.ndarray, floor_threshold_m: float,
               camera_position: np.ndarray, rng: np.random.Generator,
               shape_hint: str | None = None, silhouette: float = float("nan")) -> ObjectGeometry:
    """Fit one object. ``points`` (N, 3) base frame [m]; ``sigma_m`` (N,) RMS depth error [m];
    ``floor_threshold_m`` the height below which the detector treated points as floor here.
    ``shape_hint`` forces the model (e.g. from a label), else the residuals decide."""
    points = np.asarray(points, dtype=np.float64)
    sigma_m = np.asarray(sigma_m, dtype=np.float64)
    h_all = floor.height(points)
    P_full = np.column_stack([points[:, :2], h_all])
    sigma = float(max(np.median(sigma_m), 0.002))

    # paper's estimator: mean of the ground-support region, in the base frame
    h_min = float(h_all.min())
    B = points[h_all <= h_min + PAPER_EPS_M]
    support_paper = B.mean(axis=0)

    P = P_full
    if len(P) > MAX_FIT_POINTS:
        P = P[rng.choice(len(P), MAX_FIT_POINTS, replace=False)]
    h_lo = float(np.percentile(h_all, 2))
    grounded = h_lo <= floor_threshold_m + GROUNDED_TOL_M
    bottom = 0.0 if grounded else h_lo
    band = max(0.012, 3.0 * sigma)
    t0 = float(np.percentile(h_all, 99))
    top = float(np.median(h_all[h_all >= t0 - band]))
    top = max(top, bottom + 0.005)

    view = P[:, :3].mean(axis=0) - np.asarray(camera_position)
    ray = view / max(np.linalg.norm(view), 1e-9)
    top_xy = P[P[:, 2] > top - band, :2]
    rect_xy = top_xy if len(top_xy) >= 40 else P[:, :2]
    rect = fit_rectangle(rect_xy, sigma, ray[:2])
    if rect_xy is top_xy:
        rect = _cover_rectangle(rect, P[:, :2], sigma)
    box = _fit_box(P, top, bottom, sigma, rect)
    cyl = _fit_cylinder(P, top, bottom, band, sigma)
    fits = {"box": box, "cylinder": cyl}
    spread = spread_rectangle(P[:, :2], sigma)
    cf = corner_fraction(P[:, :2], *spread)
    # the sphere rule needs a round footprint: with a square-cornered one the sphere is not fitted
    if cf < SPHERE_MAX_CORNER_FRACTION or shape_hint == "sphere":
        view_xy = -ray[:2] / max(np.linalg.norm(ray[:2]), 1e-9)
        sph = _fit_sphere(P, t0, bottom, grounded, sigma, view_xy)
        # a visible sphere's points span about its diameter; a far larger sphere fitted to a
        # sliver (an object mostly hidden) is no explanation of it
        fits_extent = sph.dims[0] <= ROUND_MAX_RADIUS_PER_EXTENT * float(spread[1].min()) + 2 * sigma
        fits_top = not grounded or 2.0 * sph.dims[0] <= t0 + SPHERE_TOP_BANDS * band
        if (fits_extent and fits_top) or shape_hint == "sphere":
            fits["sphere"] = sph
    if shape_hint in fits:
        chosen = fits[shape_hint]
    else:
        sph_score = fits["sphere"].score if "sphere" in fits else math.inf
        chosen = fits[classify_shape(box.score, cyl.score, sph_score, cf, silhouette)]
    zf = float(floor.z_at(*chosen.center_xy)) if grounded else float(floor.z_at(*chosen.center_xy) + chosen.bottom_h)
    support_fp = np.array([chosen.center_xy[0], chosen.center_xy[1], zf])
    return ObjectGeometry(fit=chosen, alternatives=fits, points=int(len(points)), grounded=bool(grounded),
                          support_footprint=support_fp, support_paper=support_paper, sigma_m=sigma,
                          corner_fraction=cf, top_h=top, extras={"silhouette_fill": silhouette})
