"""Shared constructions for the planning tests (plain functions, no fixtures magic)."""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np

from robonav.robot.kinematics import Kinematics
from robonav.robot.model import load_robot
from robonav.world.primitives import Primitive
from robonav.world.scene import BoxObject, CylinderObject, Scene, SphereObject
from robonav.world.simulator import SimWorld


def box(pid: str, centre, size, yaw: float = 0.0) -> Primitive:
    """A box primitive from its centre [m] and full size [m]."""
    c = np.asarray(centre, dtype=float)
    return Primitive(id=pid, label="box", shape="box", position=np.array([c[0], c[1], c[2] - size[2] / 2]),
                     dims=tuple(float(v) for v in size), yaw=yaw)


def wall_primitives() -> list[Primitive]:
    """A 1 cm thick wall, 0.6 m wide and 0.15 m high, across x = 0.5 m."""
    return [Primitive(id="wall", label="wall", shape="box", position=np.array([0.5, 0.0, 0.0]), dims=(0.01, 0.6, 0.15))]


def window_primitives(X: float = 0.45, T: float = 0.02, zlo: float = 0.3, zhi: float = 0.7, yw: float = 0.16):
    """A wall across x = X with a window y in [-yw, yw], z in [zlo, zhi] (the narrow passage)."""
    return [
        box("left", (X, 0.5 * (yw + 0.9), 0.6), (T, 0.9 - yw, 1.2)),
        box("right", (X, -0.5 * (yw + 0.9), 0.6), (T, 0.9 - yw, 1.2)),
        box("bottom", (X, 0, zlo / 2), (T, 2 * yw, zlo)),
        box("top", (X, 0, 0.5 * (zhi + 1.2)), (T, 2 * yw, 1.2 - zhi)),
    ]


def scene_of(prims: list[Primitive], name: str = "test") -> Scene:
    """A scene file whose objects are exactly ``prims`` (for an independent SimWorld)."""
    objs = []
    for p in prims:
        common = dict(id=p.id, label=p.label, position=tuple(float(v) for v in p.position))
        if p.shape == "box":
            objs.append(BoxObject(shape="box", size=tuple(p.dims), yaw=float(p.yaw), **common))
        elif p.shape == "cylinder":
            objs.append(CylinderObject(shape="cylinder", radius=p.dims[0], height=p.dims[1], **common))
        else:
            objs.append(SphereObject(shape="sphere", radius=p.dims[0], **common))
    return Scene(format="robonav-scene/1", name=name, objects=objs)


class IndependentClearance:
    """Exact robot-object and robot-floor distances computed by the test itself, in a SimWorld
    built from the scene (the lead's model, not the planning model): ``mj_geomDistance`` on every
    robot collision geom against every object geom."""

    def __init__(self, scene: Scene):
        self.world = SimWorld(scene)
        self.m, self.d = self.world.model, self.world.data

    def at(self, q) -> dict[str, float]:
        w = self.world
        self.d.qpos[w.qadr] = q
        mujoco.mj_kinematics(self.m, self.d)
        out = {oid: min(mujoco.mj_geomDistance(self.m, self.d, g, og, 1.0, None) for g in w.robot_geoms)
               for oid, og in w.object_geom.items()}
        base = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "base_link")
        moving = [g for g in w.robot_geoms if self.m.geom_bodyid[g] != base]    # the base stands on the floor
        out["floor"] = min(mujoco.mj_geomDistance(self.m, self.d, g, w.floor_geom, 1.0, None) for g in moving)
        return out


def dense(path, max_step_rad: float = 0.002) -> np.ndarray:
    """The piecewise-linear path resampled so no joint moves more than ``max_step_rad`` per sample."""
    out = [np.asarray(path[0], dtype=float)]
    for a, b in zip(path[:-1], path[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / max_step_rad)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * k / n)
    return np.asarray(out)


@lru_cache(maxsize=1)
def robot():
    return load_robot()


@lru_cache(maxsize=1)
def kinematics():
    return Kinematics(robot())


def goal_configs(scene, position, start=None, n_seeds: int = 8, max_solutions: int = 6):
    """Valid IK solutions for a TCP position (default grasp orientation)."""
    r = robot()
    res = kinematics().ik(np.asarray(position, dtype=float), start=r.home if start is None else start,
                          n_seeds=n_seeds, max_solutions=max_solutions, rng=np.random.default_rng(0))
    return [q for q in res.solutions if scene.is_valid(q)]
