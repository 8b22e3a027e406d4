"""Distance between the robot's collision geometry at ``q`` and perceived obstacles.

``mj_geomDistance`` gives the exact signed distance from every robot collision primitive to an
obstacle primitive. The obstacles are placed, one at a time, into a probe world built once per
thread (the foundation's world builder with one slot object per primitive shape: box, cylinder,
sphere): the slot's body pose, geom size and offset are set by the world builder's own rule
(``simulator.object_geom``), its bounding volumes as the compiler would set them, so the
distances are those of a world built with the obstacles in it
(``tests/perception/test_robot_distance.py`` compares the two), without compiling a model per
frame (about 25 ms). This is the report's ``min_obstacle_distance_m`` (what the paper's decision
prompt calls ``min_obstacle_distance``). Each thread has its own probe (the GUI perceives in
several threads at once; a probe's model is changed by every query).
"""

from __future__ import annotations

import math
import threading

import mujoco
import numpy as np

from robonav.world.scene import BoxObject, CylinderObject, Scene, SphereObject
from robonav.world.simulator import OBJECT_PREFIX, SimWorld, object_geom

#: Distances beyond this are reported as this [m] (MuJoCo's ``distmax``).
DISTANCE_RANGE_M = 2.0
#: Where the probe's slot objects stand when it is built [m] (far from the robot).
_PARKED = (8.0, 8.0, 0.0)


def scene_object(i: int, shape: str, position, dims, yaw: float):
    """The scene object ``p{i}`` of a perceived primitive ``(shape, position, dims, yaw)``."""
    pos = tuple(float(v) for v in position)
    if shape == "box":
        return BoxObject(id=f"p{i}", shape="box", position=pos, size=tuple(float(v) for v in dims), yaw=float(yaw))
    if shape == "cylinder":
        return CylinderObject(id=f"p{i}", shape="cylinder", position=pos, radius=float(dims[0]), height=float(dims[1]))
    return SphereObject(id=f"p{i}", shape="sphere", position=pos, radius=float(dims[0]))


class _Probe:
    """The robot plus one slot object per shape, each moved and resized to the obstacle asked
    (a query measures only the slot it just placed: where the others stand does not matter)."""

    def __init__(self):
        slots = [scene_object(0, "box", _PARKED, (0.1, 0.1, 0.1), 0.0),
                 scene_object(1, "cylinder", _PARKED, (0.1, 0.1), 0.0),
                 scene_object(2, "sphere", _PARKED, (0.1,), 0.0)]
        self.world = SimWorld(Scene(format="robonav-scene/1", name="perceived", objects=slots))
        m = self.world.model
        self.slot = {}
        for o in slots:
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{OBJECT_PREFIX}{o.id}")
            self.slot[o.shape] = (int(m.geom_bodyid[g]), g)

    def _place(self, i: int, shape: str, position, dims, yaw: float) -> int:
        """Set the slot of ``shape`` to obstacle ``i`` as the world builder places an object
        (``simulator.object_geom``: body at the support point turned by ``yaw``, geom above it),
        with the bounding volumes the compiler would give it; its geom id."""
        m = self.world.model
        obj = scene_object(i, shape, position, dims, yaw)
        b, g = self.slot[obj.shape]
        _, size, z = object_geom(obj)
        if obj.shape == "box":
            rbound, aabb = math.sqrt(sum(h * h for h in size)), size
        elif obj.shape == "cylinder":
            rbound, aabb = math.hypot(*size), (size[0], size[0], size[1])
        else:
            rbound, aabb = size[0], size * 3
        yaw = obj.yaw if obj.shape == "box" else 0.0
        quat = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        m.body_pos[b] = obj.position
        m.body_quat[b] = quat / np.linalg.norm(quat)
        m.geom_size[g] = tuple(size) + (0.0,) * (3 - len(size))
        m.geom_pos[g] = (0.0, 0.0, z)
        m.geom_rbound[g] = rbound
        m.geom_aabb[g] = (0.0, 0.0, 0.0, *aabb)
        return g

    def distances(self, q: np.ndarray, obstacles) -> np.ndarray:
        w = self.world
        m, d = w.model, w.data
        w.reset(np.asarray(q, dtype=float))
        out = np.full(len(obstacles), DISTANCE_RANGE_M)
        for i, obstacle in enumerate(obstacles):
            g = self._place(i, *obstacle)
            mujoco.mj_kinematics(m, d)
            for rg in w.robot_geoms:
                out[i] = min(out[i], mujoco.mj_geomDistance(m, d, rg, g, DISTANCE_RANGE_M, None))
        return out


#: Per thread: its probe (created on first use).
_PROBES = threading.local()


def robot_obstacle_distances(q: np.ndarray, obstacles: list[tuple[str, np.ndarray, tuple, float]]) -> np.ndarray:
    """Signed distance [m] from the robot at ``q`` (7,) to each obstacle ``(shape, position, dims, yaw)``."""
    if not obstacles:
        return np.zeros(0)
    probe = getattr(_PROBES, "probe", None)
    if probe is None:
        probe = _PROBES.probe = _Probe()
    return probe.distances(q, obstacles)
