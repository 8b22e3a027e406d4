"""Perception benchmark (``robonav perceive-eval``): reported objects against the truth.

For each scenario and seed the scene is generated, the arm is put at the scene's start, and
``perceive`` runs once (noise on unless told otherwise, goal = the scene's first goal). Then:

* **visibility** of each true object = its pixels in the ideal segmentation of the full scene
  (robot and other objects occluding) / its pixels when rendered alone (used to pick the objects
  that are at least ``MIN_VISIBLE`` = 30 % visible);
* **matching**: Hungarian assignment (scipy) on the XY distance between reported and true support
  points, gated at max(true footprint radius, 5 cm);
* **recall** (objects >= 30 % visible that are matched), **precision** (reported objects that
  match a true object);
* **support-point error**: 3D distance between the reported support point and the true one, for our
  footprint estimator and for the paper's p_i (mean of the ground-support region), side by side;
* **size error**: mean absolute error of the (long, short, height) extents of the primitive (a
  cylinder's footprint is (2r, 2r), a sphere's (2r, 2r, 2r)), so it is defined across shapes;
* **shape accuracy**, **zone accuracy** (true zone = the same rule on the true geometry);
* **coverage**: fraction of each true object's volume (2000 seeded uniform samples) within
  ``DEFAULT_INFLATION_M`` = 2 cm (the planning floor of d_safe) of the union of the reported
  primitives; ``coverage_with_uncertainty`` adds each primitive's ``uncertainty_m`` (planning's
  lambda_i);
* **belief coverage** (issue 11): fraction of each true object's volume inside the inflated
  *belief* the planner avoids after the view -- the reported objects (but the hollow ones, planned
  as the map's cells: :func:`robonav.perception.belief.hollow`) grown by 2 cm + their
  ``uncertainty_m``, the occupied and unknown boxes of the volumetric map
  (:mod:`robonav.perception.belief`) grown by 2 cm -- for every true object (hidden ones too);
  ``belief_coverage_bare`` without the growth;
* **mesh objects** (issue 12, S6): a mesh's shape, zone and size are judged on its axis-aligned
  bounding box (shape accuracy leaves meshes out: no primitive is a mesh); its volume samples are
  uniform inside the mesh itself (rejection in its box), and ``belief_coverage_surface`` /
  ``coverage_surface`` use 2000 samples on its surface (area-weighted). The summary's
  ``mesh_kinds`` gives, per object label, the mean and minimum belief coverage (volume and
  surface) and the fitted primitives' coverage, and ``mesh_worst`` the five mesh objects with the
  lowest belief surface coverage;
* **robot intersections** (issue 11): perceived objects whose exact distance to the robot at
  its joint state is negative (``distance_to_robot_m`` < 0), and occupied / unknown boxes that
  overlap the robot's collision geometry;
* **time per frame**: ``perceive`` wall time (steady state: each new world's renderer is warmed
  up by one render first); ``ms_perception`` excludes the simulated sensor (rendering and noise
  synthesis), i.e. what runs on a real camera's frame; ``ms_perception_cpu`` is that part's process
  CPU time (all threads: it includes the software renderer's worker threads of the self filter's
  robot view, so it can exceed the wall time; other jobs on the machine disturb it less);
  ``ms_fusion`` / ``ms_fusion_cpu``: the volumetric map's part (ray insertion and read-back)
  and ``ms_belief``: the belief boxes (wall); ``ms_perception_fusion``: perception + map +
  belief, after the simulated sensor; ``ms_perception_fusion_no_render``: the same without the
  self filter's render of the robot model (a GPU's job on a real robot).

Every row is kept (``rows.jsonl``); the summary has medians and 90th percentiles.

Results (``robonav perceive-eval --scenarios S2,S3,S4 --scenes 20``, noise on, geometric detector;
S3+S4 = 40 frames, 314 objects at least 30 % visible), against the issue's targets:

metric (S3+S4; held-out seeds 100-119 in brackets)   value                     target     met
recall (>= 30 % visible)                             0.978 (0.948)             >= 0.90    yes
precision                                            0.984 (0.974)             >= 0.95    yes
support-point error median / p90, ours               0.74 / 2.96 cm (0.62)     <= 1.5 cm  yes
support-point error median / p90, paper's p_i        4.81 / 9.04 cm (4.68)
size error median / p90                              0.45 / 2.25 cm (0.38)     <= 2 cm    yes
shape accuracy                                       0.961 (0.963)             >= 0.90    yes
zone accuracy                                        0.987 (0.990)
coverage (+2 cm) mean                                0.953 (0.954)             >= 0.95    yes
coverage (+2 cm + u_i) mean                          0.978 (0.978)
ms / frame, perception (after the simulated sensor)  143 wall (p90 164)       <= 150     yes, narrowly
ms / frame, including the simulated sensor           236 wall (p90 275)       <= 150     no

Times were taken with other jobs loading the 2-core machine (load average about 2.8; earlier runs
at load 4-5 gave 165-200 ms for the perception part). The simulated sensor (MuJoCo's software
rendering of RGB + depth, about 45 ms, and the noise synthesis, about 35 ms) comes on top of the
perception part; a real camera delivers its frames without that cost. The oracle detector (perfect masks, same noisy depth) scores the same within noise
(recall 0.984, precision 0.982, support 0.69 cm, coverage 0.956): the remaining errors are the
geometry of partly hidden or far objects, not the segmentation. The shape rule's constants were
tuned on seeds 0-19; the held-out seeds confirm them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import linear_sum_assignment

from robonav.jsonio import to_jsonable
from robonav.perception.robot_volume import RobotVolume
from robonav.perception.scene_map import SceneMap
from robonav.perception.zones import classify_zone
from robonav.robot.model import COLLISION_GROUP, load_robot
from robonav.sensing.camera import CAMERA_NAME, CameraIntrinsics
from robonav.sensing.sim_camera import sim_camera
from robonav.world.mesh_file import inside_mesh
from robonav.world.primitives import primitive_from_object, primitive_sdf
from robonav.world.scenarios import generate_scenario
from robonav.world.scene import BoxObject, CylinderObject, MeshObject
from robonav.world.simulator import SimWorld

MIN_VISIBLE = 0.30
DEFAULT_INFLATION_M = 0.02
MATCH_GATE_MIN_M = 0.05
COVERAGE_SAMPLES = 2000
_HIDDEN_GROUP = 5

#: Targets of issue 3 on S3/S4 with noise on (metric -> (comparison, value)).
#: Targets of issue 11 on every scenario evaluated (metric -> (comparison, value)).
BELIEF_TARGETS = {
    "belief_coverage_min": (">=", 0.995),
    "robot_intersections": ("<=", 0),
    "ms_perception_fusion_no_render_median": ("<=", 150.0),
}
TARGETS = {
    "recall_visible30": (">=", 0.90),
    "precision": (">=", 0.95),
    "support_error_median_m": ("<=", 0.015),
    "size_error_median_m": ("<=", 0.02),
    "shape_accuracy": (">=", 0.90),
    "coverage_mean": (">=", 0.95),
    "ms_per_frame_median": ("<=", 150.0),
}


# ----------------------------------------------------------------------------- truth helpers
def true_dims(obj) -> tuple[tuple[float, ...], float]:
    """(dims, yaw) of a true object's primitive (a mesh: its axis-aligned bounding box)."""
    if isinstance(obj, MeshObject):
        return primitive_from_object(obj).dims, 0.0
    if isinstance(obj, BoxObject):
        return tuple(obj.size), float(obj.yaw)
    if isinstance(obj, CylinderObject):
        return (obj.radius, obj.height), 0.0
    return (obj.radius,), 0.0


def extents(shape: str, dims) -> np.ndarray:
    """(long, short, height) extents [m] of a primitive."""
    if shape == "box":
        return np.array([max(dims[0], dims[1]), min(dims[0], dims[1]), dims[2]])
    if shape == "cylinder":
        return np.array([2 * dims[0], 2 * dims[0], dims[1]])
    return np.array([2 * dims[0]] * 3)


def sample_volume(obj, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform in a true object's volume (base frame) [m]."""
    p = np.asarray(obj.position, dtype=float)
    if isinstance(obj, MeshObject):
        return _mesh_volume_samples(obj, n, rng) + p
    if isinstance(obj, BoxObject):
        local = (rng.random((n, 3)) - 0.5) * np.asarray(obj.size)
        local[:, 2] += obj.size[2] / 2
        c, s = math.cos(obj.yaw), math.sin(obj.yaw)
        xy = local[:, :2] @ np.array([[c, s], [-s, c]])
        return np.column_stack([xy, local[:, 2]]) + p
    if isinstance(obj, CylinderObject):
        r = obj.radius * np.sqrt(rng.random(n))
        t = rng.random(n) * 2 * math.pi
        return np.column_stack([r * np.cos(t), r * np.sin(t), rng.random(n) * obj.height]) + p
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d *= obj.radius * rng.random((n, 1)) ** (1 / 3)
    return d + p + np.array([0, 0, obj.radius])


def _mesh_volume_samples(obj: MeshObject, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform inside a mesh object (its support frame), by rejection in its box."""
    v, f = obj.placement.local_vertices, obj.mesh.faces
    lo, hi = v.min(axis=0), v.max(axis=0)
    out, tries = [], 0
    while sum(len(x) for x in out) < n and tries < 50:
        tries += 1
        cand = lo + rng.random((2 * n, 3)) * (hi - lo)
        out.append(cand[inside_mesh(cand, v, f)])
    pts = np.concatenate(out)
    return pts[:n] if len(pts) >= n else np.concatenate([pts, sample_surface(obj, n - len(pts), rng)
                                                         - np.asarray(obj.position, dtype=float)])


def sample_surface(obj: MeshObject, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform on a mesh object's surface (base frame) [m], area-weighted."""
    v, f = obj.placement.local_vertices, obj.mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    tri = rng.choice(len(f), size=n, p=area / area.sum())
    u, w = rng.random(n), rng.random(n)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    pts = a[tri] + u[:, None] * (b[tri] - a[tri]) + w[:, None] * (c[tri] - a[tri])
    return pts + np.asarray(obj.position, dtype=float)


class VisibilityRenderer:
    """Ideal segmentation of a world's camera, for the benchmark's ground truth only."""

    def __init__(self, world, intr: CameraIntrinsics = CameraIntrinsics()):
        self.world = world
        self.r = mujoco.Renderer(world.model, intr.height, intr.width)
        self.cam = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)

    def _seg(self, option) -> np.ndarray:
        self.r.update_scene(self.world.data, camera=self.cam, scene_option=option)
        self.r.enable_segmentation_rendering()
        s = self.r.render()
        self.r.disable_segmentation_rendering()
        return np.where(s[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), s[..., 0], -1)

    def visible_fractions(self) -> dict[str, float]:
        m = self.world.model
        opt = mujoco.MjvOption()
        opt.geomgroup[COLLISION_GROUP] = 0
        opt.sitegroup[:] = 0
        full = self._seg(opt)
        out = {}
        alone_opt = mujoco.MjvOption()
        alone_opt.geomgroup[:] = 0
        alone_opt.geomgroup[_HIDDEN_GROUP] = 1
        alone_opt.sitegroup[:] = 0
        for oid, g in self.world.object_geom.items():
            saved = int(m.geom_group[g])
            m.geom_group[g] = _HIDDEN_GROUP
            alone = self._seg(alone_opt)
            m.geom_group[g] = saved
            n_alone = int((alone == g).sum())
            out[oid] = float((full == g).sum()) / n_alone if n_alone else 0.0
        return out

    def close(self):
        self.r.close()


# ----------------------------------------------------------------------------- one scene
def start_world(scene, robot):
    """The scene's world with the arm at its start, the renderer warmed up: (world, q, goal or None)."""
    world = SimWorld(scene)
    q = scene.start_q(robot)
    world.reset(q)
    goal = np.array(scene.goal(0).position) if scene.goals else None
    # steady state: the first frame of a new renderer pays one-time GL uploads (not a frame's cost)
    sim_camera(world).renderer.render(world.data, rgb=True, depth=True, segmentation=False)
    return world, q, goal


def evaluate_scene(scene, detector: str = "geometric", noise: bool = True, seed: int = 0, robot=None) -> tuple[dict, list[dict]]:
    """Perceive one scene and compare with its truth: (frame row, object rows)."""
    robot = robot or load_robot()
    world, q, goal = start_world(scene, robot)
    belief = SceneMap(robot)
    p = belief.perceive_world(world, q, goal, detector=detector, seed=seed, noise=noise)
    vis_r = VisibilityRenderer(world)
    vis = vis_r.visible_fractions()
    vis_r.close()
    rep = p.report
    tcp = np.array(rep.tcp_position)
    truths = list(scene.objects)
    objs = rep.objects

    # matching
    cost = np.full((len(truths), len(objs)), 1e3)
    for i, t in enumerate(truths):
        gate = max(t.footprint_radius, MATCH_GATE_MIN_M)
        for j, o in enumerate(objs):
            d = math.dist(t.position[:2], o.position[:2])
            if d <= gate:
                cost[i, j] = d
    pairs = {}
    if len(truths) and len(objs):
        ri, ci = linear_sum_assignment(cost)
        pairs = {int(i): int(j) for i, j in zip(ri, ci) if cost[i, j] < 1e3}

    rng = np.random.default_rng([seed, 17])
    rows = []
    boxes = belief.occupied + belief.unknown
    planned = {o.id for o in belief.planned_objects}
    for i, t in enumerate(truths):
        dims, yaw = true_dims(t)
        is_mesh = isinstance(t, MeshObject)
        t_shape = "box" if is_mesh else t.shape   # a mesh is judged on its bounding box
        tz = classify_zone(t_shape, t.position, dims, yaw, goal, tcp).zone
        sd, sdu, bd, bdu = _belief_distances(sample_volume(t, COVERAGE_SAMPLES, rng), objs, boxes, planned)
        row = dict(kind="truth", scene=scene.name, id=t.id, shape=t.shape, label=t.label, visible=round(vis.get(t.id, 0.0), 4),
                   true_zone=tz, matched=i in pairs,
                   belief_coverage=float(np.mean(bdu <= DEFAULT_INFLATION_M)),
                   belief_coverage_bare=float(np.mean(bd <= 0.0)),
                   coverage=float(np.mean(sd <= DEFAULT_INFLATION_M)),
                   coverage_with_uncertainty=float(np.mean(sdu <= DEFAULT_INFLATION_M)),
                   coverage_bare=float(np.mean(sd <= 0.0)))
        if is_mesh:
            sd_s, _, _, bdu_s = _belief_distances(sample_surface(t, COVERAGE_SAMPLES, rng), objs, boxes, planned)
            row.update(belief_coverage_surface=float(np.mean(bdu_s <= DEFAULT_INFLATION_M)),
                       coverage_surface=float(np.mean(sd_s <= DEFAULT_INFLATION_M)))
        if i in pairs:
            o = objs[pairs[i]]
            te, oe = extents(t_shape, dims), extents(o.shape, o.dims)
            row.update(
                report_id=o.id, reported_shape=o.shape, reported_zone=o.zone,
                support_error_m=float(np.linalg.norm(np.array(o.position) - np.array(t.position))),
                support_error_xy_m=float(math.dist(o.position[:2], t.position[:2])),
                support_error_paper_m=float(np.linalg.norm(np.array(o.position_paper) - np.array(t.position))),
                support_error_paper_xy_m=float(math.dist(o.position_paper[:2], t.position[:2])),
                size_error_m=float(np.mean(np.abs(te - oe))),
                shape_correct=None if is_mesh else o.shape == t.shape, zone_correct=o.zone == tz,
                uncertainty_m=o.uncertainty_m, occluded=o.occluded, points=o.points)
            if t.shape == "box" and o.shape == "box":
                dyaw = (o.yaw - yaw) % (math.pi / 2)
                row["yaw_error_rad"] = float(min(dyaw, math.pi / 2 - dyaw))
        rows.append(row)
    matched_reports = set(pairs.values())
    for j, o in enumerate(objs):
        if j not in matched_reports:
            rows.append(dict(kind="false_positive", scene=scene.name, id=o.id, shape=o.shape, points=o.points,
                             position=list(o.position), zone=o.zone))
    ms_perception = 1000 * p.timings.get("total", 0.0)
    ms = ms_perception + 1000 * p.timings.get("capture", 0.0)   # + the simulated camera (render + noise)
    vol = RobotVolume(robot, q)
    box_overlaps = sum(1 for b in boxes if _box_overlaps_robot(b, vol))
    ms_belief = 1000 * belief.timings.get("belief", 0.0)
    ms_pf = ms_perception + ms_belief
    frame = dict(kind="frame", scene=scene.name, reported=len(objs), truths=len(truths), ms=ms, ms_perception=ms_perception,
                 ms_perception_cpu=1000 * rep.timing_s.get("cpu_perception", 0.0),
                 ms_fusion=1000 * p.timings.get("fusion", 0.0), ms_fusion_cpu=1000 * p.occupancy.last.timings.get("total", 0.0),
                 ms_belief=ms_belief, ms_perception_fusion=ms_pf,
                 ms_perception_fusion_no_render=ms_pf - 1000 * p.self_mask.render_s,
                 robot_intersections=sum(1 for o in objs if o.distance_to_robot_m is not None and o.distance_to_robot_m < 0)
                 + box_overlaps, box_robot_overlaps=box_overlaps, occupied_boxes=len(belief.occupied),
                 unknown_boxes=len(belief.unknown),
                 timing_s=rep.timing_s, safe_to_move=rep.safe_to_move, visible_fraction=rep.workspace_visible_fraction)
    return frame, rows


def _belief_distances(samples: np.ndarray, objs, boxes, planned: set[str]) -> tuple[np.ndarray, ...]:
    """Signed distances [m] of ``samples``: to the reported primitives (bare, and minus each one's
    ``uncertainty_m``), and to the belief planning avoids (the primitives of the objects in
    ``planned`` -- all but the hollow ones, :func:`robonav.perception.belief.hollow` -- bare / minus
    their uncertainty, and the occupied / unknown boxes): (sd, sdu, belief, belief_u); inf where
    there is nothing."""
    sd = np.full(len(samples), np.inf)
    sdu = np.full(len(samples), np.inf)
    bd = np.full(len(samples), np.inf)
    bdu = np.full(len(samples), np.inf)
    for o in objs:
        d = primitive_sdf(samples, o.shape, o.position, o.dims, o.yaw)
        sd = np.minimum(sd, d)
        sdu = np.minimum(sdu, d - o.uncertainty_m)
        if o.id in planned:
            bd = np.minimum(bd, d)
            bdu = np.minimum(bdu, d - o.uncertainty_m)
    if boxes:
        sb = np.min(np.stack([b.signed_distance(samples) for b in boxes]), axis=0)
        bd, bdu = np.minimum(bd, sb), np.minimum(bdu, sb)
    return sd, sdu, bd, bdu


def _mesh_kinds(truths: list[dict]) -> tuple[dict, list[dict]]:
    """Per label of the mesh objects: their coverage figures; and the five least covered."""
    meshes = [r for r in truths if r["shape"] == "mesh"]
    keys = ("belief_coverage", "belief_coverage_surface", "coverage", "coverage_surface")
    kinds = {}
    for label in sorted({r["label"] for r in meshes}):
        rs = [r for r in meshes if r["label"] == label]
        kinds[label] = {"n": len(rs), **{f"{k}_mean": float(np.mean([r[k] for r in rs])) for k in keys},
                        **{f"{k}_min": float(np.min([r[k] for r in rs])) for k in keys}}
    worst = sorted(meshes, key=lambda r: (r["belief_coverage_surface"], r["belief_coverage"]))[:5]
    return kinds, [{k: r[k] for k in ("scene", "id", "label", "visible", *keys)} for r in worst]


def _box_overlaps_robot(b, vol: RobotVolume) -> bool:
    """Does a belief box (axis-aligned, yaw 0) overlap the robot's collision geometry?"""
    lo = np.asarray(b.position, dtype=float) - np.array([b.dims[0] / 2, b.dims[1] / 2, 0.0])
    hi = lo + np.asarray(b.dims, dtype=float)
    n = [max(2, int(np.ceil((hi[a] - lo[a]) / 0.005)) + 1) for a in range(3)]
    g = np.stack(np.meshgrid(*[np.linspace(lo[a], hi[a], n[a]) for a in range(3)], indexing="ij"), -1).reshape(-1, 3)
    return bool(np.any(vol.near(g, 0.0)))


# ----------------------------------------------------------------------------- summary
def _pct(vals, q):
    return float(np.percentile(vals, q)) if len(vals) else None


def summarise(frames: list[dict], rows: list[dict]) -> dict:
    truths = [r for r in rows if r["kind"] == "truth"]
    vis30 = [r for r in truths if r["visible"] >= MIN_VISIBLE]
    matched = [r for r in vis30 if r["matched"]]
    fps = [r for r in rows if r["kind"] == "false_positive"]
    n_rep = sum(f["reported"] for f in frames)
    ms = [f["ms"] for f in frames]
    msp = [f["ms_perception"] for f in frames]
    mscpu = [f["ms_perception_cpu"] for f in frames]
    out = dict(
        frames=len(frames), true_objects=len(truths), visible30=len(vis30), reported=n_rep, false_positives=len(fps),
        recall_visible30=len(matched) / len(vis30) if vis30 else None,
        recall_all=sum(r["matched"] for r in truths) / len(truths) if truths else None,
        precision=(n_rep - len(fps)) / n_rep if n_rep else None,
        support_error_median_m=_pct([r["support_error_m"] for r in matched], 50),
        support_error_p90_m=_pct([r["support_error_m"] for r in matched], 90),
        support_error_paper_median_m=_pct([r["support_error_paper_m"] for r in matched], 50),
        support_error_paper_p90_m=_pct([r["support_error_paper_m"] for r in matched], 90),
        support_error_xy_median_m=_pct([r["support_error_xy_m"] for r in matched], 50),
        support_error_paper_xy_median_m=_pct([r["support_error_paper_xy_m"] for r in matched], 50),
        size_error_median_m=_pct([r["size_error_m"] for r in matched], 50),
        size_error_p90_m=_pct([r["size_error_m"] for r in matched], 90),
        yaw_error_median_rad=_pct([r["yaw_error_rad"] for r in matched if "yaw_error_rad" in r], 50),
        shape_accuracy=(float(np.mean([r["shape_correct"] for r in matched if r["shape_correct"] is not None]))
                        if any(r["shape_correct"] is not None for r in matched) else None),
        zone_accuracy=float(np.mean([r["zone_correct"] for r in matched])) if matched else None,
        coverage_mean=float(np.mean([r["coverage"] for r in vis30])) if vis30 else None,
        coverage_p10=_pct([r["coverage"] for r in vis30], 10),
        coverage_with_uncertainty_mean=float(np.mean([r["coverage_with_uncertainty"] for r in vis30])) if vis30 else None,
        coverage_bare_mean=float(np.mean([r["coverage_bare"] for r in vis30])) if vis30 else None,
        belief_coverage_mean=float(np.mean([r["belief_coverage"] for r in truths])) if truths else None,
        belief_coverage_min=float(np.min([r["belief_coverage"] for r in truths])) if truths else None,
        belief_covered_share=float(np.mean([r["belief_coverage"] >= 0.995 for r in truths])) if truths else None,
        belief_coverage_bare_mean=float(np.mean([r["belief_coverage_bare"] for r in truths])) if truths else None,
        robot_intersections=int(sum(f["robot_intersections"] for f in frames)),
        ms_fusion_median=_pct([f["ms_fusion"] for f in frames], 50),
        ms_fusion_cpu_median=_pct([f["ms_fusion_cpu"] for f in frames], 50),
        ms_belief_median=_pct([f["ms_belief"] for f in frames], 50),
        ms_perception_fusion_median=_pct([f["ms_perception_fusion"] for f in frames], 50),
        ms_perception_fusion_no_render_median=_pct([f["ms_perception_fusion_no_render"] for f in frames], 50),
        unknown_boxes_median=_pct([f["unknown_boxes"] for f in frames], 50),
        uncertainty_median_m=_pct([r["uncertainty_m"] for r in matched], 50),
        ms_per_frame_median=_pct(ms, 50), ms_per_frame_p90=_pct(ms, 90),
        ms_perception_median=_pct(msp, 50), ms_perception_p90=_pct(msp, 90),
        ms_perception_cpu_median=_pct(mscpu, 50), ms_perception_cpu_p90=_pct(mscpu, 90),
    )
    if any(r["shape"] == "mesh" for r in truths):
        meshes = [r for r in truths if r["shape"] == "mesh"]
        out["mesh_objects"] = len(meshes)
        out["belief_coverage_surface_mean"] = float(np.mean([r["belief_coverage_surface"] for r in meshes]))
        out["belief_coverage_surface_min"] = float(np.min([r["belief_coverage_surface"] for r in meshes]))
        out["coverage_surface_mean"] = float(np.mean([r["coverage_surface"] for r in meshes]))
        out["mesh_kinds"], out["mesh_worst"] = _mesh_kinds(truths)
    return out


@dataclass
class BenchmarkResult:
    config: dict
    frames: list[dict] = field(default_factory=list)
    rows: list[dict] = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def run_benchmark(scenarios: list[str], n_scenes: int, detector: str = "geometric", noise: bool = True,
                  first_seed: int = 0, progress: bool = False) -> BenchmarkResult:
    robot = load_robot()
    res = BenchmarkResult(config=dict(scenarios=scenarios, scenes=n_scenes, detector=detector, noise=noise,
                                      first_seed=first_seed, min_visible=MIN_VISIBLE,
                                      default_inflation_m=DEFAULT_INFLATION_M))
    jobs = [(s, first_seed + k) for s in scenarios for k in range(n_scenes)]
    bar = None
    if progress:
        from rich.progress import Progress

        bar = Progress(transient=True)
        bar.start()
        task = bar.add_task("perceive-eval", total=len(jobs))
    try:
        for name, seed in jobs:
            scene = generate_scenario(name, seed)
            frame, rows = evaluate_scene(scene, detector=detector, noise=noise, seed=seed, robot=robot)
            frame["scenario"] = name
            for r in rows:
                r["scenario"] = name
            res.frames.append(frame)
            res.rows.extend(rows)
            if bar is not None:
                bar.advance(task)
    finally:
        if bar is not None:
            bar.stop()
    for s in scenarios:
        res.summary[s] = summarise([f for f in res.frames if f["scenario"] == s], [r for r in res.rows if r["scenario"] == s])
    target_set = [s for s in scenarios if s in ("S3", "S4")]
    if target_set:
        key = "+".join(target_set)
        res.summary[key] = summarise([f for f in res.frames if f["scenario"] in target_set],
                                     [r for r in res.rows if r["scenario"] in target_set])
        res.summary["targets"] = {"on": key, **{m: _judge(res.summary[key].get(m), *t) for m, t in TARGETS.items()}}
    res.summary["all"] = summarise(res.frames, res.rows)
    res.summary["belief_targets"] = {"on": "all", **{m: _judge(res.summary["all"].get(m), *t)
                                                    for m, t in BELIEF_TARGETS.items()}}
    return res


def _judge(value, op, target) -> dict:
    ok = None if value is None else (value >= target if op == ">=" else value <= target)
    return {"value": value, "target": f"{op} {target}", "met": ok}


def write_results(res: BenchmarkResult, out: str | Path) -> None:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    (out / "eval.json").write_text(json.dumps(to_jsonable({"config": res.config, "summary": res.summary}), indent=2) + "\n")
    with (out / "rows.jsonl").open("w") as fh:
        for r in res.frames + res.rows:
            fh.write(json.dumps(to_jsonable(r)) + "\n")


_ROWS = [
    ("recall (>=30 % visible)", "recall_visible30", "{:.3f}"),
    ("recall (all)", "recall_all", "{:.3f}"),
    ("precision", "precision", "{:.3f}"),
    ("support err median [cm] (ours)", "support_error_median_m", "cm"),
    ("support err p90 [cm] (ours)", "support_error_p90_m", "cm"),
    ("support err median [cm] (paper p_i)", "support_error_paper_median_m", "cm"),
    ("support err p90 [cm] (paper p_i)", "support_error_paper_p90_m", "cm"),
    ("size err median [cm]", "size_error_median_m", "cm"),
    ("size err p90 [cm]", "size_error_p90_m", "cm"),
    ("yaw err median [deg]", "yaw_error_median_rad", "deg"),
    ("shape accuracy", "shape_accuracy", "{:.3f}"),
    ("zone accuracy", "zone_accuracy", "{:.3f}"),
    ("coverage (+2 cm) mean", "coverage_mean", "{:.3f}"),
    ("coverage (+2 cm) p10", "coverage_p10", "{:.3f}"),
    ("coverage (+2 cm + u_i) mean", "coverage_with_uncertainty_mean", "{:.3f}"),
    ("uncertainty u_i median [cm]", "uncertainty_median_m", "cm"),
    ("ms/frame median (all)", "ms_per_frame_median", "{:.0f}"),
    ("ms/frame p90 (all)", "ms_per_frame_p90", "{:.0f}"),
    ("ms/frame median (no sensor sim)", "ms_perception_median", "{:.0f}"),
    ("ms/frame p90 (no sensor sim)", "ms_perception_p90", "{:.0f}"),
    ("CPU ms/frame median (no sensor sim)", "ms_perception_cpu_median", "{:.0f}"),
    ("belief coverage (+2 cm) mean", "belief_coverage_mean", "{:.4f}"),
    ("belief coverage (+2 cm) min", "belief_coverage_min", "{:.4f}"),
    ("objects >= 99.5 % covered", "belief_covered_share", "{:.3f}"),
    ("mesh belief coverage (+2 cm) surface mean", "belief_coverage_surface_mean", "{:.4f}"),
    ("mesh belief coverage (+2 cm) surface min", "belief_coverage_surface_min", "{:.4f}"),
    ("mesh primitives coverage (+2 cm) surface mean", "coverage_surface_mean", "{:.3f}"),
    ("perceived objects / boxes in the robot", "robot_intersections", "{:.0f}"),
    ("ms fusion (map) median", "ms_fusion_median", "{:.0f}"),
    ("CPU ms fusion (map) median", "ms_fusion_cpu_median", "{:.0f}"),
    ("ms belief boxes median", "ms_belief_median", "{:.0f}"),
    ("ms perception+fusion median", "ms_perception_fusion_median", "{:.0f}"),
    ("ms perception+fusion, no render, median", "ms_perception_fusion_no_render_median", "{:.0f}"),
    ("unknown boxes median", "unknown_boxes_median", "{:.0f}"),
    ("objects >=30 % visible / reported", None, None),
]


def _fmt(v, f):
    if v is None:
        return "-"
    if f == "cm":
        return f"{100 * v:.2f}"
    if f == "deg":
        return f"{math.degrees(v):.1f}"
    return f.format(v)


def print_summary(res: BenchmarkResult) -> None:
    from rich.console import Console
    from rich.table import Table

    cols = [k for k in res.summary if k not in ("targets", "belief_targets")]
    t = Table(title=f"perceive-eval: detector={res.config['detector']}, noise={'on' if res.config['noise'] else 'off'}, "
                    f"{res.config['scenes']} scenes per scenario")
    t.add_column("metric")
    for c in cols:
        t.add_column(c, justify="right")
    targets = res.summary.get("targets", {})
    if targets:
        t.add_column(f"target ({targets['on']})", justify="right")
    for name, key, f in _ROWS:
        if key is None:
            vals = [f"{res.summary[c]['visible30']} / {res.summary[c]['reported']}" for c in cols]
            t.add_row(name, *vals, *([""] if targets else []))
            continue
        vals = [_fmt(res.summary[c].get(key), f) for c in cols]
        extra = []
        if targets:
            tg = targets.get(key)
            extra = [("" if tg is None else f"{tg['target']} {'ok' if tg['met'] else 'MISS'}")]
        t.add_row(name, *vals, *extra)
    bt = res.summary.get("belief_targets", {})
    c = Console()
    for k, v in bt.items():
        if k != "on":
            t.caption = (t.caption or "") + f"{k}: {v['value']} ({v['target']}, {'ok' if v['met'] else 'MISS'});  "
    if c.width < 120:
        c = Console(width=160)
    c.print(t)
    for col in cols:
        kinds = res.summary[col].get("mesh_kinds")
        if not kinds or (col == "all" and len(cols) == 2):   # "all" repeats a lone scenario
            continue
        kt = Table(title=f"{col}: coverage of each true mesh by the inflated belief (+2 cm), per kind")
        for h in ("kind", "n", "belief vol mean", "belief vol min", "belief surf mean", "belief surf min",
                  "primitives surf mean", "primitives surf min"):
            kt.add_column(h, justify="left" if h == "kind" else "right")
        for label, k in kinds.items():
            kt.add_row(label, str(k["n"]), *(f"{k[f]:.3f}" for f in (
                "belief_coverage_mean", "belief_coverage_min", "belief_coverage_surface_mean",
                "belief_coverage_surface_min", "coverage_surface_mean", "coverage_surface_min")))
        c.print(kt)
        c.print("worst: " + "; ".join(f"{w['scene']}/{w['id']} ({w['label']}, {100 * w['visible']:.0f} % visible): "
                                      f"surface {w['belief_coverage_surface']:.3f}, volume {w['belief_coverage']:.3f}"
                                      for w in res.summary[col]["mesh_worst"]))
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    c.print(f"load average at the end: {load:.2f} on {os.cpu_count()} cores (wall times include other jobs' contention)")
