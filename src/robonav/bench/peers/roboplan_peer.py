"""roboplan (Pinocchio + coal, C++ RRT-Connect and path shortcutting) as a peer planner.

Geometry: the project's MJCF (``robonav.robot.model.MODEL_PATH``) read by Pinocchio's MJCF parser
(``roboplan.core.loadMjcfModel``): the robot's collision geoms (group 3) become coal capsules,
boxes and a cylinder, the same shapes the planning scene uses.

Requirements built into the geometry (roboplan has no padding option; its checks are boolean):

* every robot geom is inflated by ``self_pad`` = half the self clearance (1 mm), so two robot
  geoms keep 2 mm apart;
* obstacle i is inflated by ``sigma_i - self_pad``, so the raw robot keeps sigma_i from it;
* the floor plane is raised to ``floor_clearance - self_pad`` (the raw robot keeps 1 cm);
* capsules and spheres inflate exactly; boxes and cylinders stay boxes and cylinders (a superset of
  the Minkowski sum: stricter than the planning scene near edges and corners, never looser).

Collision pairs: exactly the pairs MuJoCo's collision filter lets through for the MJCF
(parent-child and weld filter, ``<contact><exclude>``), computed with MuJoCo itself (every pair
within a huge margin is reported); Pinocchio's parser enables every pair and ignores excludes.
Obstacles are checked against every robot body except the base (robonav never checks that pair:
the base and a world-fixed obstacle are in MuJoCo's same weld group), never against the floor or
each other.

Edges are checked discretely (``collision_check_step_size``, joint-space Euclidean distance, rad;
bisection order): the peer has no continuous guarantee, which is why the benchmark checks its
paths with the independent dense checker. The default step 0.01 rad moves a robot point at most
about 2 cm (the lever-arm bound, 2.03 m per rad), the size of the padding.

Pitfalls handled here: Pinocchio 4.1 places the MJCF's ``tcp`` / ``flange`` sites relative to the
wrong frame (0.30 m off), so :meth:`RoboplanPeer.tcp` uses the ``gripper`` body frame plus the
TCP offset; Pinocchio reads only the first top-level body, so the floor is hung under the fixed
base (same world pose); ``loadMjcfModel`` takes a path, so the padded MJCF goes through a
temporary file. roboplan's ``plan`` takes one goal: the peer tries the valid goal configurations
nearest first, each with what is left of the budget. Its shortcutter has no time limit (only
iteration counts); its time is part of ``planning_time_s`` and reported on its own.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import metadata
from itertools import combinations
from pathlib import Path
from typing import Mapping, Sequence

import mujoco
import numpy as np
from roboplan import core, rrt

from robonav.limits import DEFAULT_LIMITS, Limits
from robonav.robot.model import ARM_JOINTS, COLLISION_GROUP, MODEL_PATH, TCP_OFFSET_M
from robonav.world.primitives import Primitive

FLOOR_BODY = "floor_body"
OBSTACLE_PREFIX = "obs:"
#: Default discrete edge-check step [rad] (joint-space Euclidean distance).
DEFAULT_STEP_RAD = 0.01
#: roboplan's default: the longest edge [rad]; also its direct start-goal try and extension step.
DEFAULT_MAX_CONNECTION_RAD = 3.0


def _version() -> str:
    try:
        return metadata.version("roboplan")
    except metadata.PackageNotFoundError:
        return "unknown"


def _fmt(v) -> str:
    return " ".join(f"{float(x):.10g}" for x in np.atleast_1d(v))


def padded_mjcf(src: Path, self_pad_m: float, floor_z_m: float) -> str:
    """MJCF text of the robot's collision geoms only, each inflated by ``self_pad_m`` [m], with the
    floor plane at z = ``floor_z_m`` inside body ``FLOOR_BODY`` (under the fixed base)."""
    probe = mujoco.MjModel.from_xml_path(str(src))            # resolves class defaults (group, size)
    root = ET.parse(src).getroot()
    for tag in ("actuator", "keyframe", "visual", "asset", "sensor", "tendon", "custom"):
        for el in root.findall(tag):
            root.remove(el)
    wb = root.find("worldbody")
    for el in list(wb):
        if el.tag in ("light", "camera"):
            wb.remove(el)

    def walk(body):
        for child in list(body):
            if child.tag == "body":
                walk(child)
                continue
            if child.tag != "geom":
                continue
            name = child.get("name")
            gid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_GEOM, name) if name else -1
            if name == "floor" or gid < 0 or probe.geom_group[gid] != COLLISION_GROUP:
                body.remove(child)                           # the floor is re-added below; visual geoms go
                continue
            child.attrib.pop("material", None)
            size = np.array([float(x) for x in child.get("size").split()])
            gtype = int(probe.geom_type[gid])
            if gtype in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_SPHERE)):
                size[0] += self_pad_m                         # radius (exact)
            elif gtype == int(mujoco.mjtGeom.mjGEOM_BOX):
                size += self_pad_m                            # half extents (conservative at edges)
            elif gtype == int(mujoco.mjtGeom.mjGEOM_CYLINDER):
                size[:2] += self_pad_m                        # radius, half height (conservative at rims)
            else:
                raise ValueError(f"roboplan peer: unsupported robot collision geom type {gtype} ({name})")
            child.set("size", _fmt(size))

    walk(wb)
    base = wb.find("body")
    if base is None or base.find("joint") is not None or base.get("pos") not in (None, "0 0 0") \
            or base.get("quat") is not None:
        raise ValueError("roboplan peer: expected the robot's fixed root body at the origin")
    floor = ET.SubElement(base, "body", {"name": FLOOR_BODY, "pos": _fmt((0, 0, floor_z_m))})
    ET.SubElement(floor, "geom", {"name": "floor", "type": "plane", "size": "3 3 0.05",
                                  "contype": "2", "conaffinity": "1"})
    return ET.tostring(root, encoding="unicode")


def mujoco_body_pairs(src: Path) -> set[frozenset[str]]:
    """Body-name pairs (the floor as ``FLOOR_BODY``) that MuJoCo's collision filter checks in the
    MJCF: with every margin huge, every filtered-in geom pair is a contact. Raises if a body pair
    is only partly filtered in (the peer's pairs are per body)."""
    m = mujoco.MjModel.from_xml_path(str(src))
    d = mujoco.MjData(m)
    active = (m.geom_contype | m.geom_conaffinity) > 0
    m.geom_margin[:] = np.where(active, 100.0, 0.0)
    m.body_margin[:] = 100.0
    if m.nkey:
        d.qpos[:] = m.key_qpos[0]
    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)

    def body(g: int) -> str:
        return FLOOR_BODY if m.geom(g).name == "floor" else m.body(m.geom_bodyid[g]).name

    geom_pairs = {frozenset((int(a), int(b))) for a, b in d.contact.geom[:d.ncon]}
    pairs = {frozenset(body(g) for g in p) for p in geom_pairs}
    geoms_of: dict[str, list[int]] = {}
    for g in range(m.ngeom):
        if active[g] and (m.geom_group[g] == COLLISION_GROUP or m.geom(g).name == "floor"):
            geoms_of.setdefault(body(g), []).append(g)
    for p in pairs:
        a, b = tuple(p)
        if any(frozenset((ga, gb)) not in geom_pairs for ga in geoms_of[a] for gb in geoms_of[b]):
            raise ValueError(f"roboplan peer: body pair {a}-{b} is only partly checked by MuJoCo")
    return pairs


@dataclass
class PeerResult:
    """What the peer returns. ``status``: ``exact`` (a path), ``invalid_start``, ``invalid_goal``
    (no goal configuration is valid for the peer), ``timeout`` / ``failed``. Times [s]: the whole
    call (wall and CPU), the RRT part and the shortcutting part (wall)."""

    status: str
    path: list = field(default_factory=list)
    raw_path: list = field(default_factory=list)
    goal_index: int | None = None
    planning_time_s: float = 0.0
    cpu_time_s: float = 0.0
    rrt_time_s: float = 0.0
    shortcut_time_s: float = 0.0
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "exact" and bool(self.path)


class RoboplanPeer:
    """One roboplan scene: the robot and the current obstacles. Not thread-safe (one per process).

    ``step_rad``: discrete edge-check step [rad] of the RRT and the shortcutter;
    ``max_connection_rad``: roboplan's ``max_connection_distance`` (default 3.0, roboplan's own);
    ``shortcut``: run roboplan's ``PathShortcutter`` with its default options."""

    name = "roboplan"

    def __init__(self, step_rad: float = DEFAULT_STEP_RAD, max_connection_rad: float = DEFAULT_MAX_CONNECTION_RAD,
                 shortcut: bool = True, limits: Limits = DEFAULT_LIMITS, mjcf_path: Path = MODEL_PATH,
                 max_nodes: int = 100_000):
        if not (math.isfinite(step_rad) and step_rad > 0):
            raise ValueError(f"step_rad must be > 0, got {step_rad}")
        self.step_rad = float(step_rad)
        self.max_connection_rad = float(max_connection_rad)
        self.shortcut = bool(shortcut)
        self.max_nodes = int(max_nodes)
        self.self_pad_m = 0.5 * limits.self_clearance_m
        xml = padded_mjcf(Path(mjcf_path), self.self_pad_m, limits.floor_clearance_m - self.self_pad_m)
        fd, tmp = tempfile.mkstemp(suffix=".xml", prefix="robonav_roboplan_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(xml)
            self.scene = core.Scene("robonav_gen3", core.loadMjcfModel(tmp))
        finally:
            os.unlink(tmp)
        self.joint_names = list(self.scene.getJointNames())
        if tuple(self.joint_names) != ARM_JOINTS:
            raise ValueError(f"roboplan peer: joints {self.joint_names}, expected {ARM_JOINTS}")
        lo, hi = self.scene.getPositionLimitVectors()
        self.q_lower, self.q_upper = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        allowed = mujoco_body_pairs(Path(mjcf_path))
        bodies = sorted({b for p in allowed for b in p})
        self.scene.setCollisions([(a, b) for a, b in combinations(bodies, 2) if frozenset((a, b)) not in allowed], False)
        self.robot_body_pairs = len(allowed)
        self._obstacles: list[str] = []

    def describe(self) -> dict:
        """Name, version and settings (for benchmark metadata)."""
        return {"name": self.name, "version": _version(), "step_rad": self.step_rad,
                "max_connection_rad": self.max_connection_rad, "shortcut": self.shortcut,
                "settings": f"roboplan {_version()}, RRT-Connect, edge check step {self.step_rad:g} rad (bisection), "
                            f"max connection {self.max_connection_rad:g} rad, shortcutting {'on' if self.shortcut else 'off'}, "
                            f"padding in the geometry"}

    # ------------------------------------------------------------------ obstacles
    def set_obstacles(self, primitives: Sequence[Primitive], sigmas_m: Mapping[str, float]) -> None:
        """Replace the obstacles: each primitive inflated by its ``sigmas_m[id]`` minus the robot's pad."""
        for name in self._obstacles:
            self.scene.removeGeometry(name)
        self._obstacles = []
        color = np.array([0.8, 0.4, 0.2, 0.5])
        for p in primitives:
            s = float(sigmas_m[p.id]) - self.self_pad_m
            if s < 0:
                raise ValueError(f"obstacle {p.id}: sigma {sigmas_m[p.id]} below the robot's pad {self.self_pad_m}")
            name = OBSTACLE_PREFIX + p.id
            T = np.eye(4)
            pos = np.asarray(p.position, dtype=float)
            if p.shape == "box":
                sx, sy, sz = p.dims
                c, si = math.cos(p.yaw), math.sin(p.yaw)
                T[:3, :3] = [[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]]
                T[:3, 3] = pos + [0.0, 0.0, sz / 2]
                self.scene.addBoxGeometry(name, "universe", core.Box(sx + 2 * s, sy + 2 * s, sz + 2 * s), T, color)
            elif p.shape == "cylinder":
                r, h = p.dims
                T[:3, 3] = pos + [0.0, 0.0, h / 2]
                self.scene.addCylinderGeometry(name, "universe", core.Cylinder(r + s, h + 2 * s), T, color)
            else:
                (r,) = p.dims
                T[:3, 3] = pos + [0.0, 0.0, r]
                self.scene.addSphereGeometry(name, "universe", core.Sphere(r + s), T, color)
            self._obstacles.append(name)
        off = [(n, FLOOR_BODY) for n in self._obstacles] + [(n, "base_link") for n in self._obstacles]
        off += list(combinations(self._obstacles, 2))
        if off:
            self.scene.setCollisions(off, False)

    # ------------------------------------------------------------------ queries
    def is_valid(self, q) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.q_lower - 1e-9) and np.all(q <= self.q_upper + 1e-9)) \
            and not self.scene.hasCollisions(q)

    def tcp(self, q) -> np.ndarray:
        """TCP pose (4, 4) in the base frame: the ``gripper`` body frame + ``TCP_OFFSET_M`` along its z."""
        T = np.array(self.scene.forwardKinematics(np.asarray(q, dtype=float), "gripper"))
        off = np.eye(4)
        off[2, 3] = TCP_OFFSET_M
        return T @ off

    def plan(self, start, goals: Sequence, time_budget_s: float = 1.0, seed: int = 0) -> PeerResult:
        """RRT-Connect from ``start`` to the nearest valid goal configuration (then the next ones,
        each with what is left of ``time_budget_s``), then shortcutting."""
        t0, c0 = time.perf_counter(), time.process_time()

        def done(status, **kw) -> PeerResult:
            return PeerResult(status, planning_time_s=time.perf_counter() - t0, cpu_time_s=time.process_time() - c0, **kw)

        q0 = np.asarray(start, dtype=float)
        if not self.is_valid(q0):
            return done("invalid_start", message="the start is in collision with the padded geometry")
        gs = [np.asarray(g, dtype=float) for g in goals]
        order = sorted((i for i, g in enumerate(gs) if self.is_valid(g)), key=lambda i: float(np.linalg.norm(gs[i] - q0)))
        if not order:
            return done("invalid_goal", message=f"none of the {len(gs)} goal configurations is valid for the padded geometry")
        msg, t_rrt = "", 0.0
        for gi in order:
            left = time_budget_s - (time.perf_counter() - t0)
            if left <= 1e-3:
                break
            opts = rrt.RRTOptions(group_name="", max_nodes=self.max_nodes, max_connection_distance=self.max_connection_rad,
                                  collision_check_step_size=self.step_rad, collision_check_use_bisection=True,
                                  max_planning_time=left, rrt_connect=True)
            planner = rrt.RRT(self.scene, opts)
            planner.setRngSeed(int(seed))
            t1 = time.perf_counter()
            try:
                jp = planner.plan(core.JointConfiguration(self.joint_names, q0), core.JointConfiguration(self.joint_names, gs[gi]))
            except RuntimeError as e:        # roboplan raises on failure (timeout, node limit, ...)
                t_rrt += time.perf_counter() - t1
                msg = str(e)
                continue
            t_rrt += time.perf_counter() - t1
            raw = [np.array(p, dtype=float) for p in jp.positions]
            t2 = time.perf_counter()
            path = list(raw)
            if self.shortcut and len(raw) > 2:
                sc = core.PathShortcutter(self.scene, core.PathShortcuttingOptions(
                    group_name="", max_step_size=self.step_rad, seed=int(seed)))
                path = [np.array(p, dtype=float) for p in sc.shortcut(jp).positions]
            return done("exact", path=path, raw_path=raw, goal_index=gi, rrt_time_s=t_rrt,
                        shortcut_time_s=time.perf_counter() - t2)
        return done("timeout" if "time" in msg.lower() else "failed", rrt_time_s=t_rrt, message=msg)
