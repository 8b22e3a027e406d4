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


#: Points tested against all bounding spheres at once in ``near`` (memory: chunk x geoms x 3 floats).
_CHUNK = 20000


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
        self._centres = np.array([g[1] for g in self._geoms]).reshape(-1, 3)
        self._radii = np.array([g[4] for g in self._geoms])

    @property
    def centres(self) -> np.ndarray:
        """(G, 3) geom centres [m]."""
        return self._centres.copy()

    @property
    def radii(self) -> np.ndarray:
        """(G,) bounding-sphere radius of each geom [m]."""
        return self._radii.copy()

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] from each point (N, 3) to the robot (<= 0 inside)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        best = np.full(len(points), np.inf)
        for gtype, pos, R, size, _ in self._geoms:
            best = np.minimum(best, _geom_sdf(gtype, (points - pos) @ R, size))
        return best

    def near(self, points: np.ndarray, within_m: float) -> np.ndarray:
        """(N,) bool: the points within ``within_m`` of the robot. Only points inside some geom's
        bounding sphere grown by ``within_m`` are candidates (all geoms' spheres tested at once);
        each candidate's exact distance is then taken to the geoms whose sphere holds it."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.zeros(len(points), bool)
        if not len(points) or not len(self._geoms):
            return out
        lo, hi = self.aabb(within_m)
        box = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
        if not len(box):
            return out
        r2 = (self._radii + within_m) ** 2
        for c0 in range(0, len(box), _CHUNK):
            sel = box[c0:c0 + _CHUNK]
            pb = points[sel]
            hit = np.zeros(len(sel), bool)
            in_sphere = ((pb[:, None, :] - self._centres[None, :, :]) ** 2).sum(axis=2) <= r2      # (M, G)
            for k in np.flatnonzero(in_sphere.any(axis=0)):
                gtype, pos, R, size, _ = self._geoms[k]
                cand = np.flatnonzero(in_sphere[:, k] & ~hit)
                if len(cand):
                    hit[cand[_geom_sdf(gtype, (pb[cand] - pos) @ R, size) <= within_m]] = True
            out[sel] = hit
        return out

    def cells_near(self, lo, resolution_m: float, shape, within_m: float) -> np.ndarray:
        """Grid-shaped bool (``shape``): the cells of a grid (cell ``(i, j, k)`` centred at
        ``lo + ((i, j, k) + 0.5) * resolution_m`` [m]) whose centre lies within ``within_m`` of the
        robot (``cells_sdf(...) <= within_m``)."""
        return self.cells_sdf(lo, resolution_m, shape, within_m) <= within_m

    def cells_sdf(self, lo, resolution_m: float, shape, within_m: float) -> np.ndarray:
        """Grid-shaped float (``shape``, cells as ``cells_near``): the signed distance [m] from each
        cell centre to the robot where it is at most ``within_m`` (equal to ``sdf`` of the centre),
        and some value above ``within_m`` elsewhere (inf where no geom's cube reaches). Each geom
        is evaluated only on the cells of its bounding sphere's cube grown by ``within_m``: a geom
        farther than that from a cell is farther than ``within_m``."""
        lo = np.asarray(lo, dtype=float)
        dims = np.asarray(shape, dtype=int)
        best = np.full(tuple(dims), np.inf)
        for gtype, pos, R, size, rb in self._geoms:
            r = rb + within_m
            i0 = np.clip(np.floor((pos - r - lo) / resolution_m - 0.5).astype(int), 0, dims)   # one cell of slack
            i1 = np.clip(np.ceil((pos + r - lo) / resolution_m + 0.5).astype(int), 0, dims)
            if np.any(i1 <= i0):
                continue
            axes = [lo[a] + (np.arange(i0[a], i1[a]) + 0.5) * resolution_m for a in range(3)]
            local = (np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3) - pos) @ R
            sub = best[i0[0]:i1[0], i0[1]:i1[1], i0[2]:i1[2]]
            np.minimum(sub, _geom_sdf(gtype, local, size).reshape(sub.shape), out=sub)
        return best

    def may_reach(self, centre, radius_m: float) -> bool:
        """Could a ball of ``radius_m`` [m] at ``centre`` (3,) touch the robot (any geom's bounding
        sphere within reach)? False means every point of the ball is clear of the robot."""
        d2 = np.sum((self._centres - np.asarray(centre, dtype=float)) ** 2, axis=1)
        return bool(np.any(d2 <= (self._radii + radius_m) ** 2))

    def aabb(self, pad_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) (3,) [m] of the geoms' bounding spheres grown by ``pad_m``."""
        c, r = self._centres, self._radii[:, None] + pad_m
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
