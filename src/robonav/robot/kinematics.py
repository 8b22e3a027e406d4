"""Forward and inverse kinematics of the tool centre point (``tcp`` site).

Grasp orientation: by default the tool points down, pitched 20 degrees forward (its z axis is
``(sin 20deg, 0, -cos 20deg)`` in the base frame, leaning towards +x), with the fingers opening
along world y. The 2F-85 is mounted as Kinova mounts it, fingers opening along the flange x axis,
so the default grasp is turned 90 degrees about the tool axis: ``DEFAULT_TOOL_QUAT_WXYZ`` =
Ry(-20deg) * Rx(180deg) * Rz(90deg) (the tool x axis along world -y, y along world -x); before the
real mounting (fingers along the flange y axis) it was Ry(-20deg) * Rx(180deg).
A straight top-down tool leaves the Gen3 only about 0.70 m of horizontal reach at table height
(the paper's representative goal (0.36, 0.64, 0.10) is 6 mm out of reach that way); the 20 degree
lean moves the wrist back and keeps that goal and the whole front workspace reachable.

IK uses ``mink`` (differential IK on the MuJoCo model, a QP per iteration with joint limits),
restarted from several seeds; solutions are returned nearest to the start configuration first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import mink
import mujoco
import numpy as np

from robonav.robot.model import ARM_JOINTS, TCP_SITE, RobotModel, load_robot

DEFAULT_TOOL_PITCH_RAD = np.deg2rad(20.0)
_PITCHED_DOWN = np.array([0.0, np.cos(DEFAULT_TOOL_PITCH_RAD / 2), 0.0, np.sin(DEFAULT_TOOL_PITCH_RAD / 2)])
#: Fingers (flange x) along world y: the pitched-down tool turned +90 deg about its own z axis.
DEFAULT_TOOL_QUAT_WXYZ = np.zeros(4)
mujoco.mju_mulQuat(DEFAULT_TOOL_QUAT_WXYZ, _PITCHED_DOWN, np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]))
#: IK acceptance: position error [m] and orientation error [rad].
IK_POSITION_TOL_M = 5e-4
IK_ORIENTATION_TOL_RAD = 5e-3
#: Two solutions closer than this (max joint difference, rad) are the same solution.
IK_DISTINCT_RAD = 0.05


def normalize_quat(quat_wxyz) -> np.ndarray:
    q = np.asarray(quat_wxyz, dtype=float)
    n = np.linalg.norm(q)
    if q.shape != (4,) or not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"quat_wxyz must be 4 finite numbers with nonzero norm, got {quat_wxyz!r}")
    return q / n


class Kinematics:
    """FK/IK on a private copy of the robot's MjData (not thread-safe: one per thread)."""

    def __init__(self, robot: RobotModel | None = None):
        self.robot = robot or load_robot()
        self.model = self.robot.model
        self.data = mujoco.MjData(self.model)
        self._site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self._qadr = np.array([self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)]
                               for j in ARM_JOINTS])
        self._dofadr = np.array([self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)]
                                 for j in ARM_JOINTS])

    # ----------------------------------------------------------------- forward kinematics
    def fk(self, q) -> tuple[np.ndarray, np.ndarray]:
        """TCP position (3,) [m] and orientation quaternion (4,) wxyz in the base frame."""
        q = np.asarray(q, dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be 7 finite joint angles [rad], got {q!r}")
        self.data.qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        pos = self.data.site_xpos[self._site].copy()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self._site])
        if quat[0] < 0:
            quat = -quat
        return pos, quat

    def tcp_jacobian(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """TCP position (3,) [m], rotation matrix (3, 3) and the 6 x 7 Jacobian of the arm joints
        (rows: linear velocity [m/rad], then angular velocity [rad/rad], both in the base frame)."""
        q = np.asarray(q, dtype=float)
        self.data.qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        jp = np.zeros((3, self.model.nv))
        jr = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jp, jr, self._site)
        cols = self._dofadr
        return (self.data.site_xpos[self._site].copy(), self.data.site_xmat[self._site].reshape(3, 3).copy(),
                np.vstack([jp[:, cols], jr[:, cols]]))

    # ----------------------------------------------------------------- inverse kinematics
    def ik(self, position, quat_wxyz=None, start=None, n_seeds: int = 8, max_solutions: int = 4,
           rng: np.random.Generator | None = None, max_iters: int = 150) -> "IKResult":
        """Joint solutions reaching ``position`` (3,) [m] with ``quat_wxyz`` (default: tool down).

        Seeds: the start configuration, then uniform random ones within limits. Returns every
        distinct converged solution (within limits) sorted by distance to ``start``; an
        unreachable target gives ``IKResult.reachable == False`` (never an exception).
        """
        position = np.asarray(position, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"position must be 3 finite numbers [m], got {position!r}")
        quat = DEFAULT_TOOL_QUAT_WXYZ if quat_wxyz is None else normalize_quat(quat_wxyz)
        start = self.robot.home if start is None else np.asarray(start, dtype=float)
        rng = rng or np.random.default_rng(0)
        seeds = [start] + [rng.uniform(self.robot.q_lower * 0.5, self.robot.q_upper * 0.5)
                           for _ in range(max(0, n_seeds - 1))]
        solutions: list[np.ndarray] = []
        best_err = np.inf
        for seed in seeds:
            q, err = self._solve_from(seed, position, quat, max_iters)
            best_err = min(best_err, err)
            if q is None:
                continue
            q = self._nearest_equivalent(q, start)
            if all(np.max(np.abs(q - s)) > IK_DISTINCT_RAD for s in solutions):
                solutions.append(q)
            if len(solutions) >= max_solutions:
                break
        solutions.sort(key=lambda s: float(np.linalg.norm(s - start)))
        return IKResult(position=position, quat_wxyz=quat, solutions=solutions, best_position_error_m=float(best_err))

    def _solve_from(self, seed, position, quat, max_iters):
        cfg = mink.Configuration(self.model, np.clip(seed, self.robot.q_lower, self.robot.q_upper))
        task = mink.FrameTask(TCP_SITE, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
        task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(quat), position))
        limits = [mink.ConfigurationLimit(self.model, gain=0.95)]
        dt = 0.2
        err_p = np.inf
        for _ in range(max_iters):
            vel = mink.solve_ik(cfg, [task], dt, solver="daqp", damping=1e-4, limits=limits)
            cfg.integrate_inplace(vel, dt)
            e = task.compute_error(cfg)  # 6-vector: translation then rotation (tangent)
            err_p, err_r = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if err_p < IK_POSITION_TOL_M and err_r < IK_ORIENTATION_TOL_RAD:
                q = cfg.q[self._qadr].copy()
                return (q, err_p) if self.robot.within_limits(q) else (None, err_p)
            if np.linalg.norm(vel) < 1e-6:
                break
        return None, err_p

    def _nearest_equivalent(self, q: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Shift joints by multiples of 2 pi towards ``start`` where the limits allow."""
        q = q.copy()
        for j in range(7):
            for shift in (-2 * np.pi, 2 * np.pi):
                alt = q[j] + shift
                if self.robot.q_lower[j] <= alt <= self.robot.q_upper[j] and abs(alt - start[j]) < abs(q[j] - start[j]):
                    q[j] = alt
        return q


@dataclass(frozen=True)
class IKResult:
    """IK solutions for one target; ``solutions`` sorted nearest-to-start first."""

    position: np.ndarray
    quat_wxyz: np.ndarray
    solutions: list[np.ndarray] = field(default_factory=list)
    best_position_error_m: float = float("inf")

    @property
    def reachable(self) -> bool:
        return len(self.solutions) > 0


@lru_cache(maxsize=1)
def default_kinematics() -> Kinematics:
    """One shared :class:`Kinematics` of the default robot (not thread-safe: one thread at a time)."""
    return Kinematics()


def tcp_position(q) -> np.ndarray:
    """TCP position (3,) [m] of the default robot at ``q`` (7,) [rad]."""
    return default_kinematics().fk(np.asarray(q, dtype=float))[0]
