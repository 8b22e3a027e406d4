"""Building blocks for scene generators: camera visibility, object construction, clearance
checks of robot configurations against objects, goal sampling with a clearance guarantee.

Shared by the built-in scenarios (:mod:`robonav.world.scenarios`) and the scenario families
(:mod:`robonav.world.families`), so that every generated goal means the same thing: an IK
solution of the default grasp (within joint limits, no self or floor contact) that keeps at least
the required clearance from every object.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from robonav.robot.kinematics import Kinematics
from robonav.robot.model import RobotModel
from robonav.sensing.camera import CameraIntrinsics, T_base_optical
from robonav.world import workspace as ws
from robonav.world.scene import BoxObject, CylinderObject, MeshObject, Motion, Scene, SphereObject
from robonav.world.simulator import SimWorld

#: The paper's representative goal, first in a scene whenever it qualifies [m].
REPRESENTATIVE_GOAL = (0.36, 0.64, 0.10)


def in_camera_view(point, margin_px: float = 25.0) -> bool:
    """Does base-frame ``point`` (3,) [m] project into the fixed camera's image, ``margin_px`` inside its border?"""
    intr = CameraIntrinsics()
    T = np.linalg.inv(T_base_optical())
    p = T[:3, :3] @ np.asarray(point) + T[:3, 3]
    if p[2] <= 0.2:
        return False
    u, v = intr.fx * p[0] / p[2] + intr.cx, intr.fy * p[1] / p[2] + intr.cy
    return margin_px <= u <= intr.width - margin_px and margin_px <= v <= intr.height - margin_px


def _mesh_at_origin(spec: dict) -> MeshObject:
    return MeshObject(**spec, position=(0.0, 0.0, 0.0))


def spec_footprint_radius(spec: dict) -> float:
    """Radius [m] of the disc a spec dict's footprint fits in (box: half its diagonal; mesh: its
    farthest vertex from the support point)."""
    if spec["shape"] == "box":
        return 0.5 * math.hypot(spec["size"][0], spec["size"][1])
    if spec["shape"] == "mesh":
        return _mesh_at_origin(spec).footprint_radius
    return spec["radius"]


def spec_height(spec: dict) -> float:
    """Height [m] of a spec dict's object."""
    if spec["shape"] == "mesh":
        return _mesh_at_origin(spec).height
    return {"box": lambda s: s["size"][2], "cylinder": lambda s: s["height"], "sphere": lambda s: 2 * s["radius"]}[spec["shape"]](spec)


def make_object(spec: dict, xy, motion: Motion | None = None, z: float = 0.0):
    """A scene object from a spec dict (scene-file fields without ``position``) standing at ``xy`` (bottom at ``z``)."""
    pos = (round(float(xy[0]), 4), round(float(xy[1]), 4), float(z))
    kw = {k: v for k, v in spec.items()}
    kw["position"] = pos
    if motion is not None:
        kw["motion"] = motion
    cls = {"box": BoxObject, "cylinder": CylinderObject, "sphere": SphereObject, "mesh": MeshObject}[spec["shape"]]
    return cls(**kw)


class ClearanceChecker:
    """Collision and clearance checks of robot configurations against a set of objects."""

    def __init__(self, objects: list, name: str):
        self.world = SimWorld(Scene(format="robonav-scene/1", name=name, objects=objects))
        self.robot_geoms = set(self.world.robot_geoms)

    def clearance(self, q) -> float:
        """Min robot-object distance [m] (capped at the detection range); -1 on self/floor contact."""
        w = self.world
        w.data.qpos[w.qadr] = q
        mujoco.mj_kinematics(w.model, w.data)
        mujoco.mj_collision(w.model, w.data)
        for i in range(w.data.ncon):
            c = w.data.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if c.dist < 0 and g1 in self.robot_geoms and (g2 in self.robot_geoms or g2 == w.floor_geom):
                return -1.0
            if c.dist < 0 and g2 in self.robot_geoms and g1 == w.floor_geom:
                return -1.0
        return w.true_clearance()


def swept_copies(obj, step_m: float = 0.03) -> list:
    """Static copies of a moving object at positions along its whole path (for goal checks)."""
    m = obj.motion
    # evenly in time at the fastest piece's spacing (one piece: travel / step_m copies, as before legs)
    travel = (m.end_s - m.start_s) * max(float(np.linalg.norm(v)) for _, _, v in m.pieces())
    n = max(1, int(math.ceil(travel / step_m)))
    out = []
    for k in range(n + 1):
        t = m.start_s + (m.end_s - m.start_s) * k / n
        data = obj.model_dump(exclude={"motion"})
        data["id"] = f"{obj.id}@{k}"
        data["position"] = tuple(float(v) for v in obj.position_at(t))
        out.append(type(obj)(**data))
    return out


def sample_goals(rng: np.random.Generator, checker: ClearanceChecker, robot: RobotModel, n_goals: int,
                 clearance_m: float, label: str, start_q: np.ndarray | None = None, min_spacing_m: float = 0.05,
                 sample=None, representative: tuple | None = REPRESENTATIVE_GOAL) -> list[tuple[float, float, float]]:
    """``n_goals`` TCP goals (rounded to mm), each with an IK solution of the default grasp from
    ``start_q`` (default: home) that keeps ``clearance_m`` from every object of ``checker``; drawn
    by ``sample(rng)`` (default: the workspace's goal region), at least ``min_spacing_m`` apart; the
    representative goal first when it qualifies. RuntimeError naming ``label`` when the scene does not
    have that many."""
    kin = Kinematics(robot)
    start = robot.home if start_q is None else np.asarray(start_q, dtype=float)
    sample = sample or ws.sample_goal
    goals: list[tuple[float, float, float]] = []

    def feasible(goal) -> bool:
        res = kin.ik(np.asarray(goal), start=start, n_seeds=6, max_solutions=3, rng=rng)
        return any(checker.clearance(q) >= clearance_m for q in res.solutions)

    if n_goals > 0 and representative is not None and feasible(representative):
        goals.append(tuple(representative))
    attempts = 0
    while len(goals) < n_goals:
        attempts += 1
        if attempts > 50 * max(n_goals, 1):
            raise RuntimeError(f"{label}: found only {len(goals)} feasible goals")
        g = tuple(round(float(v), 3) for v in sample(rng))
        if any(math.dist(g, h) < min_spacing_m for h in goals):
            continue
        if feasible(g):
            goals.append(g)
    return goals
