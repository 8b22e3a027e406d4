"""The planning scene: the robot plus the perceived obstacles, inflated, in one MuJoCo model.

A configuration ``q`` (7,) [rad] is *valid* when it is inside the joint limits and every robot
collision geom keeps

* distance >= ``sigma_i`` to every obstacle g_i (the Minkowski sum g_i (+) B(sigma_i), exactly),
* distance >= ``margins.limits.floor_clearance_m`` (1 cm) to the floor plane z = 0,
* distance >= ``margins.limits.self_clearance_m`` (2 mm) to every non-adjacent robot geom.

Distances are exact signed distances from MuJoCo, one ``mj_kinematics`` + ``mj_collision`` per
state: every participating geom has ``margin = required + LOOKAHEAD_M``, so the collision pass
reports every pair closer than its requirement plus the look-ahead with its distance, and an
unreported pair is at least ``LOOKAHEAD_M`` beyond its requirement.

Exactness. MuJoCo's analytic colliders (capsule-capsule, capsule-box, capsule-sphere,
box-sphere, *-plane) return exact distances inside the margin; its box-box collider and the
convex (CCD) path used for cylinders do not (measured here: box-box misses pairs 3 cm apart and
overestimates by up to 1.3 cm; capsule-cylinder overestimates by up to 5 cm). So those geoms take
part in the collision pass through an enclosing *proxy* capsule (robot: the four gripper boxes and
the base cylinder; obstacles: cylinders); a proxy pair found within range is refined with
``mj_geomDistance`` on the real geoms (GJK, exact to 1e-10 m here). A proxy encloses its geom, so
a proxy distance is a lower bound and an unreported proxy pair is out of range for the real one.

The conservative-advancement bound used by :mod:`robonav.planning.validation` lives here too
(:class:`LeverArms`): any point of robot link ``k`` moves at most ``sum_j R[j, k] |dq_j|`` when the
joints move by ``dq`` along a straight joint-space segment.
"""

from __future__ import annotations

import copy
import math
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from time import perf_counter as _perf
from typing import Iterable, Sequence

import mujoco
import numpy as np

from robonav.planning.margins import SafetyMargins
from robonav.robot.model import (ARM_JOINTS, COLLISION_GROUP, MODEL_PATH, ROBOT_BODIES, RobotModel, load_robot,
                                 robot_xml_root)
from robonav.world.primitives import Primitive

#: Pairs up to this far beyond their requirement are reported with their distance [m]; the
#: conservative advancement never steps further than this on any robot point.
LOOKAHEAD_M = 0.05
#: Proxy pairs farther than this beyond their requirement are not refined (see ``refine_below_m``) [m].
REFINE_BELOW_M = 0.02
#: Joint-limit tolerance for states handed in from outside (a measured, stopped arm) [rad].
LIMIT_TOL_RAD = 1e-6
OBSTACLE_PREFIX = "obs:"
PROXY_PREFIX = "proxy:"
#: contype / conaffinity of the geoms in the collision pass: robot <-> robot, robot <-> world.
_ROBOT_BITS = (1, 1)
_WORLD_BITS = (2, 1)
#: Pair types MuJoCo computes exactly with a margin (analytic colliders).
_EXACT_TYPES = {int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_PLANE)}
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_CYL = int(mujoco.mjtGeom.mjGEOM_CYLINDER)

FLOOR_ID = "floor"
SELF_ID = "self"


@dataclass(frozen=True)
class PlanningObstacle:
    """One inflated obstacle of the scene: its primitive, sigma_i [m] and how sigma_i was made."""

    primitive: Primitive
    sigma_m: float
    terms: dict
    body_id: int
    geom_id: int            # the real geom (exact shape of the primitive)
    proxy_geom_id: int      # the geom in the collision pass (== geom_id unless a cylinder)

    @property
    def id(self) -> str:
        return self.primitive.id


def _fmt(v: Iterable[float]) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _geom_for(prim: Primitive) -> dict[str, str]:
    """MJCF attributes of the real geom for a primitive (body frame = support point + yaw)."""
    if prim.shape == "box":
        sx, sy, sz = prim.dims
        return {"type": "box", "size": _fmt((sx / 2, sy / 2, sz / 2)), "pos": _fmt((0, 0, sz / 2))}
    if prim.shape == "cylinder":
        r, h = prim.dims
        return {"type": "cylinder", "size": _fmt((r, h / 2)), "pos": _fmt((0, 0, h / 2))}
    (r,) = prim.dims
    return {"type": "sphere", "size": _fmt((r,)), "pos": _fmt((0, 0, r))}


def _enclosing_capsule(gtype: str, size: Sequence[float]) -> tuple[float, float, int]:
    """(radius, half-length, axis) of a capsule enclosing a box (half extents) or a cylinder."""
    if gtype == "cylinder":
        return float(size[0]), float(size[1]), 2
    h = [float(v) for v in size]
    axis = int(np.argmax(h))
    others = [h[i] for i in range(3) if i != axis]
    return math.hypot(*others), h[axis], axis


def _proxy_attrs(name: str, gtype: str, size: Sequence[float], pos: Sequence[float], quat: Sequence[float] | None) -> dict:
    radius, half, axis = _enclosing_capsule(gtype, size)
    a = np.zeros(3)
    a[axis] = half
    if quat is not None:
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
        a = R.reshape(3, 3) @ a
    p = np.asarray(pos, dtype=float)
    return {"name": name, "type": "capsule", "size": _fmt((radius,)), "fromto": _fmt(np.concatenate([p - a, p + a])),
            "group": "5", "rgba": "0 0 1 0.1"}


class LeverArms:
    """Per-link bound on how far robot points move for a joint motion (conservative advancement).

    ``R[j, k]`` [m] bounds the distance from joint ``j``'s axis to any point of the collision
    geometry of chain link ``k`` (link ``k`` is the body moved by joints 1..k; 0 is the base),
    for every configuration: ``R[j, k] = sum_{i=j}^{k-1} l_i + rho_k`` with ``l_i`` the fixed
    distance between the anchors of joints i and i+1 and ``rho_k`` the radius, about joint k's
    anchor, of a ball enclosing link k's geoms (triangle inequality along the chain).

    Bound: along a joint-space segment with joint increments ``dq``, a point of link ``k`` travels
    (arc length) at most ``sum_{j<=k} R[j, k] |dq_j|``, because its velocity is
    ``sum_j qd_j w_j x (p - o_j)``. Relative to link ``a < b`` a point of link ``b`` travels at most
    ``sum_{a<j<=b} R[j, b] |dq_j|`` (joints up to ``a`` move both rigidly). A distance between two
    sets changes no faster than the points move, so a pair with slack ``e`` (distance minus its
    requirement) stays valid while that bound is below ``e``.
    """

    N_LINKS = 8

    def __init__(self, model: mujoco.MjModel, robot_geoms: Sequence[int]):
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ARM_JOINTS]
        joint_body = [int(model.jnt_bodyid[j]) for j in jids]
        # chain index of every body: number of arm joints between it and the world
        self.body_link = np.zeros(model.nbody, dtype=int)
        for b in range(1, model.nbody):
            k, p = 0, b
            while p > 0:
                if p in joint_body:
                    k = max(k, joint_body.index(p) + 1)
                p = int(model.body_parentid[p])
            self.body_link[b] = k
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        anchors = np.zeros((8, 3))   # anchors[k] = anchor of joint k (k = 1..7); [0] the base origin
        for k, j in enumerate(jids, start=1):
            anchors[k] = data.xanchor[j]
        seg = np.array([np.linalg.norm(anchors[i + 1] - anchors[i]) for i in range(1, 7)])  # l_1..l_6
        rho = np.zeros(8)
        for g in robot_geoms:
            k = int(self.body_link[model.geom_bodyid[g]])
            if k == 0:
                continue
            r = np.linalg.norm(data.geom_xpos[g] - anchors[k]) + float(model.geom_rbound[g])
            rho[k] = max(rho[k], r)
        R = np.zeros((8, 8))   # R[j, k], j, k in 1..7
        for k in range(1, 8):
            for j in range(1, k + 1):
                R[j, k] = float(seg[j - 1:k - 1].sum()) + rho[k]
        self.R = R
        # W[a * 8 + b, j - 1]: rate of pair code (a, b) per unit |dq_j|
        W = np.zeros((64, 7))
        for a in range(8):
            for b in range(a + 1, 8):
                for j in range(a + 1, b + 1):
                    W[a * 8 + b, j - 1] = R[j, b]
        self.W = W

    def rates(self, abs_dq: np.ndarray) -> np.ndarray:
        """(64,) bound [m per unit of segment parameter] for every pair code, for increments |dq|."""
        return self.W @ abs_dq

    @staticmethod
    def code(link_a: int, link_b: int) -> int:
        a, b = (link_a, link_b) if link_a <= link_b else (link_b, link_a)
        return a * 8 + b


class PlanningScene:
    """Robot + inflated obstacles. Not thread-safe (one MjData); build one per planning thread.

    Attributes:
        model, data: the planning model (robot collision geoms, proxies, floor, obstacles).
        robot: the :class:`RobotModel` whose limits are enforced.
        margins: the :class:`SafetyMargins` used for sigma_i.
        obstacles: one :class:`PlanningObstacle` per primitive, in input order.
        n_checked: number of states evaluated so far (the "checked states" counter).
    """

    def __init__(self, primitives: Sequence[Primitive], robot: RobotModel | None = None,
                 margins: SafetyMargins | None = None, robot_xml_path: str | Path = MODEL_PATH,
                 lookahead_m: float = LOOKAHEAD_M):
        self.robot = robot or load_robot()
        self.margins = margins or SafetyMargins()
        self.lookahead_m = float(lookahead_m)
        prims = list(primitives)
        ids = [p.id for p in prims]
        if len(set(ids)) != len(ids):
            raise ValueError(f"primitive ids must be unique, got {ids}")
        self.model = mujoco.MjModel.from_xml_string(self._build_xml(prims, robot_xml_path))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in ARM_JOINTS])
        if not np.all(self.qadr == np.arange(7)):
            raise ValueError("the planning model must have the 7 arm joints first in qpos")
        self._qpos = self.data.qpos
        self.q_lower = np.asarray(self.robot.q_lower, dtype=float)
        self.q_upper = np.asarray(self.robot.q_upper, dtype=float)
        self._lo_list, self._hi_list = self.q_lower.tolist(), self.q_upper.tolist()
        self.tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")

        robot_bodies = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ROBOT_BODIES}
        name = lambda g: m.geom(g).name  # noqa: E731
        self.robot_geoms = tuple(g for g in range(m.ngeom) if m.geom_bodyid[g] in robot_bodies
                                 and m.geom_group[g] == COLLISION_GROUP)
        self.floor_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.levers = LeverArms(m, self.robot_geoms)

        # real geom of every geom in the collision pass (itself unless a proxy)
        real = np.arange(m.ngeom)
        for g in range(m.ngeom):
            n = name(g)
            if n.startswith(PROXY_PREFIX):
                real[g] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n[len(PROXY_PREFIX):])
        self._real = real
        self._is_proxy = real != np.arange(m.ngeom)

        self.obstacles: list[PlanningObstacle] = []
        for p in prims:
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBSTACLE_PREFIX + p.id)
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBSTACLE_PREFIX + p.id)
            pid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, PROXY_PREFIX + OBSTACLE_PREFIX + p.id)
            terms = self.margins.breakdown(p)
            self.obstacles.append(PlanningObstacle(p, terms["sigma"], terms, bid, gid, pid if pid >= 0 else gid))
        self._obstacle_index = {o.id: i for i, o in enumerate(self.obstacles)}

        # role of every geom: -1 robot, -2 floor, i >= 0 obstacle i, -3 not in the pass
        role = np.full(m.ngeom, -3, dtype=int)
        link = np.zeros(m.ngeom, dtype=int)
        for g in range(m.ngeom):
            rg = int(real[g])
            if rg in self.robot_geoms:
                role[g] = -1
                link[g] = self.levers.body_link[m.geom_bodyid[g]]
            elif rg == self.floor_geom:
                role[g] = -2
        for i, o in enumerate(self.obstacles):
            role[o.geom_id] = i
            role[o.proxy_geom_id] = i
        self._role = role
        self._link = link
        # pair code for the rate bound (obstacle/floor pairs: base (0) vs the robot link)
        ng = m.ngeom
        code = np.zeros((ng, ng), dtype=np.int64)
        for a in range(ng):
            for b in range(ng):
                la = link[a] if role[a] == -1 else 0
                lb = link[b] if role[b] == -1 else 0
                code[a, b] = LeverArms.code(la, lb)
        self._code = code
        refine = self._is_proxy[:, None] | self._is_proxy[None, :]
        self._refine = refine
        self._speed = np.zeros(len(self.obstacles))
        #: obstacle index -> lowered requirement [m] of the escape under way (``relax``), or None
        self._relaxed: dict[int, float] | None = None
        #: how much lower a tracked obstacle's requirement is while a motion executes [m] (``set_hysteresis``)
        self._hysteresis_m = 0.0
        # the same model with margins = requirements (no look-ahead): a cheap yes/no check
        self._quick_model = copy.copy(self.model)
        self._quick_data = mujoco.MjData(self._quick_model)
        self._apply_requirements()
        self._lock = threading.RLock()
        self.n_checked = 0
        self.check_time_s = 0.0
        #: CA stagnation threshold [m] (see robonav.planning.validation); planning raises it.
        self.min_advance_m = 1e-4
        #: A proxy pair is refined to the real geoms' distance only below this slack [m]; above it
        #: the proxy's (smaller, still valid) slack is used: refinement only lengthens a CA step.
        self.refine_below_m = min(REFINE_BELOW_M, self.lookahead_m)
        #: Where check_segment logs what it certifies (robonav.planning.validation.CertifiedSegments), or None.
        self.certified_log: dict | None = None

    # ------------------------------------------------------------------ building
    def _build_xml(self, prims: Sequence[Primitive], robot_xml_path) -> str:
        root = robot_xml_root(robot_xml_path, meshes=False)  # collision primitives only
        root.set("model", "robonav_planning_scene")
        for tag in ("actuator", "keyframe", "visual", "sensor", "tendon"):
            for el in root.findall(tag):
                root.remove(el)
        worldbody = root.find("worldbody")
        for el in list(worldbody):
            if el.tag in ("light", "camera"):
                worldbody.remove(el)
        # resolve the robot's collision class defaults by compiling once
        probe = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
        robot_bodies = set(ROBOT_BODIES)

        def walk(body, inside_robot: bool):
            for child in list(body):
                if child.tag == "geom":
                    gname = child.get("name")
                    gid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_GEOM, gname) if gname else -1
                    is_collision = gid >= 0 and probe.geom_group[gid] == COLLISION_GROUP and inside_robot
                    if gname == "floor":
                        child.set("contype", str(_WORLD_BITS[0]))
                        child.set("conaffinity", str(_WORLD_BITS[1]))
                    elif not is_collision:
                        body.remove(child)  # visual geometry: not needed for planning
                    else:
                        gtype = int(probe.geom_type[gid])
                        child.set("group", str(COLLISION_GROUP))
                        if gtype in _EXACT_TYPES:
                            child.set("contype", str(_ROBOT_BITS[0]))
                            child.set("conaffinity", str(_ROBOT_BITS[1]))
                        else:
                            child.set("contype", "0")
                            child.set("conaffinity", "0")
                            size = probe.geom_size[gid]
                            tname = "box" if gtype == _BOX else "cylinder"
                            attrs = _proxy_attrs(PROXY_PREFIX + gname, tname, size, probe.geom_pos[gid], probe.geom_quat[gid])
                            attrs.update({"contype": str(_ROBOT_BITS[0]), "conaffinity": str(_ROBOT_BITS[1]),
                                          "density": "0"})
                            ET.SubElement(body, "geom", attrs)
                elif child.tag == "body":
                    walk(child, inside_robot or child.get("name") in robot_bodies)

        walk(worldbody, False)
        for p in prims:
            yaw = p.yaw if p.shape == "box" else 0.0
            body = ET.SubElement(worldbody, "body", {
                "name": OBSTACLE_PREFIX + p.id, "pos": _fmt(np.asarray(p.position, dtype=float)),
                "quat": _fmt(_yaw_quat(yaw))})
            attrs = _geom_for(p)
            attrs.update({"name": OBSTACLE_PREFIX + p.id, "group": "0", "rgba": "0.8 0.4 0.2 0.5"})
            if p.shape == "cylinder":
                attrs.update({"contype": "0", "conaffinity": "0"})
                ET.SubElement(body, "geom", attrs)
                r, h = p.dims
                ET.SubElement(body, "geom", {
                    "name": PROXY_PREFIX + OBSTACLE_PREFIX + p.id, "type": "capsule", "size": _fmt((r,)),
                    "fromto": _fmt((0, 0, 0, 0, 0, h)), "group": "5",
                    "contype": str(_WORLD_BITS[0]), "conaffinity": str(_WORLD_BITS[1])})
            else:
                attrs.update({"contype": str(_WORLD_BITS[0]), "conaffinity": str(_WORLD_BITS[1])})
                ET.SubElement(body, "geom", attrs)
        return ET.tostring(root, encoding="unicode")

    def _apply_requirements(self) -> None:
        """Requirement (sigma) and margin of every pair from the current obstacles.

        MuJoCo's pair margin is the *sum* of the two geom margins, so robot geoms carry
        ``(SELF + L) / 2`` and a world geom with requirement ``r`` carries ``r + L - (SELF + L) / 2``:
        every pair's margin is then exactly its requirement plus the look-ahead ``L``. Body margins
        (used by the mid-phase on bodies with several geoms) are kept at their geoms' maximum.
        """
        m = self.model
        ng = m.ngeom
        la = self.lookahead_m
        self_m, floor_m = self.margins.limits.self_clearance_m, self.margins.limits.floor_clearance_m
        req_geom = np.zeros(ng)
        for g in range(ng):
            r = self._role[g]
            if r == -1:
                req_geom[g] = self_m
            elif r == -2:
                req_geom[g] = floor_m
            elif r >= 0:
                req_geom[g] = self._requirement(self.obstacles[r])
        # requirement of a pair = the larger of the two (robot-robot: SELF; robot-x: x's)
        self._req = np.maximum(req_geom[:, None], req_geom[None, :])
        robot_margin = 0.5 * (self_m + la)
        for g in range(ng):
            if self._role[g] == -3 or not (m.geom_contype[g] | m.geom_conaffinity[g]):
                m.geom_margin[g] = 0.0
            elif self._role[g] == -1:
                m.geom_margin[g] = robot_margin
            else:
                m.geom_margin[g] = req_geom[g] + la - robot_margin
            m.geom_gap[g] = 0.0
        body_margin = np.zeros(m.nbody)
        np.maximum.at(body_margin, m.geom_bodyid, m.geom_margin)
        m.body_margin[:] = body_margin
        mq = self._quick_model
        mq.geom_margin[:] = np.where(m.geom_margin > 0.0, m.geom_margin - 0.5 * la, 0.0)
        mq.geom_gap[:] = 0.0
        body_margin = np.zeros(m.nbody)
        np.maximum.at(body_margin, mq.geom_bodyid, mq.geom_margin)
        mq.body_margin[:] = body_margin
        self._sigma = np.array([o.sigma_m for o in self.obstacles])
        self._build_pair_table()

    def _requirement(self, o: PlanningObstacle) -> float:
        """Obstacle ``o``'s requirement [m]: sigma, less the hysteresis for a tracked one (at most its
        moving term)."""
        if self._hysteresis_m <= 0.0 or o.primitive.track_std_m is None:
            return o.sigma_m
        return o.sigma_m - min(self._hysteresis_m, float(o.terms.get("moving", 0.0)))

    def set_hysteresis(self, delta_m: float) -> None:
        """Lower every tracked obstacle's requirement (``Primitive.track_std_m`` set) by up to
        ``delta_m`` [m], never more than its moving term (v H / 2 + k sigma: the floor and the
        perception terms stay whole), until the next call (0: full sigma again). TPEM sets it while
        a motion planned and certified against the full inflation executes: the tracker's next
        estimates jitter by millimetres, which stopped paths that grazed a mover's inflation at
        the first update. An escape's relaxation (``relax``) still applies on top."""
        if not (math.isfinite(delta_m) and delta_m >= 0.0):
            raise ValueError(f"hysteresis must be a finite number >= 0 [m], got {delta_m!r}")
        self._hysteresis_m = float(delta_m)
        self._apply_requirements()
        self._apply_relax()

    # ------------------------------------------------------------------ obstacle updates
    def obstacle(self, obstacle_id: str) -> PlanningObstacle:
        return self.obstacles[self._obstacle_index[obstacle_id]]

    def update_obstacles(self, primitives: Sequence[Primitive]) -> None:
        """Move existing obstacles (same ids and shapes) to new poses / velocities; a cylinder may
        also change its radius and height (a tracker's reserved cylinders take the size of the object
        they follow).

        sigma_i is recomputed (a moving obstacle's speed changes it). Raises ``KeyError`` for an
        unknown id and ``ValueError`` for a changed shape, or a changed size of a box or sphere:
        build a new scene for those.
        """
        m = self.model
        changed = False
        self._changed()
        for p in primitives:
            i = self._obstacle_index[p.id]
            o = self.obstacles[i]
            if p.shape != o.primitive.shape:
                raise ValueError(f"obstacle {p.id}: shape changed ({o.primitive.shape} -> {p.shape}); rebuild the planning scene")
            if tuple(p.dims) != tuple(o.primitive.dims):
                if p.shape != "cylinder":
                    raise ValueError(f"obstacle {p.id}: size of a {p.shape} changed; rebuild the planning scene")
                self._resize_cylinder(o, *p.dims)
            for mm in (m, self._quick_model):
                mm.body_pos[o.body_id] = np.asarray(p.position, dtype=float)
                mm.body_quat[o.body_id] = _yaw_quat(p.yaw if p.shape == "box" else 0.0)
            terms = self.margins.breakdown(p)
            if abs(terms["sigma"] - o.sigma_m) > 1e-12:
                changed = True
            self.obstacles[i] = PlanningObstacle(p, terms["sigma"], terms, o.body_id, o.geom_id, o.proxy_geom_id)
            self._speed[i] = float(p.speed)
        if changed:
            self._apply_requirements()
            self._apply_relax()

    def _resize_cylinder(self, o: PlanningObstacle, radius: float, height: float) -> None:
        """Give cylinder obstacle ``o`` (its real geom and its capsule proxy, in both models) radius
        and height [m]: sizes, centres, bounding radii and boxes, and its body's bounding-volume node."""
        r, hh = float(radius), 0.5 * float(height)
        if not (r > 0.0 and hh > 0.0):
            raise ValueError(f"obstacle {o.id}: cylinder radius and height must be > 0, got {radius}, {height}")
        for mm in (self.model, self._quick_model):
            for g, rbound, half_z in ((o.geom_id, math.hypot(r, hh), hh), (o.proxy_geom_id, r + hh, r + hh)):
                mm.geom_size[g, :2] = (r, hh)
                mm.geom_pos[g] = (0.0, 0.0, hh)
                mm.geom_rbound[g] = rbound
                mm.geom_aabb[g] = (0.0, 0.0, 0.0, r, r, half_z)
            # the body's one colliding geom is the proxy: its leaf box, in the body's inertial
            # frame (the broad phase places it there), is the proxy's box
            b = o.body_id
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, mm.body_iquat[b])
            R = R.reshape(3, 3)
            centre = R.T @ (np.array([0.0, 0.0, hh]) - mm.body_ipos[b])
            half = np.abs(R.T) @ np.array([r, r, r + hh])
            for node in range(int(mm.body_bvhadr[b]), int(mm.body_bvhadr[b] + mm.body_bvhnum[b])):
                if int(mm.bvh_nodeid[node]) == o.proxy_geom_id:
                    mm.bvh_aabb[node] = np.concatenate([centre, half])

    def set_obstacle_positions(self, positions: dict[int, np.ndarray]) -> None:
        """Fast path for prediction: move obstacles (by index) to support points [m], sigma unchanged."""
        self._changed()
        for i, pos in positions.items():
            self.model.body_pos[self.obstacles[i].body_id] = pos
            self._quick_model.body_pos[self.obstacles[i].body_id] = pos

    @property
    def obstacle_speeds(self) -> np.ndarray:
        """(n_obstacles,) estimated speed [m/s] of each obstacle."""
        return np.array([o.primitive.speed for o in self.obstacles])

    def relax(self, required_m: dict[int, float] | None) -> None:
        """Lower the requirement of obstacles (by index) to ``required_m`` (None: restore sigma).

        Used only for the escape motion out of an inflation zone the robot already is in (a
        stopped arm that a moving obstacle approached): the motion must not get closer than it is.
        The relaxation holds until the next ``relax``: an obstacle update during the escape that
        changes some sigma recomputes the requirements and lowers these again.
        """
        self._relaxed = dict(required_m) if required_m else None
        if not required_m:
            self._apply_requirements()
            return
        self._apply_relax()

    def _apply_relax(self) -> None:
        if not self._relaxed:
            return
        req = self._req.copy()
        for i, r in self._relaxed.items():
            o = self.obstacles[i]
            for g in {o.geom_id, o.proxy_geom_id}:
                req[g, :] = np.minimum(req[g, :], r)
                req[:, g] = np.minimum(req[:, g], r)
        self._req = req
        self._build_pair_table()

    # ------------------------------------------------------------------ state evaluation
    def _set_q(self, q: np.ndarray) -> None:
        self._qpos[:7] = q

    def _changed(self) -> None:
        """Something that certificates depend on changed: drop the log of certified segments."""
        log = getattr(self, "certified_log", None)
        if log:
            log.clear()

    def _build_pair_table(self) -> None:
        """(a, b) -> (requirement, real a or -1 when exact, real b, rate code, obstacle) per pair."""
        self._changed()
        table = {}
        role, real, code, req = self._role, self._real, self._code, self._req
        refine = self._refine
        part = [g for g in range(self.model.ngeom) if role[g] != -3]
        for a in part:
            for b in part:
                if role[a] != -1 and role[b] != -1:
                    continue
                ra, rb = int(role[a]), int(role[b])
                obstacle = ra if ra >= 0 else (rb if rb >= 0 else (-2 if -2 in (ra, rb) else -1))
                ref = bool(refine[a, b])
                table[(a, b)] = (float(req[a, b]), int(real[a]) if ref else -1, int(real[b]), int(code[a, b]), obstacle)
        self._pairs = table
        ng = self.model.ngeom
        self._pair_rows = [[table.get((a, b)) for b in range(ng)] for a in range(ng)]

    def evaluate(self, q: np.ndarray):
        """Collision pass at ``q`` with exact slacks (timed: adds to ``check_time_s``); see :meth:`_evaluate`.

        Serialised by a lock: OMPL's PRM calls back from two threads, and MuJoCo releases the
        interpreter lock inside ``mj_collision``, so the one MjData must be guarded."""
        with self._lock:
            t0 = _perf()
            r = self._evaluate(q, self.lookahead_m)
            self.check_time_s += _perf() - t0
        return r

    def certificate(self, q: np.ndarray, fail_fast: bool = False):
        """Collision pass at ``q`` for conservative advancement: like :meth:`evaluate`, but a proxy
        pair (see the module doc) farther than ``refine_below_m`` beyond its requirement keeps its
        proxy's slack, a lower bound of the exact one (exact below ``refine_below_m``): every
        certificate derived from it is valid, and the refinement it skips could only lengthen a step.

        ``fail_fast``: when an exactly computed pair already violates its requirement, the proxy
        pairs are not refined (the state is invalid whatever they give; their proxy slacks stay)."""
        with self._lock:
            t0 = _perf()
            r = self._evaluate(q, self.refine_below_m, fail_fast)
            self.check_time_s += _perf() - t0
        return r

    def quick_violation(self, q: np.ndarray) -> bool:
        """True iff ``q`` violates a requirement (joint limits not included): a collision pass of
        the model copy whose margins are the bare requirements, so only violating pairs are
        reported (proxy pairs refined). The yes/no answer of :meth:`is_valid` for a fraction of
        the cost, without a certificate."""
        with self._lock:
            t0 = _perf()
            m, d = self._quick_model, self._quick_data
            d.qpos[:7] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            self.n_checked += 1
            bad = False
            if d.ncon:
                con = d.contact
                table = self._pair_rows
                for (a, b), dist in zip(con.geom.tolist(), con.dist.tolist()):
                    req, ra, rb, c, o = table[a][b]
                    if dist - req < 0.0 and (ra < 0 or mujoco.mj_geomDistance(m, d, ra, rb, req, None) < req):
                        bad = True
                        break
            self.check_time_s += _perf() - t0
        return bad

    def _evaluate(self, q: np.ndarray, refine_below: float, fail_fast: bool = False):
        """Collision pass at ``q``: lists ``(slack, code, obstacle)`` of the reported pairs.

        ``slack`` = exact distance minus the pair's requirement [m] (negative: violation), for every
        pair within ``lookahead_m`` of its requirement (proxy pairs: exact below ``refine_below``,
        their proxy's smaller slack above; with ``fail_fast`` left unrefined when an exact pair is
        negative); ``None`` when no pair is that close. ``code`` indexes :meth:`LeverArms.rates`;
        ``obstacle`` is the obstacle index, -1 for self pairs, -2 for the floor. Several entries may
        belong to one pair.
        """
        m, d = self.model, self.data
        self._qpos[:7] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        self.n_checked += 1
        if not d.ncon:
            return None
        con = d.contact
        table = self._pair_rows
        slack, code, obstacle = [], [], []
        refine = None
        worst_exact = 0.0
        for (a, b), dist in zip(con.geom.tolist(), con.dist.tolist()):
            req, ra, rb, c, o = table[a][b]
            s = dist - req
            if ra >= 0:
                if s < refine_below:
                    # a proxy pair close enough to matter: refined to the real geoms' exact distance
                    # below (a proxy encloses its geom: its slack is a valid, smaller value otherwise)
                    if refine is None:
                        refine = []
                    refine.append((len(slack), ra, rb, req))
            elif s < worst_exact:
                worst_exact = s
            slack.append(s)
            code.append(c)
            obstacle.append(o)
        if refine is not None and not (fail_fast and worst_exact < 0.0):
            done = {}
            for k, ra, rb, req in refine:
                rk = (ra, rb)
                v = done.get(rk)
                if v is None:
                    v = done[rk] = mujoco.mj_geomDistance(m, d, ra, rb, req + refine_below, None) - req
                slack[k] = v
        return slack, code, obstacle

    def within_limits(self, q: np.ndarray, tol: float = LIMIT_TOL_RAD) -> bool:
        # plain floats: on seven numbers this is several times faster than numpy's comparisons
        for v, lo, hi in zip(q.tolist() if isinstance(q, np.ndarray) else q, self._lo_list, self._hi_list):
            if not (lo - tol <= v <= hi + tol):
                return False
        return True

    def slack(self, q: np.ndarray) -> float:
        """Smallest distance-minus-requirement over all pairs [m], capped at ``lookahead_m``."""
        r = self.evaluate(np.asarray(q, dtype=float))
        if r is None:
            return self.lookahead_m
        return float(min(self.lookahead_m, min(r[0])))

    def is_valid(self, q: np.ndarray) -> bool:
        """Joint limits, self-collision, floor and every inflated obstacle (slack >= 0).

        From :meth:`certificate` (what it leaves unrefined is positive either way)."""
        q = np.asarray(q, dtype=float)
        if not self.within_limits(q):
            return False
        r = self.certificate(q)
        return r is None or min(r[0]) >= 0.0

    def clearance(self, q: np.ndarray) -> float:
        """phi(q) = min_i (d_i - sigma_i) [m] over the obstacles only (capped at ``lookahead_m``); with a
        hysteresis set (``set_hysteresis``) or an escape's relaxation, against those lower requirements."""
        r = self.evaluate(np.asarray(q, dtype=float))
        if r is None:
            return self.lookahead_m
        slack, _, obstacle = r
        vals = [s for s, o in zip(slack, obstacle) if o >= 0]
        return float(min(self.lookahead_m, min(vals))) if vals else self.lookahead_m

    def violations(self, q: np.ndarray) -> list[tuple[str, float]]:
        """(what, slack [m]) for every violated requirement at ``q``: obstacle ids, "floor", "self", "limits"."""
        q = np.asarray(q, dtype=float)
        out: list[tuple[str, float]] = []
        if not self.within_limits(q):
            over = np.maximum(self.q_lower - q, q - self.q_upper).max()
            out.append(("limits", -float(over)))
        r = self.evaluate(q)
        if r is not None:
            worst: dict[str, float] = {}
            for s, o in zip(r[0], r[2]):
                if s < 0:
                    key = self.obstacles[o].id if o >= 0 else (FLOOR_ID if o == -2 else SELF_ID)
                    worst[key] = min(worst.get(key, 0.0), float(s))
            out.extend(sorted(worst.items(), key=lambda kv: kv[1]))
        return out

    def distances(self, q: np.ndarray, distmax: float = 0.5) -> dict[str, float]:
        """Exact distance [m] from the robot to each obstacle (by id) and, for the links that move,
        to the floor, at ``q``.

        Uses ``mj_geomDistance`` on every robot-obstacle pair (slow; for reports and tests).
        """
        with self._lock:
            return self._distances(np.asarray(q, dtype=float), distmax)

    def _distances(self, q, distmax):
        m, d = self.model, self.data
        self._set_q(q)
        mujoco.mj_kinematics(m, d)
        out = {}
        for o in self.obstacles:
            out[o.id] = min(mujoco.mj_geomDistance(m, d, g, o.geom_id, distmax, None) for g in self.robot_geoms)
        moving = [g for g in self.robot_geoms if self.levers.body_link[m.geom_bodyid[g]] > 0]   # the base stands on it
        out[FLOOR_ID] = min(mujoco.mj_geomDistance(m, d, g, self.floor_geom, distmax, None) for g in moving)
        return out

    def tcp_position(self, q: np.ndarray) -> np.ndarray:
        """Tool-centre-point position [m] in the base frame at ``q``."""
        with self._lock:
            self._set_q(np.asarray(q, dtype=float))
            mujoco.mj_kinematics(self.model, self.data)
            return self.data.site_xpos[self.tcp_site].copy()

    @property
    def sigmas(self) -> dict[str, float]:
        """sigma_i [m] by obstacle id."""
        return {o.id: o.sigma_m for o in self.obstacles}


def build_planning_scene(primitives: Sequence[Primitive], robot: RobotModel | SafetyMargins | None = None,
                         margins: SafetyMargins | None = None, **kwargs) -> PlanningScene:
    """The planning scene for ``primitives``: robot + obstacles inflated by sigma_i = f(g_i, lambda_i).

    ``robot`` defaults to :func:`load_robot`; ``margins`` to ``SafetyMargins()`` (d_safe at the
    floor). ``build_planning_scene(prims, margins)`` is accepted too.
    """
    if isinstance(robot, SafetyMargins) and margins is None:
        robot, margins = None, robot
    return PlanningScene(primitives, robot=robot, margins=margins, **kwargs)
