"""Moving-obstacle trackers used during execution, and the true clearance measured in the simulator.

    make_tracker(kind, world, primitives, ...)   "perception" (default) or "oracle" (ablation)

The default tracker is :class:`robonav.execution.perception_tracker.PerceptionTracker` (the fixed
camera, a Kalman filter per moving object). :class:`OracleObstacleTracker` is the named ablation
``--tracker oracle``: at its rate (10 Hz by default) it reads the true pose and velocity of every
moving object from the simulator and moves the perceived primitive it is associated with by the
true displacement, keeping perception's shape and pose error. A moving object perception did not
report is added from the oracle. Static obstacles stay as perceived. Both report their moving
primitives the same way (centre of the predicted sweep over the horizon, ``track_std_m``; the
oracle's is 0), so the ablation changes the source of the estimates only.

:class:`TrueClearance` measures the robot against the *real* objects, exactly: bounding-sphere
pre-filter, then ``mj_geomDistance`` (GJK) on every robot/object geom pair in range. (The world's
contact list alone under-reports box-box and cylinder pairs at a distance, see
:mod:`robonav.planning.scene`.)
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from robonav.errors import InputError
from robonav.execution.perception_tracker import PerceptionTracker, TrackerState
from robonav.world.primitives import Primitive, primitive_from_object

#: tracker kinds (``--tracker``): the first is the default
TRACKERS = ("perception", "oracle")

#: A perceived primitive within this distance [m] of a moving object (centroids) is that object.
MATCH_RADIUS_M = 0.15
#: Id prefix of every primitive a tracker adds (the oracle's moving objects perception missed, the
#: perception tracker's reserved slots): the tracker's own, not perception's.
TRACK_ID_PREFIX = "track:"


class OracleObstacleTracker:
    """Updates the moving obstacles of a primitive list from the simulator's ground truth."""

    kind = "oracle"

    def __init__(self, world, primitives: list[Primitive], rate_hz: float = 10.0, match_radius_m: float = MATCH_RADIUS_M,
                 horizon_s: float = 1.0):
        self.world = world
        self.rate_hz = float(rate_hz)
        self.horizon_s = float(horizon_s)
        self.links: dict[str, tuple[str, np.ndarray]] = {}   # primitive id -> (object id, offset [m])
        self.added: list[str] = []
        scene = world.scene
        moving = list(scene.moving_objects) if scene is not None else []
        prims = list(primitives)
        taken: set[str] = set()
        t = world.t_exec
        for obj in moving:
            truth = primitive_from_object(obj, t)
            best, best_d = None, match_radius_m
            for p in prims:
                if p.id in taken:
                    continue
                d = float(np.linalg.norm(p.centroid - truth.centroid))
                if d < best_d:
                    best, best_d = p, d
            if best is not None:
                taken.add(best.id)
                self.links[best.id] = (obj.id, np.asarray(best.position, dtype=float) - truth.position)
            else:
                pid = TRACK_ID_PREFIX + obj.id
                prims.append(replace(truth, id=pid, label=truth.label or "moving object"))
                self.links[pid] = (obj.id, np.zeros(3))
                self.added.append(pid)
        self.primitives = self._updated(prims, t)

    @property
    def has_moving(self) -> bool:
        return bool(self.links)

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    def _updated(self, prims: list[Primitive], t: float) -> list[Primitive]:
        objs = {o.id: o for o in (self.world.scene.objects if self.world.scene is not None else [])}
        out = []
        for p in prims:
            link = self.links.get(p.id)
            if link is None:
                out.append(p)
                continue
            oid, offset = link
            truth = primitive_from_object(objs[oid], t)
            v = np.asarray(truth.velocity, dtype=float)
            out.append(replace(p, position=truth.position + offset + 0.5 * self.horizon_s * v, velocity=v,
                               track_std_m=0.0))
        return out

    def tracked(self) -> list[Primitive]:
        """The primitives the tracker moves, as of the last update."""
        return [p for p in self.primitives if p.id in self.links]

    def update(self) -> list[Primitive]:
        """The linked primitives at the world's current execution time."""
        t = self.world.t_exec
        self.primitives = self._updated(self.primitives, t)
        return self.tracked()

    def summary(self) -> dict:
        return {"kind": self.kind, "tracks": len(self.links)}


def make_tracker(kind: str, world, primitives: list[Primitive], *, rate_hz: float, horizon_s: float,
                 state: TrackerState | None = None, seed: int = 0):
    """The moving-obstacle tracker ``kind`` (one of ``TRACKERS``) for one TPEM call; ``state``: the
    perception tracker's state from the previous call on this world."""
    if kind == "perception":
        return PerceptionTracker(world, list(primitives), rate_hz=rate_hz, horizon_s=horizon_s, state=state, seed=seed)
    if kind == "oracle":
        return OracleObstacleTracker(world, list(primitives), rate_hz=rate_hz, horizon_s=horizon_s)
    raise InputError(f"--tracker {kind!r}: unknown tracker (valid: {', '.join(TRACKERS)})")


class TrueClearance:
    """Exact robot-to-true-object distances in a :class:`SimWorld` (its current state), from the
    robot's collision model: it encloses the real link meshes, so these are lower bounds of the
    real arm's distances."""

    def __init__(self, world, range_m: float = 0.10):
        self.world = world
        m = world.model
        self.range_m = float(range_m)
        self.robot = np.array(world.robot_geoms, dtype=int)
        pairs = [(oid, g) for oid, gs in world.object_collision_geoms.items() for g in gs]   # mesh: each piece
        self.objects = np.array([g for _, g in pairs], dtype=int)
        self.object_ids = [oid for oid, _ in pairs]
        self.r_robot = m.geom_rbound[self.robot].copy()
        self.r_obj = m.geom_rbound[self.objects].copy() if len(self.objects) else np.zeros(0)

    def measure(self, kinematics: bool = True) -> tuple[float, str | None]:
        """(smallest distance [m] capped at ``range_m``, object id of it or None)."""
        if len(self.objects) == 0:
            return self.range_m, None
        m, d = self.world.model, self.world.data
        if kinematics:
            mujoco.mj_kinematics(m, d)
        xr = d.geom_xpos[self.robot]
        xo = d.geom_xpos[self.objects]
        cd = np.linalg.norm(xr[:, None, :] - xo[None, :, :], axis=2) - self.r_robot[:, None] - self.r_obj[None, :]
        ii, jj = np.nonzero(cd < self.range_m)
        best, who = self.range_m, None
        for i, j in zip(ii.tolist(), jj.tolist()):
            dist = mujoco.mj_geomDistance(m, d, int(self.robot[i]), int(self.objects[j]), self.range_m, None)
            if dist < best:
                best, who = dist, self.object_ids[j]
        return float(best), who
