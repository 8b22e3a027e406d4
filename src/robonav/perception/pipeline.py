"""``perceive``: one measured RGB-D frame -> a planning-ready scene report (OSUM).

    Frame (robonav.sensing.frame: images, camera model and pose, joint state, sensor model) ->
    [optional decimation, DECIMATION] -> self filter (robot rendered at the frame's q) ->
    organised cloud (base frame) -> RANSAC floor -> detector (instance masks) ->
    per-object geometry (support point, footprint, size, shape) -> zones, distances, risk ->
    SceneReport (robonav-report/1) + Primitives for planning

The frame's source does not matter: the simulated camera
(:class:`robonav.sensing.sim_camera.SimCamera`), a recording or a real camera. ``frame.q`` is the
joint state the robot reported, used by the self filter and for the tool position;
``frame.sensor`` the depth noise model the thresholds scale with (None: ideal depth).
:func:`perceive_world` captures a frame of a :class:`SimWorld` and perceives it (the simulated
sensor's noise from one seeded generator, perception's random choices from another of the same
seed, so a recorded frame perceived later gives the live report). Region of
interest: points within ``ROI_RADIUS_M`` = 1.6 m of the base axis and ``ROI_Z_M`` in height
(the workspace and its surroundings, where S2's outside obstacles stand).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import ndimage

from robonav.errors import InputError
from robonav.numeric import rounded, rounded_list
from robonav.perception.cloud import organised_points, project, rays_base
from robonav.perception.decimate import decimate_depth, decimate_nearest, decimated_intrinsics, upsample_nearest
from robonav.perception.detectors import DEFAULT_DETECTOR, make_detector
from robonav.perception.detectors.base import DetectorInput
from robonav.perception.fitting import ObjectGeometry, fit_object, silhouette_fill
from robonav.perception.flat import flat_pixels
from robonav.perception.floor import NOMINAL_FLOOR, Plane, fit_floor
from robonav.perception.bounding import bound_primitive
from robonav.perception.handoff import report_to_primitives
from robonav.perception.occlusion import complete_box
from robonav.perception.occupancy import FREE, OccupancyGrid, OccupancyMap
from robonav.perception.report import FloorEstimate, ObstacleAnalysis, OccupancySummary, ReportObject, SceneReport
from robonav.perception.robot_volume import RobotVolume
from robonav.perception.robot_distance import robot_obstacle_distances
from robonav.perception.selffilter import SelfMask, self_filter
from robonav.perception.uncertainty import object_uncertainty
from robonav.perception.zones import classify_zone, footprint_radius, risk_level
from robonav.sensing.camera import CameraIntrinsics
from robonav.sensing.frame import Frame
from robonav.sensing.sim_camera import sim_camera
from robonav.text import sanitize_label
from robonav.world import workspace as ws
from robonav.world.primitives import Primitive, primitive_sdf

ROI_RADIUS_M = 1.6
ROI_Z_M = (-0.15, 1.5)
#: Points closer to the floor than this (or 3 vertical noise sigmas, if larger) are floor [m].
FLOOR_BAND_MIN_M = 0.008
#: Noise sigma assumed for thresholds when noise is off [m] (rendering precision, fit tolerance).
IDEAL_SIGMA_M = 0.001
#: Safety checks of the report.
SAFE_ROBOT_DISTANCE_M = 0.02
VIEW_BLOCKED_FRACTION = 0.25
#: Workspace floor sampling for the visible fraction [m].
VISIBILITY_STEP_M = 0.02
SUPPORT_ESTIMATORS = ("footprint", "paper")
#: Processing resolution: the measured frame can be decimated by this factor (the RealSense
#: decimation filter). 2 saves about a fifth of the CPU time but lost precision (0.91 against
#: 0.98) and coverage on the S3/S4 benchmark, so the default is the full 640 x 480.
DECIMATION = 1
#: Above-floor points count as obstacle hits in the occupancy map only this many floor bands up
#: (correlated noise on the floor reaches just above the band).
HIT_BAND_FACTOR = 1.5
#: Flat objects lower than the floor band, seen by colour, go into the map as obstacle hits
#: (:mod:`robonav.perception.flat`).
FLAT_OBJECTS = True
#: Random usable pixels the floor is fitted to (seeded).
FLOOR_FIT_PIXELS = 20000


@dataclass(frozen=True)
class Perception:
    """Result of :func:`perceive`.

    ``report``: the scene report; ``primitives``: its collision objects for planning;
    ``frame``: the measured (noisy) 640 x 480 frame; ``instance_mask`` (H, W) int32 at the frame's
    resolution: index into ``report.objects`` per pixel, -1 elsewhere; ``robot_mask`` (H, W) the
    self filter's robot pixels at that resolution; ``self_mask``: the self filter's output at the
    processing resolution (``processing_depth_m``, ``processing_intrinsics``); ``geometries``:
    per-object fits (same order as ``report.objects``); ``occupancy``: the volumetric map this
    frame was fused into (:mod:`robonav.perception.occupancy`), ``grid`` its labels after this
    frame; ``timings`` [s] (wall, per stage); ``cpu`` [s]: the same stages' process CPU time
    (``report`` includes ``bound`` in both; ``robonav bench perception-speed`` reports them).
    """

    report: SceneReport
    primitives: list[Primitive]
    frame: Frame
    instance_mask: np.ndarray
    self_mask: SelfMask
    geometries: list[ObjectGeometry]
    floor: Plane
    robot_mask: np.ndarray
    processing_depth_m: np.ndarray
    processing_intrinsics: CameraIntrinsics
    occupancy: OccupancyMap | None = None
    grid: OccupancyGrid | None = None
    timings: dict[str, float] = field(default_factory=dict)
    cpu: dict[str, float] = field(default_factory=dict)

    @property
    def masks(self) -> list[np.ndarray]:
        return [self.instance_mask == i for i in range(len(self.report.objects))]


_RAY_Z: dict = {}


def _ray_z(intr: CameraIntrinsics, T_base_cam: np.ndarray) -> np.ndarray:
    """|z| of each pixel's base-frame ray per unit depth (how much depth noise is vertical); cached."""
    key = (intr, np.round(np.asarray(T_base_cam)[:3, :3], 12).tobytes())
    rz = _RAY_Z.get(key)
    if rz is None:
        if len(_RAY_Z) > 8:
            _RAY_Z.clear()
        rz = _RAY_Z[key] = np.abs(rays_base(intr, T_base_cam)[..., 2]).astype(np.float32)
    return rz


def _check_q(q) -> np.ndarray:
    try:
        qa = np.asarray(q, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"q: expected 7 finite joint angles [rad], got {q!r}") from None
    if qa.shape != (7,) or not np.all(np.isfinite(qa)):
        raise InputError(f"q: expected 7 finite joint angles [rad], got {qa.size} values")
    return qa


def _check_goal(goal) -> np.ndarray | None:
    if goal is None:
        return None
    if hasattr(goal, "position"):
        goal = goal.position
    try:
        g = np.asarray(goal, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"goal: expected 3 finite numbers X Y Z [m], got {goal!r}") from None
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InputError(f"goal: expected 3 finite numbers X Y Z [m], got {goal!r}")
    return g


def _visible_fraction(intr: CameraIntrinsics, T_base_cam: np.ndarray, points: np.ndarray, usable: np.ndarray,
                      height: np.ndarray, floor_thr: np.ndarray) -> float:
    """Fraction of workspace floor samples whose floor is seen, or that are covered by a seen
    obstacle standing inside the workspace (not hidden by the arm or by anything outside)."""
    step = VISIBILITY_STEP_M
    xs = np.arange(0.0, ws.R_MAX_M + step, step)
    ys = np.arange(-ws.R_MAX_M, ws.R_MAX_M + step, step)
    X, Y = np.meshgrid(xs, ys)
    r = np.hypot(X, Y)
    az = np.abs(np.arctan2(Y, X))
    sel = (r >= ws.R_MIN_M) & (r <= ws.R_MAX_M) & (az <= ws.AZIMUTH_MAX_RAD)
    samples = np.column_stack([X[sel], Y[sel], np.zeros(sel.sum())])
    u, v, z = project(samples, intr, T_base_cam)
    ui, vi = np.round(u).astype(int), np.round(v).astype(int)
    inimg = (z > 0) & (ui >= 0) & (ui < intr.width) & (vi >= 0) & (vi < intr.height)
    seen = np.zeros(len(samples), bool)
    ui, vi = ui[inimg], vi[inimg]
    ok = usable[vi, ui]
    floor_seen = ok & (np.abs(height[vi, ui]) <= np.maximum(floor_thr[vi, ui], 0.02))
    # not the floor: is the measured surface at that pixel inside the workspace (an obstacle that
    # stands there), or something outside it (the view is blocked)?
    p = points[vi, ui]
    covered = (ok & ~floor_seen) & ws.points_in_workspace(p)
    seen[np.flatnonzero(inimg)] = floor_seen | covered
    return float(seen.mean()) if len(seen) else 0.0


def _occluded(vv: np.ndarray, uu: np.ndarray, depth: np.ndarray, removed: np.ndarray) -> bool:
    """Does the object's outline (pixels ``vv``, ``uu``) touch an occluder (the arm, or something
    clearly nearer)?"""
    pad = max(3, int(round(6 * depth.shape[1] / 640)))
    v0, v1 = max(vv.min() - pad, 0), min(vv.max() + pad + 1, depth.shape[0])
    u0, u1 = max(uu.min() - pad, 0), min(uu.max() + pad + 1, depth.shape[1])
    m = np.zeros((v1 - v0, u1 - u0), bool)
    m[vv - v0, uu - u0] = True
    d = depth[v0:v1, u0:u1]
    ring = ndimage.binary_dilation(m, iterations=pad) & ~m
    if not ring.any():
        return False
    near_obj = ndimage.grey_dilation(np.where(m, d, 0.0), size=7)
    in_front = (d > 0) & (d < near_obj - 0.03)
    occ = ring & (removed[v0:v1, u0:u1] | in_front)
    return bool(occ.sum() > 0.08 * ring.sum())


def perceive_world(world, q=None, goal=None, *, detector: str = DEFAULT_DETECTOR, seed: int = 0, noise: bool = True,
                   support_estimator: str = "footprint", occupancy: OccupancyMap | None = None) -> Perception:
    """Capture a frame of ``world`` (a SimWorld, in its current state; ``q`` the joint state to
    report, default the world's) with its simulated camera and perceive it. ``seed`` drives the
    sensor noise (generator ``[seed, 3]``) and, separately, every random choice of perception (as
    :func:`perceive` with that seed): same world state, ``q`` and seed give the same report, and so
    does the same frame perceived from a recording. The capture's time is ``timings["capture"]``."""
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    qa = None if q is None else _check_q(q)
    det = make_detector(detector)
    rng = np.random.default_rng([int(seed), 3])
    t = time.perf_counter()
    camera = sim_camera(world)
    setup_s = time.perf_counter() - t   # one-time: the renderer (not part of a frame's time)
    t = time.perf_counter()
    frame = camera.capture(rng, noise=noise, segmentation=det.needs_segmentation, q=qa)
    capture_s = time.perf_counter() - t
    p = perceive(frame, goal, detector=det, seed=seed, support_estimator=support_estimator, occupancy=occupancy)
    p.timings["capture"] = capture_s
    p.timings["setup"] = p.timings.get("setup", 0.0) + setup_s
    return p


def perceive(frame: Frame, goal=None, *, detector=DEFAULT_DETECTOR, seed: int = 0, rng: np.random.Generator | None = None,
             support_estimator: str = "footprint", occupancy: OccupancyMap | None = None) -> Perception:
    """Perceive the measured ``frame`` (the arm at ``frame.q``) for ``goal`` (3,) [m] (or a GoalPose,
    or None). ``detector``: a registered name or a detector; ``rng`` (default: the generator
    ``[seed, 4]``, apart from the sensor's ``[seed, 3]``) drives every random choice: the same frame and seed give the same report. Bad input
    raises ``InputError`` naming it. ``occupancy``: the volumetric map to fuse this frame into
    (earlier views of the same episode; default: a new map of this frame alone); fitted objects
    are bounded by it (:mod:`robonav.perception.bounding`). The self filter's renderer is created
    once per process and resolution and reused (not thread-safe: call from one thread)."""
    if not isinstance(frame, Frame):
        raise InputError(f"perceive: expected a robonav.sensing.frame.Frame, got {type(frame).__name__}")
    qa = _check_q(frame.q)
    g = _check_goal(goal)
    if support_estimator not in SUPPORT_ESTIMATORS:
        raise InputError(f"support_estimator: unknown {support_estimator!r} (valid: {', '.join(SUPPORT_ESTIMATORS)})")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    det = make_detector(detector) if isinstance(detector, str) else detector
    if rng is None:
        rng = np.random.default_rng([int(seed), 4])
    noise_model = frame.sensor
    noise = noise_model is not None
    timings: dict[str, float] = {}
    cpu: dict[str, float] = {}
    t = time.perf_counter()
    intr_p = decimated_intrinsics(frame.intrinsics, DECIMATION)
    self_filter(intr_p)
    setup_s = time.perf_counter() - t  # one-time: creating the self filter's renderer
    t_start = time.perf_counter()

    cpu0 = time.process_time()
    t, c = time.perf_counter(), time.process_time()
    depth = decimate_depth(frame.depth_m, DECIMATION)
    timings["decimate"] = time.perf_counter() - t
    cpu["decimate"] = time.process_time() - c
    t, c = time.perf_counter(), time.process_time()
    sm = self_filter(intr_p).mask(qa, depth, frame.T_base_cam, sensor=noise_model)
    timings["self_filter"] = time.perf_counter() - t
    cpu["self_filter"] = time.process_time() - c

    t, c = time.perf_counter(), time.process_time()
    T_cam = frame.T_base_cam
    pts = organised_points(depth, intr_p, T_cam)
    valid = depth > 0
    d32 = depth.astype(np.float32)
    sigma = (np.float32(noise_model.subpixel_sigma_px / noise_model.fb) * d32 * d32 if noise
             else np.zeros(depth.shape, np.float32))
    sigma = np.maximum(sigma, np.float32(IDEAL_SIGMA_M))
    with np.errstate(invalid="ignore"):
        roi = (np.hypot(pts[..., 0], pts[..., 1]) <= ROI_RADIUS_M) & (pts[..., 2] >= ROI_Z_M[0]) & (pts[..., 2] <= ROI_Z_M[1])
    usable = valid & roi & ~sm.removed
    usable_idx = np.flatnonzero(usable)
    if len(usable_idx) > FLOOR_FIT_PIXELS:
        usable_idx = rng.choice(usable_idx, FLOOR_FIT_PIXELS, replace=False)
    plane = fit_floor(pts.reshape(-1, 3)[usable_idx], sigma.ravel()[usable_idx], rng)
    floor_fitted = plane is not None
    if plane is None:
        plane = NOMINAL_FLOOR
    height = pts @ plane.normal.astype(np.float32) + np.float32(plane.offset)
    ray_z = _ray_z(intr_p, T_cam)
    floor_thr = np.maximum(np.float32(FLOOR_BAND_MIN_M), np.float32(3.0) * sigma * ray_z)
    with np.errstate(invalid="ignore"):
        above = usable & (height > floor_thr)
    timings["floor"] = time.perf_counter() - t
    cpu["floor"] = time.process_time() - c

    # the volumetric belief: this frame's rays fused into the map
    t, c = time.perf_counter(), time.process_time()
    occ = occupancy if occupancy is not None else OccupancyMap()
    with np.errstate(invalid="ignore"):
        solid = above & (height > np.float32(HIT_BAND_FACTOR) * floor_thr)
    # what the depth cannot tell from the floor, its colour can (robonav.perception.flat)
    rgb = decimate_nearest(frame.rgb, DECIMATION)
    flat = flat_pixels(rgb, usable & ~solid) if FLAT_OBJECTS else None
    grid = occ.insert(pts, obstacle=solid, floor=usable & ~above, robot=sm.removed, T_base_cam=frame.T_base_cam, q=qa,
                      focal_px=intr_p.fx, flat=flat)
    robot_volume = RobotVolume(occ.robot, qa)
    timings["fusion"] = time.perf_counter() - t
    cpu["fusion"] = time.process_time() - c

    def blocked(points: np.ndarray) -> np.ndarray:
        """Points a fitted object cannot extend into: seen free, or inside the robot."""
        return (grid.label_at(points) == FREE) | robot_volume.near(points, 0.0)

    t, c = time.perf_counter(), time.process_time()
    dinp = DetectorInput(rgb=rgb, depth_m=depth, points_base=pts, usable=usable,
                         height_m=height, above_floor=above, floor_threshold_m=floor_thr, self_removed=sm.removed,
                         floor=plane, sigma_m=sigma, intrinsics=intr_p, T_base_cam=T_cam,
                         segmentation=decimate_nearest(frame.segmentation, DECIMATION) if det.needs_segmentation else None,
                         segmentation_objects=frame.segmentation_objects if det.needs_segmentation else {},
                         seen_free=lambda p: grid.label_at(p) == FREE)
    detections = det.detect(dinp)
    timings["segment"] = time.perf_counter() - t
    cpu["segment"] = time.process_time() - c

    t, c = time.perf_counter(), time.process_time()
    cam_pos = T_cam[:3, 3]
    sigma_fn = noise_model.sigma_m if noise else (lambda z: np.full(np.shape(z), IDEAL_SIGMA_M))
    fitted = []
    for dtn in detections:
        idx = np.flatnonzero(dtn.mask.ravel())
        idx = idx[valid.ravel()[idx]]
        if len(idx) < 10:
            continue
        P = pts.reshape(-1, 3)[idx].astype(np.float64)
        mv, mu = np.divmod(idx, depth.shape[1])
        geo = fit_object(P, plane, sigma.ravel()[idx], float(np.median(floor_thr.ravel()[idx])), cam_pos, rng,
                         silhouette=silhouette_fill(mv, mu))
        occl = _occluded(mv, mu, depth, sm.removed)
        if geo.fit.shape == "box":
            fit2, grown = complete_box(geo.fit, plane, depth, intr_p, T_cam, sigma_fn, blocked=blocked)
            if grown > 0:
                z0 = geo.support_footprint[2]
                geo = replace(geo, fit=fit2, support_footprint=np.array([fit2.center_xy[0], fit2.center_xy[1], z0]),
                              extras={**geo.extras, "completed_m": grown})
                occl = True
        fitted.append((dtn, idx, geo, occl))
    timings["fit"] = time.perf_counter() - t
    cpu["fit"] = time.process_time() - c

    t, c = time.perf_counter(), time.process_time()
    tcp = sm.tcp_position
    # deterministic order: by distance of the support point from the base axis
    fitted.sort(key=lambda x: (float(np.hypot(*x[2].support[:2])), float(x[2].support[1])))
    prims, extended = [], []
    t_bound, c_bound = time.perf_counter(), time.process_time()
    for dtn, m, geo, occl in fitted:
        f = geo.fit
        pos = geo.support_footprint if support_estimator == "footprint" else geo.support_paper.copy()
        if support_estimator == "paper":
            pos = np.array([pos[0], pos[1], geo.support_footprint[2]])
        # completion bounded by what was seen (free space, the robot's volume); extended into unknown
        b = bound_primitive(f.shape, pos, f.dims, f.yaw, grid, robot_volume,
                            pts.reshape(-1, 3)[m].astype(np.float64))
        prims.append((b.shape, b.position, b.dims, b.yaw))
        extended.append(b.extended_m)
    timings["bound"] = time.perf_counter() - t_bound
    cpu["bound"] = time.process_time() - c_bound
    d_robot = robot_obstacle_distances(qa, prims)
    objects, analysis, instance = [], [], np.full(depth.shape, -1, np.int32)
    geometries = []
    for i, ((dtn, m, geo, occl), (shape, pos, dims, yaw)) in enumerate(zip(fitted, prims)):
        zr = classify_zone(shape, pos, dims, yaw, g, tcp)
        d_tcp = float(primitive_sdf(tcp[None, :], shape, pos, dims, yaw)[0])
        dr = float(d_robot[i])
        risk = risk_level(zr.zone, dr)
        label = sanitize_label(dtn.label, fallback=shape) if dtn.label else shape
        u = object_uncertainty(geo.sigma_m, geo.fit.residual_m, geo.points * DECIMATION ** 2, occl, extended[i])
        oid = f"p{i}"
        extra = dict(size=tuple(dims)) if shape == "box" else (
            dict(radius=dims[0], height=dims[1]) if shape == "cylinder" else dict(radius=dims[0]))
        objects.append(ReportObject(
            id=oid, label=label, shape=shape, position=tuple(rounded_list(pos, 4)), yaw=rounded(yaw, 4) if shape == "box" else 0.0,
            zone=zr.zone, points=geo.points, distance_to_tcp_m=rounded(d_tcp, 4), risk=risk,
            distance_to_robot_m=rounded(dr, 4), distance_to_goal_m=rounded(zr.distance_to_goal_m, 4),
            distance_to_path_m=rounded(zr.distance_to_path_m, 4), footprint_radius_m=rounded(footprint_radius(shape, dims), 4),
            position_paper=tuple(rounded_list(geo.support_paper, 4)), uncertainty_m=rounded(u, 4), fit_residual_m=rounded(geo.fit.residual_m, 4),
            shape_scores={k: rounded(v.score, 3) for k, v in geo.alternatives.items()}, grounded=geo.grounded,
            occluded=occl, source=dtn.source or det.name,
            **{k: (tuple(rounded(x, 4) for x in v) if isinstance(v, tuple) else rounded(v, 4)) for k, v in extra.items()}))
        analysis.append(ObstacleAnalysis(id=oid, label=label, zone=zr.zone, risk=risk, distance_to_tcp_m=rounded(d_tcp, 4),
                                         distance_to_robot_m=rounded(dr, 4), reason=_reason(shape, zr, dr, occl)))
        instance.ravel()[m] = i
        geometries.append(geo)

    vis = _visible_fraction(intr_p, T_cam, pts, usable, height, floor_thr)
    view_blocked = vis < VIEW_BLOCKED_FRACTION
    reasons = []
    if view_blocked:
        reasons.append(f"the workspace is not observable: only {100 * vis:.0f} % of its floor is seen")
    if not floor_fitted:
        reasons.append("no support plane found in the depth image")
    for o in objects:
        if o.distance_to_robot_m is not None and o.distance_to_robot_m < SAFE_ROBOT_DISTANCE_M:
            reasons.append(f"obstacle {o.id} ({o.label}) is {o.distance_to_robot_m:.3f} m from the arm")
        if o.distance_to_goal_m is not None and o.distance_to_goal_m <= 0.0:
            reasons.append(f"the goal lies inside obstacle {o.id} ({o.label})")
    counts = {z: sum(o.zone == z for o in objects) for z in ("inside", "outside", "critical")}
    min_d = min((o.distance_to_robot_m for o in objects), default=None)
    summary = _summary(objects, counts, min_d, vis, view_blocked, g is not None)
    timings["report"] = time.perf_counter() - t
    cpu["report"] = time.process_time() - c
    timings["total"] = time.perf_counter() - t_start
    # CPU time of this process (all threads, the software renderer's workers included) for
    # everything after the simulated sensor: less sensitive to other jobs than wall time
    timings["cpu_perception"] = time.process_time() - cpu0
    timings["setup"] = setup_s
    fl = FloorEstimate(normal=tuple(rounded_list(plane.normal, 5)), offset_m=rounded(plane.offset, 5), inliers=plane.inliers,
                       rms_m=rounded(plane.rms_m, 5), fitted=floor_fitted)
    report = SceneReport(
        objects=objects, obstacle_count=len(objects), min_obstacle_distance_m=min_d, workspace_summary=summary,
        safe_to_move=not reasons, timing_s={k: round(v, 5) for k, v in timings.items()},
        obstacle_analysis=analysis, zone_counts=counts, safety_reasons=reasons,
        goal=tuple(rounded_list(g, 4)) if g is not None else None, tcp_position=tuple(rounded_list(tcp, 4)), q=[float(v) for v in qa],
        workspace_visible_fraction=round(min(max(vis, 0.0), 1.0), 4), view_blocked=view_blocked, floor=fl,
        detector=det.name, noise=bool(noise), seed=int(seed), support_estimator=support_estimator,
        occupancy=OccupancySummary(resolution_m=occ.res, views=grid.views, free_cells=grid.count(FREE),
                                   occupied_cells=grid.count(1), unknown_cells=grid.count(-1)),
        image_size=(frame.intrinsics.width, frame.intrinsics.height), processing_size=(intr_p.width, intr_p.height))
    full = frame.depth_m.shape
    return Perception(report=report, primitives=report_to_primitives(report), frame=frame,
                      instance_mask=upsample_nearest(instance, DECIMATION, full), self_mask=sm, geometries=geometries,
                      floor=plane, robot_mask=upsample_nearest(sm.robot, DECIMATION, full), processing_depth_m=depth,
                      processing_intrinsics=intr_p, occupancy=occ, grid=grid, timings=timings, cpu=cpu)


def _reason(shape: str, zr, d_robot: float, occluded: bool) -> str:
    parts = []
    if zr.zone == "critical":
        if zr.distance_to_goal_m is not None and zr.distance_to_goal_m <= 0.15:
            parts.append(f"{zr.distance_to_goal_m:.2f} m from the goal")
        if zr.distance_to_path_m is not None and zr.distance_to_path_m <= 0.10:
            parts.append(f"{zr.distance_to_path_m:.2f} m from the tool's straight path")
    elif zr.zone == "inside":
        parts.append("inside the reachable workspace")
    else:
        parts.append("outside the reachable workspace")
    parts.append(f"{d_robot:.2f} m from the arm")
    if occluded:
        parts.append("partly occluded (extent uncertain)")
    return f"{shape}: " + ", ".join(parts)


def _summary(objects, counts, min_d, vis, blocked, has_goal) -> str:
    n = len(objects)
    if blocked:
        head = (f"view blocked: only {100 * vis:.0f} % of the workspace floor is visible; "
                f"{n} obstacle{'s' if n != 1 else ''} seen, the rest of the workspace is unknown")
        return head
    if n == 0:
        return f"no obstacles seen; {100 * vis:.0f} % of the workspace floor visible"
    s = (f"{n} obstacle{'s' if n != 1 else ''}, {counts['inside'] + counts['critical']} inside the reachable workspace")
    if has_goal:
        s += f", {counts['critical']} critical (near the goal or the tool's path)"
    s += f", {counts['outside']} outside; nearest {min_d:.3f} m from the arm; {100 * vis:.0f} % of the workspace floor visible"
    return s
