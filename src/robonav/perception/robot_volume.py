"""The space the robot's own body fills at a joint state: exact signed distances to its collision
geometry, in numpy (no MuJoCo collision pass), for many query points at once.

``RobotVolume(robot, q)`` poses the robot's collision primitives (capsules, cylinders, boxes,
spheres of ``robot.collision_geom_ids``) at ``q`` (7,) [rad] with ``mj_kinematics``;
``.sdf(points)`` is the distance [m] from base-frame points (N, 3) to the nearest of them (<= 0
inside); ``.near(points, within_m)`` selects points within a distance using each geom's bounding
sphere first. The collision geometry encloses the real arm (see the README's robot model), so
"inside the robot" here is conservative for obstacles: nothing else can be there.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robonav.robot.model import RobotModel, load_robot
from robonav.world.primitives import box_sdf, cylinder_sdf


class RobotVolume:
    """The robot's collision geometry posed at ``q``."""

    def __init__(self, robot: RobotModel | None, q: np.ndarray):
        self.robot = robot or load_robot()
        m = self.robot.model
        d = mujoco.MjData(m)
        d.qpos[:7] = np.asarray(q, dtype=float)
        mujoco.mj_kinematics(m, d)
        self.q = np.asarray(q, dtype=float).copy()
        self._geoms = []
        for g in self.robot.collision_geom_ids:
            self._geoms.append((int(m.geom_type[g]), d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3).copy(),
                                m.geom_size[g].copy(), float(m.geom_rbound[g])))

    @property
    def centres(self) -> np.ndarray:
        """(G, 3) geom centres [m]."""
        return np.array([g[1] for g in self._geoms])

    @property
    def radii(self) -> np.ndarray:
        """(G,) bounding-sphere radius of each geom [m]."""
        return np.array([g[4] for g in self._geoms])

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] from each point (N, 3) to the robot (<= 0 inside)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        best = np.full(len(points), np.inf)
        for gtype, pos, R, size, _ in self._geoms:
            best = np.minimum(best, _geom_sdf(gtype, (points - pos) @ R, size))
        return best

    def near(self, points: np.ndarray, within_m: float) -> np.ndarray:
        """(N,) bool: the points within ``within_m`` of the robot (bounding spheres first, then exact)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.zeros(len(points), bool)
        for gtype, pos, R, size, rb in self._geoms:
            cand = np.flatnonzero(np.sum((points - pos) ** 2, axis=1) <= (rb + within_m) ** 2)
            if len(cand):
                out[cand[_geom_sdf(gtype, (points[cand] - pos) @ R, size) <= within_m]] = True
        return out

    def aabb(self, pad_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) (3,) [m] of the geoms' bounding spheres grown by ``pad_m``."""
        c, r = self.centres, self.radii[:, None] + pad_m
        return (c - r).min(axis=0), (c + r).max(axis=0)


def _geom_sdf(gtype: int, local: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Signed distance of points in a geom's frame (N, 3) to the geom (MuJoCo sizes)."""
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(local[:, 2], -size[1], size[1])
        return np.sqrt(local[:, 0] ** 2 + local[:, 1] ** 2 + (local[:, 2] - z) ** 2) - size[0]
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return cylinder_sdf(np.hypot(local[:, 0], local[:, 1]), local[:, 2], size[0], size[1])
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        return box_sdf(local, size[:3])
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(local, axis=1) - size[0]
    raise ValueError(f"robot collision geom type {gtype} is not supported")
