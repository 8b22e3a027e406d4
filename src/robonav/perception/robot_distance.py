"""Distance between the robot's collision geometry at ``q`` and perceived obstacles.

The perceived primitives are put into a MuJoCo world of their own (the foundation's world builder
with the obstacles as scene objects) and ``mj_geomDistance`` gives the exact signed distance from
every robot collision primitive to every obstacle primitive. This is the report's
``min_obstacle_distance_m`` (what the paper's decision prompt calls ``min_obstacle_distance``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from robonav.world.scene import BoxObject, CylinderObject, Scene, SphereObject
from robonav.world.simulator import OBJECT_PREFIX, SimWorld

#: Distances beyond this are reported as this [m] (MuJoCo's ``distmax``).
DISTANCE_RANGE_M = 2.0


def _scene_object(i: int, shape: str, position, dims, yaw: float):
    pos = tuple(float(v) for v in position)
    if shape == "box":
        return BoxObject(id=f"p{i}", shape="box", position=pos, size=tuple(float(v) for v in dims), yaw=float(yaw))
    if shape == "cylinder":
        return CylinderObject(id=f"p{i}", shape="cylinder", position=pos, radius=float(dims[0]), height=float(dims[1]))
    return SphereObject(id=f"p{i}", shape="sphere", position=pos, radius=float(dims[0]))


def robot_obstacle_distances(q: np.ndarray, obstacles: list[tuple[str, np.ndarray, tuple, float]]) -> np.ndarray:
    """Signed distance [m] from the robot at ``q`` (7,) to each obstacle ``(shape, position, dims, yaw)``."""
    if not obstacles:
        return np.zeros(0)
    scene = Scene(format="robonav-scene/1", name="perceived",
                  objects=[_scene_object(i, *o) for i, o in enumerate(obstacles)])
    world = SimWorld(scene)
    world.reset(np.asarray(q, dtype=float))
    m, d = world.model, world.data
    out = np.full(len(obstacles), DISTANCE_RANGE_M)
    for i in range(len(obstacles)):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{OBJECT_PREFIX}p{i}")
        for rg in world.robot_geoms:
            out[i] = min(out[i], mujoco.mj_geomDistance(m, d, rg, g, DISTANCE_RANGE_M, None))
    return out
