"""Geometry for the viewer, without viser: triangle meshes of MuJoCo primitives, the robot's visual
geometry per body, obstacle envelopes (exact Minkowski sums, triangulated), the camera frustum,
and the replay of an executed trajectory (body poses, moving obstacles, TCP trace, true clearance).

Everything is in the base frame (metres, quaternions wxyz). Meshes are ``(vertices (V, 3) float32,
faces (F, 3) uint32)`` with outward-facing counter-clockwise triangles. Nothing here imports viser,
so it is usable (and tested) without the GUI extra installed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy.spatial import ConvexHull

from robonav.robot.model import ARM_JOINTS, ROBOT_BODIES, TCP_SITE, VISUAL_GROUP
from robonav.sensing.camera import CAMERA_PITCH_RAD, CAMERA_POSITION_M, CameraIntrinsics, T_base_optical
from robonav.world.simulator import mesh_object_parts

Mesh = tuple[np.ndarray, np.ndarray]

# ---------------------------------------------------------------------------- primitive meshes


def _orient_outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Flip triangles of a convex mesh whose normal points towards its centroid."""
    centre = vertices.mean(axis=0)
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    normal = np.cross(b - a, c - a)
    inward = np.einsum("ij,ij->i", normal, (a + b + c) / 3.0 - centre) < 0
    faces = faces.copy()
    faces[inward] = faces[inward][:, ::-1]
    return faces


def convex_mesh(points: np.ndarray) -> Mesh:
    """Triangulated convex hull of ``points`` (N, 3), outward-facing."""
    hull = ConvexHull(np.asarray(points, dtype=float))
    verts = hull.points[hull.vertices]
    remap = np.full(len(hull.points), -1, dtype=np.int64)
    remap[hull.vertices] = np.arange(len(hull.vertices))
    faces = remap[hull.simplices]
    faces = _orient_outward(verts, faces)
    return verts.astype(np.float32), faces.astype(np.uint32)


def sphere_points(radius: float, n_lat: int = 10, n_lon: int = 20) -> np.ndarray:
    """Points on a sphere (poles + latitude rings), (N, 3)."""
    pts = [np.array([0.0, 0.0, radius]), np.array([0.0, 0.0, -radius])]
    for i in range(1, n_lat):
        theta = math.pi * i / n_lat
        for j in range(n_lon):
            phi = 2 * math.pi * j / n_lon
            pts.append(radius * np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                                          math.cos(theta)]))
    return np.array(pts)


def circle_points(radius: float, z: float, n: int = 32) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)], axis=1)


def box_mesh(half_extents) -> Mesh:
    hx, hy, hz = (float(v) for v in half_extents)
    corners = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    # a box's hull triangulation is exact; flat shading keeps its faces crisp
    return convex_mesh(corners)


def cylinder_mesh(radius: float, half_height: float, n: int = 32) -> Mesh:
    """Cylinder along local z, centred at the origin (MuJoCo's convention)."""
    return convex_mesh(np.vstack([circle_points(radius, -half_height, n), circle_points(radius, half_height, n)]))


def capsule_mesh(radius: float, half_length: float, n_lat: int = 12, n_lon: int = 24) -> Mesh:
    """Capsule along local z: a cylinder of ``half_length`` capped by hemispheres."""
    s = sphere_points(radius, n_lat, n_lon)
    return convex_mesh(np.vstack([s + [0, 0, half_length], s - [0, 0, half_length]]))


def sphere_mesh(radius: float, n_lat: int = 12, n_lon: int = 24) -> Mesh:
    return convex_mesh(sphere_points(radius, n_lat, n_lon))


def transform_points(points: np.ndarray, pos, quat_wxyz) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat_wxyz, dtype=float))
    return np.asarray(points, dtype=float) @ R.reshape(3, 3).T + np.asarray(pos, dtype=float)


def merge_meshes(meshes: list[Mesh]) -> Mesh:
    verts, faces, offset = [], [], 0
    for v, f in meshes:
        verts.append(np.asarray(v, dtype=np.float32))
        faces.append(np.asarray(f, dtype=np.int64) + offset)
        offset += len(v)
    return np.vstack(verts).astype(np.float32), np.vstack(faces).astype(np.uint32)


def mujoco_geom_mesh(geom_type: int, size: np.ndarray) -> Mesh:
    """Mesh of a MuJoCo primitive geom of ``geom_type`` with MuJoCo's ``size`` semantics."""
    t = mujoco.mjtGeom
    if geom_type == t.mjGEOM_BOX:
        return box_mesh(size[:3])
    if geom_type == t.mjGEOM_CYLINDER:
        return cylinder_mesh(size[0], size[1])
    if geom_type == t.mjGEOM_CAPSULE:
        return capsule_mesh(size[0], size[1])
    if geom_type == t.mjGEOM_SPHERE:
        return sphere_mesh(size[0])
    if geom_type == t.mjGEOM_ELLIPSOID:
        v, f = sphere_mesh(1.0)
        return (v * np.asarray(size[:3], dtype=np.float32)).astype(np.float32), f
    raise ValueError(f"geom type {geom_type} has no viewer mesh (primitives only)")


# ----------------------------------------------------------------------- obstacles / envelopes


def quat_from_yaw(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def shape_points(shape: str, dims) -> np.ndarray:
    """Vertices (N, 3) of an obstacle's convex shape in its own frame (origin = support point,
    z up, before yaw): box (sx, sy, sz) full extents, cylinder (radius, height), sphere (radius,)."""
    if shape == "box":
        sx, sy, sz = dims
        return np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (0.0, sz)])
    if shape == "cylinder":
        r, h = dims
        return np.vstack([circle_points(r, 0.0, 40), circle_points(r, h, 40)])
    if shape == "sphere":
        (r,) = dims
        return sphere_points(r, 14, 28) + [0, 0, r]
    raise ValueError(f"unknown shape '{shape}' (valid: box, cylinder, sphere)")


def obstacle_mesh(shape: str, dims, inflation_m: float = 0.0) -> Mesh:
    """Mesh of an obstacle, or of its envelope: the exact Minkowski sum of the shape with a ball of
    radius ``inflation_m`` (a rounded box / rounded cylinder / larger sphere), in the obstacle's
    frame (origin = support point, before yaw). Triangulated from the hull of sampled points, so
    it lies inside the true envelope by at most the chord error (< 1 mm at 5 cm)."""
    base = shape_points(shape, dims)
    if inflation_m <= 0:
        if shape == "box":
            v, f = box_mesh(np.asarray(dims) / 2)
            return (v + np.float32([0, 0, dims[2] / 2])).astype(np.float32), f
        return convex_mesh(base)
    if shape == "sphere":
        (r,) = dims
        return convex_mesh(sphere_points(r + inflation_m, 14, 28) + [0, 0, r])
    ball = sphere_points(inflation_m, 8, 16)
    return convex_mesh((base[:, None, :] + ball[None, :, :]).reshape(-1, 3))


def object_dims(obj) -> tuple[str, tuple[float, ...], float]:
    """(shape, dims, yaw) of a scene object or a report object (dict) in Primitive conventions."""
    get = obj.get if isinstance(obj, dict) else lambda k, d=None: getattr(obj, k, d)
    shape = get("shape")
    if shape == "box":
        return "box", tuple(float(v) for v in get("size")), float(get("yaw", 0.0) or 0.0)
    if shape == "cylinder":
        return "cylinder", (float(get("radius")), float(get("height"))), 0.0
    if shape == "sphere":
        return "sphere", (float(get("radius")),), 0.0
    raise ValueError(f"unknown shape {shape!r}")


# ------------------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class FrustumSpec:
    """What viser's camera frustum needs: vertical fov [rad], aspect w/h, pose of the optical frame
    (OpenCV: x right, y down, z forward, as viser's frustums)."""

    fov_rad: float
    aspect: float
    position: np.ndarray
    wxyz: np.ndarray


def camera_frustum(intr: CameraIntrinsics = CameraIntrinsics(), position=CAMERA_POSITION_M,
                   pitch: float = CAMERA_PITCH_RAD) -> FrustumSpec:
    T = T_base_optical(position, pitch)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, T[:3, :3].flatten())
    return FrustumSpec(2.0 * math.atan(intr.height / (2.0 * intr.fy)), intr.width / intr.height, T[:3, 3].copy(), q)


# -------------------------------------------------------------------------------------- robot


@dataclass
class BodyVisual:
    """The visual geometry of one robot body, merged into one mesh per colour (body frame)."""

    name: str
    body_id: int
    meshes: list[tuple[tuple[int, int, int], float, Mesh]] = field(default_factory=list)  # (rgb, alpha, mesh)


#: Vertex-clustering cell of the robot's link meshes in the viewer [m]: Kinova's and Robotiq's
#: meshes have about 120,000 triangles, too many for a browser's software WebGL to redraw while
#: the arm moves; an 8 mm cell (about 20,000 left) keeps the silhouette. The collision model is
#: not affected.
VIEW_MESH_CELL_M = 0.008


def cluster_decimate(vertices: np.ndarray, faces: np.ndarray, cell_m: float = VIEW_MESH_CELL_M) -> Mesh:
    """Vertex-clustering simplification: vertices in one ``cell_m`` cube merge into their mean;
    triangles that collapse (two corners in one cell) or repeat are dropped. For display only."""
    v = np.asarray(vertices, dtype=float)
    _, inv = np.unique(np.floor(v / cell_m).astype(np.int64), axis=0, return_inverse=True)
    inv = inv.ravel()
    n = int(inv.max()) + 1
    merged = np.zeros((n, 3))
    np.add.at(merged, inv, v)
    merged /= np.bincount(inv, minlength=n)[:, None]
    f = inv[np.asarray(faces)]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    _, keep = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return merged, f[np.sort(keep)]


def robot_visuals(model: mujoco.MjModel, group: int = VISUAL_GROUP) -> list[BodyVisual]:
    """Visual geoms (``group``) of the robot's bodies, as meshes in each body's frame (link meshes
    simplified for the viewer by :func:`cluster_decimate`)."""
    out = []
    for name in ROBOT_BODIES:
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            continue
        by_colour: dict[tuple[int, int, int, int], list[Mesh]] = {}
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != bid or model.geom_group[g] != group:
                continue
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:  # Kinova's / Robotiq's link meshes
                mid = model.geom_dataid[g]
                va, vn = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
                fa, fn = model.mesh_faceadr[mid], model.mesh_facenum[mid]
                v, f = cluster_decimate(model.mesh_vert[va:va + vn], model.mesh_face[fa:fa + fn])
            else:
                v, f = mujoco_geom_mesh(int(model.geom_type[g]), model.geom_size[g])
            v = transform_points(v, model.geom_pos[g], model.geom_quat[g])
            rgba = tuple(int(round(255 * c)) for c in model.geom_rgba[g])
            by_colour.setdefault(rgba, []).append((v.astype(np.float32), f))
        bv = BodyVisual(name, bid)
        for rgba, meshes in by_colour.items():
            bv.meshes.append((rgba[:3], rgba[3] / 255.0, merge_meshes(meshes)))
        out.append(bv)
    return out


class Replay:
    """Kinematic replay of an executed motion in a world model (robot + true objects).

    ``pose(q, t)`` puts the arm at ``q`` and every moving obstacle where its ``motion`` puts it
    at execution time ``t`` [s], then reads body poses, the TCP and the true clearance (MuJoCo's
    collision pass against the real objects, as the simulator measures it)."""

    def __init__(self, world):
        self.world = world
        self.model = world.model
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in ARM_JOINTS])
        self.tcp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self.body_ids = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ROBOT_BODIES}
        self.body_ids = {n: b for n, b in self.body_ids.items() if b >= 0}
        scene = world.scene
        self.moving = list(scene.moving_objects) if scene is not None else []

    def _set(self, q, t: float) -> None:
        self.data.qpos[self.qadr] = np.asarray(q, dtype=float)
        for obj in self.moving:
            self.data.mocap_pos[self.world.object_mocap[obj.id]] = obj.position_at(t)

    def body_poses(self, q, t: float = 0.0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """{body name: (position (3,), quat wxyz (4,))} at ``q`` (7,) [rad]."""
        self._set(q, t)
        mujoco.mj_kinematics(self.model, self.data)
        return {n: (self.data.xpos[b].copy(), self.data.xquat[b].copy()) for n, b in self.body_ids.items()}

    def tcp_positions(self, qs: np.ndarray) -> np.ndarray:
        """TCP positions (N, 3) [m] for joint vectors ``qs`` (N, 7)."""
        out = np.zeros((len(qs), 3))
        for i, q in enumerate(qs):
            self.data.qpos[self.qadr] = q
            mujoco.mj_kinematics(self.model, self.data)
            out[i] = self.data.site_xpos[self.tcp]
        return out

    def true_clearance(self, q, t: float, distmax_m: float = 0.5) -> float:
        """Smallest signed distance [m] from the robot's collision geoms to the true objects at
        (q, t) (``mj_geomDistance``, exact for primitives; ``distmax_m`` if nothing is nearer;
        negative = penetration)."""
        self._set(q, t)
        mujoco.mj_kinematics(self.model, self.data)
        fromto = np.zeros(6)
        best = distmax_m
        for g_obj in (g for gs in self.world.object_collision_geoms.values() for g in gs):
            for g_rob in self.world.robot_geoms:
                best = min(best, mujoco.mj_geomDistance(self.model, self.data, g_rob, g_obj, distmax_m, fromto))
        return float(best)


def densify_joint_path(path: np.ndarray, max_step_rad: float = 0.02) -> np.ndarray:
    """Joint waypoints (K, 7) linearly interpolated so no joint moves more than ``max_step_rad``."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(np.max(np.abs(b - a)) / max_step_rad)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * k / n)
    return np.array(out)


def subsample_indices(n: int, max_samples: int) -> np.ndarray:
    """At most ``max_samples`` indices spread over ``range(n)``, first and last included."""
    if n <= max_samples:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, max_samples)).astype(int))


# ------------------------------------------------------------------------ picking a surface

#: A goal picked on a surface stands off it by this much along the surface normal [m] (the TCP
#: never targets a point on an object's skin).
PICK_STANDOFF_M = 0.03


@dataclass(frozen=True)
class SurfaceHit:
    """Where a view ray first meets a shown surface (base frame, metres): the point, the unit
    normal of the surface there (facing the viewer), the distance along the ray and what was hit
    (an object id, or ``"floor"``)."""

    point: np.ndarray
    normal: np.ndarray
    distance_m: float
    target: str

    def goal(self, standoff_m: float = PICK_STANDOFF_M) -> np.ndarray:
        """The goal position for this hit: ``standoff_m`` off the surface along its normal."""
        return self.point + float(standoff_m) * self.normal


def _unit_ray(origin, direction) -> tuple[np.ndarray, np.ndarray]:
    o = np.asarray(origin, dtype=float).reshape(3)
    d = np.asarray(direction, dtype=float).reshape(3)
    n = float(np.linalg.norm(d))
    if not (np.all(np.isfinite(o)) and math.isfinite(n) and n > 1e-12):
        raise ValueError(f"a ray needs a finite origin and a non-zero direction, got {o}, {d}")
    return o, d / n


def ray_mesh(origin, direction, mesh: Mesh, eps: float = 1e-12) -> tuple[float, np.ndarray] | None:
    """First hit of the ray ``origin + s * direction`` (s > 0, ``direction`` any length; s in
    metres along the unit direction) with the triangles of ``mesh``: (s, unit face normal facing
    the ray's origin), or None. Möller-Trumbore over all faces at once; both sides count."""
    o, d = _unit_ray(origin, direction)
    v, f = np.asarray(mesh[0], dtype=float), np.asarray(mesh[1], dtype=np.int64)
    if len(f) == 0:
        return None
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > eps
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = o - a
    u = np.einsum("ij,ij->i", tv, p) * inv
    qv = np.cross(tv, e1)
    w = (qv @ d) * inv
    s = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (s > 1e-9)
    if not hit.any():
        return None
    k = int(np.flatnonzero(hit)[np.argmin(s[hit])])
    n = np.cross(e1[k], e2[k])
    n /= np.linalg.norm(n)
    if n @ d > 0:
        n = -n
    return float(s[k]), n


def ray_floor(origin, direction, floor_z: float = 0.0) -> float | None:
    """Distance s > 0 [m] along the unit ray to the plane z = ``floor_z`` from above, or None
    (the ray points away from it, runs parallel, or starts below it)."""
    o, d = _unit_ray(origin, direction)
    if o[2] <= floor_z or d[2] >= -1e-12:
        return None
    return float((floor_z - o[2]) / d[2])


def pick_surface(origin, direction, meshes: dict[str, Mesh], floor_z: float | None = 0.0) -> SurfaceHit | None:
    """The nearest surface a click's ray meets: any of ``meshes`` ({id: world-frame mesh}, the
    objects as shown) or the floor at ``floor_z`` (None: no floor); None if it meets nothing."""
    o, d = _unit_ray(origin, direction)
    best: SurfaceHit | None = None
    for target, mesh in meshes.items():
        h = ray_mesh(o, d, mesh)
        if h is not None and (best is None or h[0] < best.distance_m):
            best = SurfaceHit(o + h[0] * d, h[1], h[0], str(target))
    if floor_z is not None:
        s = ray_floor(o, d, floor_z)
        if s is not None and (best is None or s < best.distance_m):
            best = SurfaceHit(o + s * d, np.array([0.0, 0.0, 1.0]), s, "floor")
    return best


@dataclass(frozen=True)
class ObjectShape:
    """How the viewer draws a scene object: ``mesh`` in the object's frame (origin at its support
    point ``position``), turned by ``wxyz`` about it; ``top_m``: the mesh's highest point above the
    support point (where a label goes)."""

    mesh: Mesh
    position: np.ndarray
    wxyz: np.ndarray
    top_m: float
    flat_shading: bool

    @property
    def world_mesh(self) -> Mesh:
        v, f = self.mesh
        return transform_points(v, self.position, self.wxyz).astype(np.float32), f


def scene_object_shape(obj) -> ObjectShape:
    """The drawing of a scene object: a box / cylinder / sphere (Primitive conventions) or a mesh
    object (``robonav.world.scene.MeshObject``: its placed visual mesh, base-frame axes)."""
    position = np.asarray(obj.position, dtype=float)
    if getattr(obj, "shape", None) == "mesh":
        (v, f), _ = mesh_object_parts(obj)
        v = np.asarray(v, dtype=np.float32)
        return ObjectShape((v, np.asarray(f, dtype=np.uint32)), position, np.array([1.0, 0.0, 0.0, 0.0]),
                           float(v[:, 2].max()), False)
    shape, dims, yaw = object_dims(obj)
    top = 2 * dims[0] if shape == "sphere" else dims[-1]
    return ObjectShape(obstacle_mesh(shape, dims), position, quat_from_yaw(yaw), float(top), shape == "box")


def scene_object_distance(point, obj) -> float:
    """Signed distance [m] from ``point`` (base frame) to a scene object's surface (negative
    inside): :func:`point_obstacle_distance` for primitives, the placed closed mesh for a mesh object."""
    if getattr(obj, "shape", None) == "mesh":
        return point_mesh_distance(point, scene_object_shape(obj).world_mesh)
    shape, dims, yaw = object_dims(obj)
    return point_obstacle_distance(point, shape, dims, obj.position, yaw)


def point_mesh_distance(point, mesh: Mesh) -> float:
    """Signed distance [m] from ``point`` to a closed triangle mesh (negative inside): the nearest
    point of any triangle (its face or its edges), the sign from the generalised winding number
    (the triangles' solid angles seen from the point, summed: 1 inside, 0 outside)."""
    p = np.asarray(point, dtype=float).reshape(3)
    v, f = np.asarray(mesh[0], dtype=float), np.asarray(mesh[1], dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    best = np.inf
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=1)
    ok = nn > 1e-15
    if ok.any():
        nu = n[ok] / nn[ok, None]
        A, B, C = a[ok], b[ok], c[ok]
        h = np.einsum("ij,ij->i", p - A, nu)
        q = p - h[:, None] * nu
        inside = np.ones(len(h), bool)
        for x, y in ((A, B), (B, C), (C, A)):
            inside &= np.einsum("ij,ij->i", np.cross(y - x, q - x), nu) >= 0
        if inside.any():
            best = float(np.abs(h[inside]).min())
    for x, y in ((a, b), (b, c), (c, a)):
        e = y - x
        t = np.clip(np.einsum("ij,ij->i", p - x, e) / np.maximum(np.einsum("ij,ij->i", e, e), 1e-30), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(p - (x + t[:, None] * e), axis=1).min()))
    A, B, C = a - p, b - p, c - p
    la, lb, lc = (np.linalg.norm(X, axis=1) for X in (A, B, C))
    det = np.einsum("ij,ij->i", A, np.cross(B, C))
    den = (la * lb * lc + np.einsum("ij,ij->i", A, B) * lc + np.einsum("ij,ij->i", B, C) * la
           + np.einsum("ij,ij->i", C, A) * lb)
    winding = float(np.sum(2.0 * np.arctan2(det, den)) / (4.0 * math.pi))
    return -best if abs(winding) > 0.5 else best


def object_world_mesh(shape: str, dims, position, yaw: float = 0.0) -> Mesh:
    """An obstacle's mesh as the viewer shows it, in the base frame (support point ``position``)."""
    v, f = obstacle_mesh(shape, dims)
    return transform_points(v, position, quat_from_yaw(yaw)).astype(np.float32), f


def point_obstacle_distance(point, shape: str, dims, position, yaw: float = 0.0) -> float:
    """Signed distance [m] from ``point`` (base frame) to an obstacle's surface (negative inside):
    exact for the box (full extents ``dims``, support point ``position``, turned by ``yaw`` about z),
    the upright cylinder (radius, height) and the sphere (radius,), in Primitive conventions."""
    p = np.asarray(point, dtype=float) - np.asarray(position, dtype=float)
    if shape == "sphere":
        (r,) = dims
        return float(np.linalg.norm(p - [0.0, 0.0, r]) - r)
    if shape == "box":
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([c * p[0] + s * p[1], -s * p[0] + c * p[1], p[2] - dims[2] / 2])
        q = np.abs(local) - np.asarray(dims, dtype=float) / 2
        return float(np.linalg.norm(np.maximum(q, 0.0)) + min(float(q.max()), 0.0))
    if shape == "cylinder":
        r, h = dims
        q = np.array([math.hypot(p[0], p[1]) - r, abs(p[2] - h / 2) - h / 2])
        return float(np.linalg.norm(np.maximum(q, 0.0)) + min(float(q.max()), 0.0))
    raise ValueError(f"unknown shape '{shape}' (valid: box, cylinder, sphere)")
