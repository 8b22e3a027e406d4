"""The simulated world: the robot, the scene's objects (static, or mocap bodies following their
``motion``), the floor and the fixed RGB-D camera, in one MuJoCo model.

``build_world_xml`` writes the MJCF; :class:`SimWorld` owns model + data, moves the moving
obstacles with the execution clock, and measures true contacts and true clearance between the
robot's collision primitives and the real objects.

A ``mesh`` object is two things in the model: its own triangles as a visual geom named
``obj:<id>`` (rendered, seen by the camera, never colliding) and its convex pieces
(:mod:`robonav.world.convex`) as colliding geoms ``obj:<id>#<k>`` in ``PIECE_GROUP`` (not
rendered). ``SimWorld.object_geom`` maps an object to the geom the camera sees,
``SimWorld.object_collision_geoms`` to the geoms contacts and clearances are measured on (for a
primitive both are its one geom).

True clearance is exact and cheap: object geoms carry ``margin = gap = CLEARANCE_RANGE_M``, so
MuJoCo's collision pass reports every robot-object pair closer than that range with its signed
distance, while only penetrating pairs (distance < 0) enter the contact solver.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from robonav.robot.model import ARM_JOINTS, MODEL_PATH, ROBOT_BODIES, robot_collision_geoms, robot_xml_root
from robonav.sensing.camera import mjcf_camera_element
from robonav.world.convex import convex_pieces
from robonav.world.scene import BoxObject, CylinderObject, MeshObject, Scene, SphereObject

#: Robot-object pairs closer than this are reported with their distance [m].
CLEARANCE_RANGE_M = 0.10
OBJECT_PREFIX = "obj:"
#: Geom group of mesh objects' convex pieces (not rendered by the camera or the default viewer).
PIECE_GROUP = 4

_LABEL_COLOURS = {
    "box": (0.72, 0.55, 0.35), "cardboard box": (0.72, 0.55, 0.35), "book": (0.20, 0.35, 0.65),
    "cup": (0.85, 0.85, 0.80), "mug": (0.80, 0.25, 0.20), "bottle": (0.25, 0.60, 0.35),
    "can": (0.70, 0.70, 0.75), "ball": (0.90, 0.50, 0.10), "jar": (0.60, 0.45, 0.70),
}


def object_colour(label: str, index: int) -> tuple[float, float, float]:
    for key, rgb in _LABEL_COLOURS.items():
        if key in label.lower():
            return rgb
    hue = (index * 0.61803) % 1.0
    return tuple(0.35 + 0.5 * abs(math.sin(math.pi * (hue + k / 3))) for k in range(3))


def object_geom(obj) -> tuple[str, tuple[float, ...], float]:
    """MuJoCo geom of one primitive object: type, size (MJCF's numbers: box half sizes, cylinder
    radius and half height, sphere radius) and the height of its centre above the support point [m]."""
    if isinstance(obj, BoxObject):
        sx, sy, sz = obj.size
        return "box", (sx / 2, sy / 2, sz / 2), sz / 2
    if isinstance(obj, CylinderObject):
        return "cylinder", (obj.radius, obj.height / 2), obj.height / 2
    if isinstance(obj, SphereObject):
        return "sphere", (obj.radius,), obj.radius
    raise TypeError(f"unknown object type {type(obj).__name__}")


def object_geom_attrs(obj) -> dict[str, str]:
    """MJCF geom attributes (type, size, pos relative to the support point) for one object."""
    gtype, size, z = object_geom(obj)
    return {"type": gtype, "size": " ".join(f"{v}" for v in size), "pos": f"0 0 {z}"}


def body_quat_for_yaw(yaw: float) -> str:
    return f"{math.cos(yaw / 2)} 0 0 {math.sin(yaw / 2)}"


def _numbers(a: np.ndarray, fmt: str) -> str:
    return " ".join(fmt % v for v in np.asarray(a).ravel())


def mesh_object_parts(obj: MeshObject) -> tuple[tuple[np.ndarray, np.ndarray], list[np.ndarray]]:
    """((vertices (N, 3), faces (M, 3)) of the visual mesh, [vertices (K, 3) of each convex piece]),
    in the object's support frame (origin at ``position``, base-frame axes) [m]."""
    place, mesh = obj.placement, obj.mesh
    return (place.local_vertices, mesh.faces), [place.apply(p) for p in convex_pieces(mesh)]


def _add_mesh_object(root, body, obj: MeshObject, rgba: str, collide: dict) -> None:
    asset = root.find("asset")
    if asset is None:
        asset = ET.Element("asset")
        root.insert(0, asset)
    (verts, faces), pieces = mesh_object_parts(obj)
    name = OBJECT_PREFIX + obj.id
    ET.SubElement(asset, "mesh", {"name": name, "vertex": _numbers(verts, "%.6g"), "face": _numbers(faces, "%d")})
    ET.SubElement(body, "geom", {"name": name, "type": "mesh", "mesh": name, "rgba": rgba, "group": "0",
                                 "contype": "0", "conaffinity": "0", "mass": "0"})
    for k, p in enumerate(pieces):
        pname = f"{name}#{k}"
        ET.SubElement(asset, "mesh", {"name": pname, "vertex": _numbers(p, "%.6g")})
        ET.SubElement(body, "geom", {"name": pname, "type": "mesh", "mesh": pname, "rgba": "0.5 0.5 0.5 0.3",
                                     "group": str(PIECE_GROUP), "mass": "0", **collide})


def build_world_xml(scene: Scene | None, robot_xml_path=MODEL_PATH, with_camera: bool = True,
                    object_margin: float = CLEARANCE_RANGE_M) -> str:
    """MJCF text of robot + floor + camera + the scene's objects (true geometry)."""
    root = robot_xml_root(robot_xml_path)  # with the visual meshes: the camera renders them
    root.set("model", f"robonav_world_{scene.name}" if scene else "robonav_world")
    worldbody = root.find("worldbody")
    if with_camera:
        worldbody.insert(0, ET.fromstring(mjcf_camera_element()))
    collide = {"contype": "2", "conaffinity": "1", "margin": str(object_margin), "gap": str(object_margin)}
    for i, obj in enumerate(scene.objects if scene else []):
        yaw = obj.yaw if isinstance(obj, BoxObject) else 0.0
        body = ET.SubElement(worldbody, "body", {
            "name": OBJECT_PREFIX + obj.id,
            "pos": " ".join(str(v) for v in obj.position),
            "quat": body_quat_for_yaw(yaw),
        })
        if obj.moving:
            body.set("mocap", "true")
        r, g, b = object_colour(obj.label, i)
        if isinstance(obj, MeshObject):
            _add_mesh_object(root, body, obj, f"{r} {g} {b} 1", collide)
            continue
        attrs = object_geom_attrs(obj)
        attrs.update({"name": OBJECT_PREFIX + obj.id, "rgba": f"{r} {g} {b} 1", "group": "0", **collide})
        ET.SubElement(body, "geom", attrs)
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class Contact:
    robot_geom: str
    object_id: str
    distance_m: float


class SimWorld:
    """Robot + true objects in MuJoCo. ``t_exec`` is the execution clock that drives ``motion``."""

    def __init__(self, scene: Scene | None, robot_xml_path=MODEL_PATH):
        self.scene = scene
        self.model = mujoco.MjModel.from_xml_string(build_world_xml(scene, robot_xml_path))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in ARM_JOINTS])
        self.dofadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in ARM_JOINTS])
        self.robot_geoms = robot_collision_geoms(m)
        self._robot_geom_set = set(self.robot_geoms)
        self.robot_body_ids = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ROBOT_BODIES}
        self.floor_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.object_geom: dict[str, int] = {}
        self.object_collision_geoms: dict[str, list[int]] = {}
        self.object_mocap: dict[str, int] = {}
        for obj in (scene.objects if scene else []):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_PREFIX + obj.id)
            self.object_geom[obj.id] = gid
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_PREFIX + obj.id)
            self.object_collision_geoms[obj.id] = [g for g in range(m.ngeom) if m.geom_bodyid[g] == bid
                                                   and (m.geom_contype[g] or m.geom_conaffinity[g])]
            if obj.moving:
                self.object_mocap[obj.id] = int(m.body_mocapid[bid])
        self._geom_to_object = {g: oid for oid, gs in self.object_collision_geoms.items() for g in gs}
        self.t_exec = 0.0

    # --------------------------------------------------------------------- state
    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.qadr].copy()

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel[self.dofadr].copy()

    def reset(self, q) -> None:
        """Put the arm at rest at ``q`` (7,) [rad] with the servos holding it; clock to 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qadr] = q
        self.data.ctrl[:7] = q
        self.data.ctrl[7:14] = 0.0
        self.t_exec = 0.0
        self.move_obstacles(0.0)
        mujoco.mj_forward(self.model, self.data)

    def move_obstacles(self, t_exec: float) -> None:
        """Place every moving obstacle where its ``motion`` puts it at ``t_exec`` [s]."""
        for obj in self.scene.moving_objects if self.scene else []:
            self.data.mocap_pos[self.object_mocap[obj.id]] = obj.position_at(t_exec)

    def object_position(self, object_id: str) -> np.ndarray:
        """Current support point [m] of an object (moving ones included)."""
        if object_id in self.object_mocap:
            return self.data.mocap_pos[self.object_mocap[object_id]].copy()
        obj = next(o for o in self.scene.objects if o.id == object_id)
        return np.array(obj.position, dtype=float)

    def step(self, q_ref, qd_ref) -> None:
        """One physics step (``model.opt.timestep``) tracking joint target ``q_ref`` / ``qd_ref``."""
        self.data.ctrl[:7] = q_ref
        self.data.ctrl[7:14] = qd_ref
        mujoco.mj_step(self.model, self.data)
        self.t_exec += self.model.opt.timestep
        self.move_obstacles(self.t_exec)

    # --------------------------------------------------------------- measurement
    def robot_object_contacts(self) -> list[Contact]:
        """Robot-object pairs within ``CLEARANCE_RANGE_M`` (those of the last collision pass and
        those whose bounding spheres are that near), one per geom pair (a mesh object: one per
        convex piece), with the exact signed distance (``mj_geomDistance``): the contact points of
        MuJoCo's box-box collider can overestimate the distance of near-parallel faces, and it
        reports no margin contact for some pairs of turned boxes (the 2F-85's fitted boxes), so the
        pass alone can miss a pair."""
        d, m = self.data, self.model
        pairs: dict[tuple[int, int], None] = {}
        if self.object_geom:
            rg, og = np.array(self.robot_geoms), np.array(list(self._geom_to_object))
            gap = (np.linalg.norm(d.geom_xpos[rg][:, None] - d.geom_xpos[og][None], axis=2)
                   - m.geom_rbound[rg][:, None] - m.geom_rbound[og][None])
            for i, j in zip(*np.nonzero(gap < CLEARANCE_RANGE_M)):
                pairs[(int(rg[i]), int(og[j]))] = None
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if g1 in self._robot_geom_set and g2 in self._geom_to_object:
                pairs[(g1, g2)] = None
            elif g2 in self._robot_geom_set and g1 in self._geom_to_object:
                pairs[(g2, g1)] = None
        fromto = np.zeros(6)
        out = []
        for rg, og in pairs:
            dist = mujoco.mj_geomDistance(m, d, rg, og, CLEARANCE_RANGE_M, fromto)
            out.append(Contact(m.geom(rg).name, self._geom_to_object[og], float(dist)))
        return out

    def floor_contacts(self) -> list[Contact]:
        out = []
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if self.floor_geom in (g1, g2) and (g1 in self._robot_geom_set or g2 in self._robot_geom_set):
                if c.dist < 0:
                    rg = g2 if g1 == self.floor_geom else g1
                    out.append(Contact(self.model.geom(rg).name, "floor", float(c.dist)))
        return out

    def true_clearance(self) -> float:
        """Smallest robot-to-true-object distance [m] now (``CLEARANCE_RANGE_M`` if none nearer).

        Measured from the robot's collision model, which encloses Kinova's and Robotiq's meshes
        (tests/robot/test_mesh_enclosure.py): a lower bound of the real arm's clearance."""
        contacts = self.robot_object_contacts()
        return min([c.distance_m for c in contacts], default=CLEARANCE_RANGE_M)

    def in_collision(self) -> bool:
        """Any robot-object penetration or robot-floor contact now."""
        return any(c.distance_m < 0 for c in self.robot_object_contacts()) or bool(self.floor_contacts())

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)
