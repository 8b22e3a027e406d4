"""Goal configurations: the IK solutions of a TCP goal that the planning scene accepts.

    goal_pose(goal) -> (position (3,) [m], quat_wxyz (4,) or None)
    select_goal_configs(kin, scene, position, quat_wxyz, start, seed, thorough=True) -> GoalSelection

The search, in order (each step only when the previous one found no valid configuration):

1. ``Kinematics.ik`` from the start and 8 random seeds, up to 6 distinct solutions;
2. (``thorough``) 24 more seeds, up to 12 solutions, kept when they differ from the first ones;
3. (``thorough``, a position goal: no orientation given) the same tool-down grasp turned about
   the vertical by ``ALTERNATE_GRASP_TURNS_RAD``, in order, until one turn has a valid solution
   (in clutter a turned wrist often fits where the default does not);
4. (``thorough``, a position goal) **clearance ascent** (``refine_goal_config``) from the
   ``REFINE_STARTS`` solutions that violate the scene least: the arm's two free motions at a
   position goal -- the grasp turned about the vertical by any angle, and the elbow's swivel --
   move it away from what it violates. Each step follows the gradient of the summed violation
   (finite differences), projected onto the null space of the TCP position and of the tool
   axis's tilt, then returns to the goal by Gauss-Newton steps; a step that does not reduce the
   violation is halved. A result is kept only if the scene accepts it and the TCP is at the goal
   within the IK's tolerances, with the default grasp turned about the vertical.

The random seeds come from ``numpy.random.default_rng([seed, 0x1C])``: the same seed, scene and
start give the same configurations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from robonav.planning.scene import PlanningScene
from robonav.robot.kinematics import DEFAULT_TOOL_QUAT_WXYZ, IK_ORIENTATION_TOL_RAD, IK_POSITION_TOL_M, Kinematics
from robonav.world.scene import GoalPose

#: Turns of the default grasp about the vertical tried for a position goal [rad], in order.
ALTERNATE_GRASP_TURNS_RAD = (math.pi / 2, -math.pi / 2, math.pi, math.pi / 4, -math.pi / 4)
#: Clearance ascent (step 4): how many of the least violating solutions it starts from, the steps
#: per start, the largest joint step [rad], the finite-difference step [rad], and the slack every
#: pair is pushed to [m] (a little beyond its requirement, so the accepted state is not at the edge).
REFINE_STARTS = 3
REFINE_STEPS = 40
REFINE_MAX_STEP_RAD = 0.08
REFINE_FD_RAD = 1e-3
REFINE_TARGET_SLACK_M = 0.002


def turned_about_vertical(quat_wxyz, angle_rad: float) -> np.ndarray:
    """``quat_wxyz`` rotated by ``angle_rad`` about the base frame's z axis (wxyz)."""
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.array([math.cos(angle_rad / 2), 0.0, 0.0, math.sin(angle_rad / 2)]),
                       np.asarray(quat_wxyz, dtype=float))
    return out


def goal_pose(goal) -> tuple[np.ndarray, np.ndarray | None]:
    """(TCP position (3,) [m], orientation wxyz (4,) or None for the default grasp) of a
    :class:`GoalPose` or a plain (3,) position."""
    if isinstance(goal, GoalPose):
        return np.asarray(goal.position, dtype=float), (None if goal.quat_wxyz is None else np.asarray(goal.quat_wxyz))
    return np.asarray(goal, dtype=float).reshape(3), None


@dataclass(frozen=True)
class GoalSelection:
    """``valid``: configurations the scene accepts (planner goals, nearest to the start first);
    ``solutions``: every IK solution found; ``nearest_violation``: what the first solution
    violates, by how much (empty when some solution is valid or none exists)."""

    valid: list = field(default_factory=list)
    solutions: list = field(default_factory=list)
    nearest_violation: str = ""

    @property
    def reachable(self) -> bool:
        return bool(self.solutions)


def select_goal_configs(kin: Kinematics, scene: PlanningScene, position, quat_wxyz, start: np.ndarray, seed: int,
                        *, thorough: bool = True) -> GoalSelection:
    """The goal configurations for ``position`` (see the module docstring)."""
    rng = np.random.default_rng([int(seed), 0x1C])
    res = kin.ik(position, quat_wxyz, start=start, n_seeds=8, max_solutions=6, rng=rng)
    sols = list(res.solutions)
    valid = [q for q in sols if scene.is_valid(q)]
    if thorough and not valid and sols:
        more = kin.ik(position, quat_wxyz, start=start, n_seeds=24, max_solutions=12, rng=rng)
        for q in more.solutions:
            if all(np.max(np.abs(q - s)) > 0.05 for s in sols):
                sols.append(q)
        valid = [q for q in sols if scene.is_valid(q)]
    if thorough and not valid and quat_wxyz is None:
        for turn in ALTERNATE_GRASP_TURNS_RAD:
            alt = kin.ik(position, turned_about_vertical(DEFAULT_TOOL_QUAT_WXYZ, turn), start=start, n_seeds=6,
                         max_solutions=4, rng=rng)
            sols += list(alt.solutions)
            valid = [q for q in alt.solutions if scene.is_valid(q)]
            if valid:
                break
    if thorough and not valid and quat_wxyz is None and sols:
        ranked = sorted(sols, key=lambda q: -_violation(scene, q))
        for q in ranked[:REFINE_STARTS]:
            r = refine_goal_config(kin, scene, q, position)
            if r is not None:
                valid = [r]
                sols.append(r)
                break
    msg = ""
    if sols and not valid:
        msg = ", ".join(f"{k} by {-s * 1000:.1f} mm" for k, s in scene.violations(sols[0])[:3])
    return GoalSelection(valid=valid, solutions=sols, nearest_violation=msg)


def _violation(scene: PlanningScene, q: np.ndarray) -> float:
    """Summed shortfall [m] of every pair below ``REFINE_TARGET_SLACK_M`` of slack (<= 0; 0: every
    pair keeps it), joint limits counted as a large violation."""
    if not scene.within_limits(q):
        return -1.0
    r = scene.evaluate(q)
    if r is None:
        return 0.0
    return float(sum(min(s - REFINE_TARGET_SLACK_M, 0.0) for s in r[0]))


def _rotation(quat_wxyz) -> np.ndarray:
    """3 x 3 rotation matrix of a wxyz quaternion."""
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat_wxyz, dtype=float))
    return m.reshape(3, 3)


def _turn_error(R: np.ndarray) -> np.ndarray:
    """World-frame rotation vector (3,) from the TCP rotation ``R`` to the nearest default grasp
    turned about the vertical (its z part is the turn's own freedom: zero by construction)."""
    M = R @ _rotation(DEFAULT_TOOL_QUAT_WXYZ).T                          # ~ Rz(theta)
    th = math.atan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])
    E = _rotation(turned_about_vertical(DEFAULT_TOOL_QUAT_WXYZ, th)) @ R.T   # rotation taking R to the target
    qe = np.zeros(4)
    mujoco.mju_mat2Quat(qe, E.reshape(-1))
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, qe, 1.0)
    return v


def _back_to_goal(kin: Kinematics, q: np.ndarray, position: np.ndarray, iters: int = 8) -> tuple[np.ndarray, float, float]:
    """Gauss-Newton steps taking the TCP back to ``position`` with a turned default grasp:
    (q, position error [m], orientation error [rad])."""
    for _ in range(iters):
        p, R, J = kin.tcp_jacobian(q)
        ep, er = position - p, _turn_error(R)
        if np.linalg.norm(ep) < 0.2 * IK_POSITION_TOL_M and np.linalg.norm(er) < 0.2 * IK_ORIENTATION_TOL_RAD:
            break
        e = np.concatenate([ep, er])
        q = q + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e)
    p, R, _ = kin.tcp_jacobian(q)
    return q, float(np.linalg.norm(position - p)), float(np.linalg.norm(_turn_error(R)))


def refine_goal_config(kin: Kinematics, scene: PlanningScene, q0: np.ndarray, position) -> np.ndarray | None:
    """Step 4 of the module docstring from the IK solution ``q0``: a configuration the scene
    accepts with the TCP at ``position`` and the default grasp turned about the vertical, or None."""
    position = np.asarray(position, dtype=float)
    q = np.asarray(q0, dtype=float).copy()
    f = _violation(scene, q)
    for _ in range(REFINE_STEPS):
        if f >= 0.0:
            break
        grad = np.zeros(7)
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = REFINE_FD_RAD
            grad[j] = (_violation(scene, q + dq) - _violation(scene, q - dq)) / (2 * REFINE_FD_RAD)
        _, _, J = kin.tcp_jacobian(q)
        task = J[:5]                                                   # position, tilt about x and y
        null = np.eye(7) - np.linalg.pinv(task) @ task
        d = null @ grad
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            break
        step = d / n * min(REFINE_MAX_STEP_RAD, 4.0 * -f / max(n, 1e-9))
        improved = False
        for _ in range(4):
            cand, ep, er = _back_to_goal(kin, q + step, position)
            fc = _violation(scene, cand)
            if fc > f and ep < IK_POSITION_TOL_M and er < IK_ORIENTATION_TOL_RAD:
                q, f, improved = cand, fc, True
                break
            step = step / 2
        if not improved:
            break
    if f < 0.0 or not scene.is_valid(q):
        return None
    return q
