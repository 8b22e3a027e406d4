"""Distance between the robot's collision geometry at ``q`` and perceived obstacles.

``mj_geomDistance`` gives the exact signed distance from every robot collision primitive to an
obstacle primitive. The obstacles are placed, one at a time, into a probe world built once per
process (the foundation's world builder with one slot object per primitive shape: box, cylinder,
sphere): the slot's body pose, geom size, offset and bounding volumes are set as the world builder
would set them for that obstacle, so the distances are those of a world built with the obstacles
in it (``tests/perception/test_robot_distance.py`` compares the two), without compiling a model
per frame (about 25 ms). This is the report's ``min_obstacle_distance_m`` (what the paper's
decision prompt calls ``min_obstacle_distance``). Each thread has its own probe (the GUI perceives
in several threads at once; a probe's model is changed by every query).
"""

from __future__ import annotations

import math
import threading

import mujoco
import numpy as np

from robonav.world.scene import BoxObject, CylinderObject, Scene, SphereObject
from robonav.world.simulator import OBJECT_PREFIX, SimWorld

#: Distances beyond this are reported as this [m] (MuJoCo's ``distmax``).
DISTANCE_RANGE_M = 2.0
#: Where the probe's slot objects wait between queries [m] (far from the robot).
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
    """The robot plus one slot object per shape, each moved and resized to the obstacle asked."""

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

    def _place(self, shape: str, position, dims, yaw: float) -> int:
        """Set the slot of ``shape`` to the obstacle (as ``simulator.build_world_xml`` places an
        object: body at the support point turned by ``yaw``, geom centred above it); its geom id."""
        m = self.world.model
        b, g = self.slot[shape]
        d = [float(v) for v in dims]
        if shape == "box":
            half = (d[0] / 2, d[1] / 2, d[2] / 2)
            size, z, rbound, aabb = half, half[2], math.sqrt(sum(h * h for h in half)), half
        elif shape == "cylinder":
            r, hh = d[0], d[1] / 2
            size, z, rbound, aabb = (r, hh, 0.0), hh, math.hypot(r, hh), (r, r, hh)
        else:
            r = d[0]
            size, z, rbound, aabb = (r, 0.0, 0.0), r, r, (r, r, r)
        yaw = float(yaw) if shape == "box" else 0.0
        quat = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        m.body_pos[b] = [float(v) for v in position]
        m.body_quat[b] = quat / np.linalg.norm(quat)
        m.geom_size[g] = size
        m.geom_pos[g] = (0.0, 0.0, z)
        m.geom_rbound[g] = rbound
        m.geom_aabb[g] = (0.0, 0.0, 0.0, *aabb)
        return g

    def distances(self, q: np.ndarray, obstacles) -> np.ndarray:
        w = self.world
        m, d = w.model, w.data
        w.reset(np.asarray(q, dtype=float))
        out = np.full(len(obstacles), DISTANCE_RANGE_M)
        try:
            for i, (shape, position, dims, yaw) in enumerate(obstacles):
                g = self._place(shape, position, dims, yaw)
                mujoco.mj_kinematics(m, d)
                for rg in w.robot_geoms:
                    out[i] = min(out[i], mujoco.mj_geomDistance(m, d, rg, g, DISTANCE_RANGE_M, None))
                self._place(shape, _PARKED, (0.1, 0.1, 0.1), 0.0)
        finally:
            mujoco.mj_kinematics(m, d)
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
