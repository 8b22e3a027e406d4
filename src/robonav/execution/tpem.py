"""TPEM: the agent's ``plan`` tool. Plan, validate, time-parameterise, execute with monitoring.

    TPEM(world, robot=None).plan_and_execute(primitives, goal, request) -> TPEMOutcome

One call = one plan decision: IK for the goal (several solutions), planning scene with every
obstacle inflated by sigma_i (d_safe from the request, never below ``SAFETY_MARGIN_FLOOR_M``),
planning with the requested planner, simplification, validation (conservative advancement),
time parameterisation (TOPP-RA within the Gen3 limits times the velocity scale), validation of
the timed trajectory at every control step, execution in the simulator with the clearance
monitor and the moving-obstacle updates. Nothing is executed unless it was validated. When a
moving obstacle is predicted (constant velocity) to cross the validated trajectory, the arm holds
its start until the crossing has passed (at most ``MAX_WAIT_S``, the hold itself certified under
the prediction) instead of starting into a monitor stop.

Refusals (status ``refused``, nothing executed): ``unreachable_goal`` (no IK solution),
``goal_in_collision`` (every IK solution violates an inflated obstacle, the floor or the robot
itself), ``start_in_collision`` (the measured start violates a hard requirement, or an inflated
one it cannot back out of), ``no_plan`` (no validated path / trajectory within the budget),
``stopped_unsafe`` (after a stop, the arm is inside an inflation zone it cannot leave safely).
A stop (status ``stopped``) brings the arm to rest on the planned path and returns; the world
keeps the arm there and the next call plans from it. ``failed``: executed but the goal was not
reached within ``REACH_TOLERANCE_M``, or a true contact happened (never expected).

TPEM re-checks every request: an unknown planner falls back to ``DEFAULT_PLANNER``, the velocity
scale is clamped to ``VELOCITY_SCALE_RANGE``, the margin to [``SAFETY_MARGIN_FLOOR_M``,
``MAX_SAFETY_MARGIN_M``], the budget to ``TIME_BUDGET_RANGE``; each change is listed in
``TPEMOutcome.adjustments``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Sequence

import mujoco
import numpy as np

from robonav.execution.executor import STOP_THRESHOLD_M, ExecutionResult, execute
from robonav.execution.tracking import OracleObstacleTracker, TrueClearance
from robonav.planning.margins import SAFETY_MARGIN_FLOOR_M, SafetyMargins
from robonav.planning.planners import DEFAULT_PLANNER, PLANNERS, PlanResult, plan
from robonav.planning.scene import FLOOR_ID, SELF_ID, PlanningScene, build_planning_scene
from robonav.planning.timing import TimedTrajectory, TimeParameterizationError, hold_trajectory, time_parameterize
from robonav.planning.validation import ObstaclePrediction, check_samples, check_segment
from robonav.robot.kinematics import DEFAULT_TOOL_QUAT_WXYZ, Kinematics
from robonav.robot.model import RobotModel, load_robot
from robonav.world.primitives import Primitive
from robonav.world.scene import GoalPose

MAX_SAFETY_MARGIN_M = 0.15
VELOCITY_SCALE_RANGE = (0.05, 1.0)
TIME_BUDGET_RANGE = (0.05, 30.0)
#: The goal counts as reached when the TCP ends within this distance of it [m].
REACH_TOLERANCE_M = 0.01
FAILURE_KINDS = ("unreachable_goal", "goal_in_collision", "start_in_collision", "no_plan", "stopped_unsafe",
                 "collision", "goal_not_reached")
STATUSES = ("reached", "stopped", "refused", "failed")


@dataclass(frozen=True)
class PlanRequest:
    """The agent's plan decision.

    Attributes:
        planner: a name in ``PLANNERS``.
        velocity_scale: fraction (0, 1] of the Gen3 joint velocity and acceleration limits.
        safety_margin_m: d_safe [m], the base inflation of every obstacle (floor 0.02 m).
        time_budget_s: planning budget [s] (anytime planners use all of it).
        seed: random seed (same seed, scene and state: same result).
        seed_path: a remembered joint path (list of (7,) [rad]) to try first.
        stop_threshold_m: the monitor stops when phi = d_i - sigma_i falls below this [m].
        max_checks: optional planning budget in collision passes (machine-independent).
    """

    planner: str
    velocity_scale: float
    safety_margin_m: float
    time_budget_s: float = 1.0
    seed: int = 0
    seed_path: list | None = None
    stop_threshold_m: float = STOP_THRESHOLD_M
    max_checks: int | None = None


#: When a moving obstacle is predicted to cross a validated trajectory, TPEM may hold the start for
#: up to ``MAX_WAIT_S`` (in steps of ``WAIT_STEP_S``) until it has passed, rather than start and stop [s].
MAX_WAIT_S = 5.0
WAIT_STEP_S = 0.25
#: A position goal (no orientation given) is tried with the default grasp first, then with the same
#: tool-down grasp turned about the vertical by these angles [rad], in order, until one has a
#: solution outside every inflated obstacle (in clutter a turned wrist often fits where the default does not).
ALTERNATE_GRASP_TURNS_RAD = (math.pi / 2, -math.pi / 2, math.pi, math.pi / 4, -math.pi / 4)


def turned_about_vertical(quat_wxyz, angle_rad: float) -> np.ndarray:
    """``quat_wxyz`` rotated by ``angle_rad`` about the base frame's z axis (wxyz)."""
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.array([math.cos(angle_rad / 2), 0.0, 0.0, math.sin(angle_rad / 2)]),
                       np.asarray(quat_wxyz, dtype=float))
    return out


#: rate of the waypoints a trajectory is reported with [Hz]: a JointTrajectory for the real Gen3's
#: controller carries points at this rate (the simulator tracks the same trajectory at 500 Hz).
WAYPOINT_RATE_HZ = 10.0


def waypoint_count(duration_s: float) -> int:
    """Points of a trajectory of ``duration_s`` resampled at ``WAYPOINT_RATE_HZ`` (both ends included)."""
    return int(math.floor(duration_s * WAYPOINT_RATE_HZ + 1e-9)) + 1


@dataclass(frozen=True)
class TPEMOutcome:
    """The result of one ``plan_and_execute`` call (SI units; joint vectors in Kinova order).

    Contract fields (docs/ARCHITECTURE.md): status, failure, planner, planning_time_s,
    execution_time_s, trajectory_points, path, executed_t, executed_q, collided,
    min_true_clearance_m, min_believed_clearance_m, reached_error_m, stop_reason, timings.
    Extra fields: request (the effective request), adjustments, sigma_m (by obstacle id),
    plan (planner statistics), stop_detail, contacts, goal_config, trajectory (duration,
    optimum, bound), escaped (an escape motion out of an inflation zone was executed first).
    """

    status: str
    failure: dict | None
    planner: str
    planning_time_s: float
    execution_time_s: float
    trajectory_points: int
    path: list
    executed_t: np.ndarray
    executed_q: np.ndarray
    collided: bool
    min_true_clearance_m: float
    min_believed_clearance_m: float
    reached_error_m: float | None
    stop_reason: str | None
    timings: dict
    request: dict = field(default_factory=dict)
    adjustments: list = field(default_factory=list)
    sigma_m: dict = field(default_factory=dict)
    plan: dict = field(default_factory=dict)
    stop_detail: str = ""
    contacts: list = field(default_factory=list)
    goal_config: np.ndarray | None = None
    trajectory: dict = field(default_factory=dict)
    escaped: bool = False
    clearance_history: dict = field(default_factory=dict)
    stop_threshold_m: float = STOP_THRESHOLD_M

    @property
    def success(self) -> bool:
        return self.status == "reached"

    @property
    def velocity_scale(self) -> float | None:
        return self.request.get("velocity_scale")

    @property
    def safety_margin_m(self) -> float | None:
        return self.request.get("safety_margin_m")

    @property
    def request_notes(self) -> list:
        return list(self.adjustments)

    @property
    def checked_states(self) -> int | None:
        return self.plan.get("n_checked_states")

    @property
    def seed_path_used(self) -> bool:
        return bool(self.plan.get("seed_path_used", False))

    def to_dict(self) -> dict:
        """A JSON-friendly summary (arrays as lists)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["executed_t"] = np.asarray(self.executed_t).tolist()
        out["executed_q"] = np.asarray(self.executed_q).tolist()
        out["path"] = [np.asarray(q).tolist() for q in self.path]
        out["goal_config"] = None if self.goal_config is None else np.asarray(self.goal_config).tolist()
        return out


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def sanitize_request(request: PlanRequest) -> tuple[PlanRequest, list[str]]:
    """The request TPEM will run, and what it had to change (see module doc)."""
    notes = []
    planner = request.planner
    if planner not in PLANNERS:
        notes.append(f"planner {planner!r} is not registered (valid: {', '.join(PLANNERS)}); using {DEFAULT_PLANNER}")
        planner = DEFAULT_PLANNER
    vs = request.velocity_scale
    lo, hi = VELOCITY_SCALE_RANGE
    if not _finite(vs):
        notes.append(f"velocity_scale {vs!r} is not a number; using 0.5")
        vs = 0.5
    elif not lo <= vs <= hi:
        notes.append(f"velocity_scale {vs} clamped to [{lo}, {hi}]")
        vs = min(max(float(vs), lo), hi)
    margin = request.safety_margin_m
    if isinstance(margin, (int, float)) and margin == math.inf:
        notes.append(f"safety_margin_m inf capped at {MAX_SAFETY_MARGIN_M}")
        margin = MAX_SAFETY_MARGIN_M
    elif not _finite(margin):
        notes.append(f"safety_margin_m {margin!r} is not a number; using the floor {SAFETY_MARGIN_FLOOR_M}")
        margin = SAFETY_MARGIN_FLOOR_M
    elif margin < SAFETY_MARGIN_FLOOR_M:
        notes.append(f"safety_margin_m {margin} raised to the floor {SAFETY_MARGIN_FLOOR_M}")
        margin = SAFETY_MARGIN_FLOOR_M
    elif margin > MAX_SAFETY_MARGIN_M:
        notes.append(f"safety_margin_m {margin} capped at {MAX_SAFETY_MARGIN_M}")
        margin = MAX_SAFETY_MARGIN_M
    budget = request.time_budget_s
    blo, bhi = TIME_BUDGET_RANGE
    if not _finite(budget):
        notes.append(f"time_budget_s {budget!r} is not a number; using 1.0")
        budget = 1.0
    elif not blo <= budget <= bhi:
        notes.append(f"time_budget_s {budget} clamped to [{blo}, {bhi}]")
        budget = min(max(float(budget), blo), bhi)
    seed = request.seed
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        notes.append(f"seed {seed!r} is not a non-negative integer; using 0")
        seed = 0
    thr = request.stop_threshold_m
    if not _finite(thr) or thr > 0.0 or thr < -0.5 * SAFETY_MARGIN_FLOOR_M:
        notes.append(f"stop_threshold_m {thr!r} outside [{-0.5 * SAFETY_MARGIN_FLOOR_M}, 0]; using {STOP_THRESHOLD_M}")
        thr = STOP_THRESHOLD_M
    seed_path = request.seed_path
    if seed_path is not None:
        try:
            seed_path = [np.asarray(q, dtype=float).reshape(7) for q in seed_path]
            if not all(np.all(np.isfinite(q)) for q in seed_path) or len(seed_path) < 2:
                raise ValueError
        except (ValueError, TypeError):
            notes.append("seed_path ignored: not a list of at least two 7-joint configurations")
            seed_path = None
    max_checks = request.max_checks
    if max_checks is not None and (not isinstance(max_checks, (int, np.integer)) or max_checks < 1):
        notes.append(f"max_checks {max_checks!r} ignored: not a positive integer")
        max_checks = None
    return PlanRequest(planner=planner, velocity_scale=float(vs), safety_margin_m=float(margin),
                       time_budget_s=float(budget), seed=int(seed), seed_path=seed_path,
                       stop_threshold_m=float(thr), max_checks=None if max_checks is None else int(max_checks)), notes


class TPEM:
    """Trajectory planning and execution on a :class:`SimWorld` (see module doc).

    ``monitor_rate_hz`` (>= 50) sets the clearance monitor; the moving obstacles are updated at
    ``tracker_rate_hz`` (>= 10) from the simulator's ground truth (:class:`OracleObstacleTracker`).
    """

    def __init__(self, world, robot: RobotModel | None = None, *, monitor_rate_hz: float = 100.0,
                 tracker_rate_hz: float = 10.0, margins: SafetyMargins | None = None):
        if monitor_rate_hz < 50 or tracker_rate_hz < 10:
            raise ValueError("monitor_rate_hz must be >= 50 and tracker_rate_hz >= 10")
        self.world = world
        self.robot = robot or load_robot()
        self.kin = Kinematics(self.robot)
        self.monitor_rate_hz = float(monitor_rate_hz)
        self.tracker_rate_hz = float(tracker_rate_hz)
        self.base_margins = margins or SafetyMargins()
        self.last_outcome: TPEMOutcome | None = None
        #: where the last executed motion stopped (None: it did not stop); refusals do not change it
        self._stopped_q: np.ndarray | None = None

    # ------------------------------------------------------------------ helpers
    def _margins(self, d_safe: float) -> SafetyMargins:
        b = self.base_margins
        return SafetyMargins(d_safe_m=d_safe, uncertainty_gain=b.uncertainty_gain, zone_extra_m=b.zone_extra_m,
                             moving_horizon_s=b.moving_horizon_s)

    def _goal_position(self, goal) -> tuple[np.ndarray, np.ndarray | None]:
        if isinstance(goal, GoalPose):
            return np.asarray(goal.position, dtype=float), (None if goal.quat_wxyz is None else np.asarray(goal.quat_wxyz))
        return np.asarray(goal, dtype=float).reshape(3), None

    def _goal_configs(self, scene: PlanningScene, pos, quat, q0, seed) -> tuple[list, list, str]:
        """(valid IK solutions, all IK solutions, message)."""
        rng = np.random.default_rng([seed, 0x1C])
        res = self.kin.ik(pos, quat, start=q0, n_seeds=8, max_solutions=6, rng=rng)
        sols = list(res.solutions)
        valid = [q for q in sols if scene.is_valid(q)]
        if not valid and sols:
            more = self.kin.ik(pos, quat, start=q0, n_seeds=24, max_solutions=12, rng=rng)
            for q in more.solutions:
                if all(np.max(np.abs(q - s)) > 0.05 for s in sols):
                    sols.append(q)
            valid = [q for q in sols if scene.is_valid(q)]
        if not valid and quat is None:
            # a position goal: the default grasp turned about the vertical is as good a grasp
            for turn in ALTERNATE_GRASP_TURNS_RAD:
                alt = self.kin.ik(pos, turned_about_vertical(DEFAULT_TOOL_QUAT_WXYZ, turn), start=q0, n_seeds=6,
                                  max_solutions=4, rng=rng)
                sols += list(alt.solutions)
                valid = [q for q in alt.solutions if scene.is_valid(q)]
                if valid:
                    break
        msg = ""
        if sols and not valid:
            v = scene.violations(sols[0])
            msg = ", ".join(f"{k} by {-s * 1000:.1f} mm" for k, s in v[:3])
        return valid, sols, msg

    def _escape(self, scene: PlanningScene, q0: np.ndarray, seed: int):
        """A short certified motion out of the inflation zones the start is in, never closer to any
        of them than now (``None`` if the start violates a hard requirement or no escape is found)."""
        viol = scene.violations(q0)
        if not viol or any(k in ("limits", FLOOR_ID, SELF_ID) for k, _ in viol):
            return None
        relax = {}
        for oid, s in viol:
            i = next(j for j, o in enumerate(scene.obstacles) if o.id == oid)
            d = scene.obstacles[i].sigma_m + s     # current distance to the un-inflated obstacle
            if d <= 0.002:
                return None
            relax[i] = d - 0.001
        rng = np.random.default_rng([seed, 0xE5C])
        cands = []
        for radius in (0.05, 0.1, 0.2, 0.35, 0.5):
            for _ in range(32):
                u = rng.normal(size=7)
                q1 = np.clip(q0 + radius * u / np.linalg.norm(u), scene.q_lower, scene.q_upper)
                cands.append(q1)
        strict = [q for q in cands if scene.is_valid(q)]
        if not strict:
            return None
        scene.relax(relax)
        try:
            for q1 in strict:
                if check_segment(scene, q0, q1):
                    return q1, relax
        finally:
            scene.relax(None)
        return None

    def _refuse(self, kind: str, message: str, t_start: float, timings: dict, req: PlanRequest, notes: list,
                scene: PlanningScene | None = None, planner: str | None = None, plan_stats: dict | None = None) -> TPEMOutcome:
        timings["total"] = time.perf_counter() - t_start
        dmin, _ = TrueClearance(self.world).measure(kinematics=True)
        phi = scene.clearance(self.world.q) if scene is not None else float("nan")
        out = TPEMOutcome(
            status="refused", failure={"kind": kind, "message": message}, planner=planner or req.planner,
            planning_time_s=timings.get("total", 0.0), execution_time_s=0.0, trajectory_points=0, path=[],
            executed_t=np.zeros(0), executed_q=np.zeros((0, 7)), collided=False, min_true_clearance_m=dmin,
            min_believed_clearance_m=phi, reached_error_m=None, stop_reason=None, timings=timings,
            request=_req_dict(req), adjustments=notes, sigma_m=scene.sigmas if scene is not None else {},
            plan=plan_stats or {}, stop_threshold_m=req.stop_threshold_m)
        self.last_outcome = out
        return out

    # ------------------------------------------------------------------ the tool
    def plan_and_execute(self, primitives: Sequence[Primitive], goal: GoalPose, request: PlanRequest) -> TPEMOutcome:
        """Plan to ``goal`` around ``primitives`` and execute in the world (see module doc)."""
        t_start = time.perf_counter()
        timings: dict[str, float] = {}
        req, notes = sanitize_request(request)
        world = self.world
        was_stopped = self._stopped_q is not None and np.allclose(world.q, self._stopped_q, atol=1e-9)
        q0 = world.q
        pos, quat = self._goal_position(goal)

        ts = time.perf_counter()
        tracker = OracleObstacleTracker(world, list(primitives), rate_hz=self.tracker_rate_hz)
        scene = build_planning_scene(tracker.primitives, self.robot, self._margins(req.safety_margin_m))
        timings["scene"] = time.perf_counter() - ts

        # --- start state
        ts = time.perf_counter()
        escape = None
        if not scene.is_valid(q0):
            viol = scene.violations(q0)
            escape = self._escape(scene, q0, req.seed)
            if escape is None:
                what = ", ".join(f"{k} ({-s * 1000:.1f} mm inside)" for k, s in viol) or "uncertified"
                kind = "stopped_unsafe" if was_stopped else "start_in_collision"
                timings["start"] = time.perf_counter() - ts
                return self._refuse(kind, f"the start configuration violates {what} and no safe escape motion exists",
                                    t_start, timings, req, notes, scene)
        q_plan = escape[0] if escape is not None else q0
        timings["start"] = time.perf_counter() - ts

        # --- goal configurations
        ts = time.perf_counter()
        goals, all_sols, gmsg = self._goal_configs(scene, pos, quat, q_plan, req.seed)
        timings["ik"] = time.perf_counter() - ts
        if not all_sols:
            return self._refuse("unreachable_goal", f"no IK solution reaches {np.round(pos, 3).tolist()} m with the grasp orientation",
                                t_start, timings, req, notes, scene)
        if not goals:
            return self._refuse("goal_in_collision", f"every IK solution ({len(all_sols)}) for the goal violates the inflated "
                                f"scene (nearest: {gmsg})", t_start, timings, req, notes, scene)

        # --- plan
        res: PlanResult = plan(q_plan, goals, scene, time_budget=req.time_budget_s, seed=req.seed, planner=req.planner,
                               seed_path=req.seed_path, max_checks=req.max_checks)
        timings["plan"] = res.planning_time_s
        plan_stats = _plan_stats(res)
        if not res.ok:
            return self._refuse("no_plan", f"{req.planner}: {res.status}: {res.message}", t_start, timings, req, notes,
                                scene, plan_stats=plan_stats)

        # --- time parameterisation + validation at every control step
        ts = time.perf_counter()
        dt = float(world.model.opt.timestep)
        try:
            traj = time_parameterize(res.path, self.robot, req.velocity_scale, dt_s=dt, scene=scene)
        except TimeParameterizationError as e:
            timings["timing"] = time.perf_counter() - ts
            return self._refuse("no_plan", f"time parameterisation failed: {e}", t_start, timings, req, notes, scene,
                                plan_stats=plan_stats)
        timings["timing"] = time.perf_counter() - ts
        ts = time.perf_counter()
        rep = check_samples(scene, traj.q, traj.t)
        prediction_ok = True
        if rep.ok and tracker.has_moving:
            pred = _prediction(scene, tracker, world.t_exec)
            prediction_ok = check_samples(scene, traj.q, world.t_exec + traj.t, pred).ok
        timings["validate_trajectory"] = time.perf_counter() - ts
        if not rep.ok:
            return self._refuse("no_plan", f"the timed trajectory failed validation at sample {rep.failed_index} "
                                f"({rep.reason})", t_start, timings, req, notes, scene, plan_stats=plan_stats)
        plan_stats["trajectory_states_checked"] = rep.n_states
        plan_stats["predicted_conflict"] = not prediction_ok
        wait = None
        if not prediction_ok and escape is None:
            # a moving obstacle is predicted to cross the trajectory: wait for it to pass if standing
            # still meanwhile and starting later are both certified under the prediction
            ts = time.perf_counter()
            wait = self._wait_for_passage(scene, tracker, traj, q0)
            timings["wait_search"] = time.perf_counter() - ts
            plan_stats["wait_s"] = None if wait is None else wait.duration_s
        planning_time = time.perf_counter() - t_start

        # --- execute (escape first, if the start was inside an inflation zone)
        ts = time.perf_counter()
        T_parts, Q_parts = [], []
        results: list[ExecutionResult] = []
        path_exec = list(res.path)
        if escape is not None:
            q1, relax = escape
            scene.relax(relax)
            try:
                esc = time_parameterize([q0, q1], self.robot, req.velocity_scale, dt_s=dt, scene=scene)
                r_esc = execute(world, esc, scene, tracker, stop_threshold_m=req.stop_threshold_m,
                                monitor_period_steps=self._monitor_steps(dt), settle_s=0.05)
            finally:
                scene.relax(None)
            results.append(r_esc)
            T_parts.append(r_esc.t)
            Q_parts.append(r_esc.q)
            path_exec = [q0] + path_exec
        if not results or results[-1].completed:
            if results:
                # the escape ended near q1: re-time the main trajectory from where the arm is
                traj_start_err = float(np.max(np.abs(world.q - res.path[0])))
                plan_stats["escape_end_error_rad"] = traj_start_err
            if wait is not None:
                r_wait = execute(world, wait, scene, tracker, stop_threshold_m=req.stop_threshold_m,
                                 monitor_period_steps=self._monitor_steps(dt), settle_s=0.0)
                results.append(r_wait)
                T_parts.append(r_wait.t)
                Q_parts.append(r_wait.q)
            if not results or results[-1].completed:
                r_main = execute(world, traj, scene, tracker, stop_threshold_m=req.stop_threshold_m,
                                 monitor_period_steps=self._monitor_steps(dt))
                results.append(r_main)
                T_parts.append(r_main.t if not T_parts else r_main.t[1:])
                Q_parts.append(r_main.q if not Q_parts else r_main.q[1:])
        timings["execute"] = time.perf_counter() - ts
        timings["total"] = time.perf_counter() - t_start

        last = results[-1]
        exec_t = np.concatenate(T_parts)
        exec_q = np.concatenate(Q_parts)
        collided = any(r.collided for r in results)
        contacts = [c for r in results for c in r.contacts]
        min_true = min(r.min_true_clearance_m for r in results)
        min_bel = min(min(r.min_believed_clearance_m for r in results), res.min_clearance_m)
        tcp, _ = self.kin.fk(world.q)
        err = float(np.linalg.norm(tcp - pos))
        stopped = any(r.stopped for r in results)
        if collided:
            status, failure = "failed", {"kind": "collision", "message": f"true contact during execution: {contacts[:3]}"}
        elif stopped:
            status, failure = "stopped", None
        elif err <= REACH_TOLERANCE_M:
            status, failure = "reached", None
        else:
            status, failure = "failed", {"kind": "goal_not_reached",
                                         "message": f"execution ended {err * 1000:.1f} mm from the goal"}
        out = TPEMOutcome(
            status=status, failure=failure, planner=req.planner, planning_time_s=planning_time,
            execution_time_s=float(exec_t[-1] - exec_t[0]) if len(exec_t) else 0.0,
            trajectory_points=waypoint_count(traj.duration_s), path=path_exec, executed_t=exec_t, executed_q=exec_q,
            collided=collided, min_true_clearance_m=float(min_true), min_believed_clearance_m=float(min_bel),
            reached_error_m=err, stop_reason=(last.stop_reason or None) if stopped else None, timings=timings,
            request=_req_dict(req), adjustments=notes, sigma_m=scene.sigmas, plan=plan_stats,
            stop_detail=" / ".join(r.stop_detail for r in results if r.stop_detail), contacts=contacts,
            goal_config=res.path[-1],
            trajectory={"duration_s": traj.duration_s, "time_optimal_s": traj.time_optimal_s,
                        "lower_bound_s": traj.lower_bound_s, "optimality_ratio": traj.optimality_ratio,
                        "velocity_scale": traj.velocity_scale, "blend_radii": traj.blend_radii},
            escaped=escape is not None,
            clearance_history={"t": [t for r in results for t in r.phi_t], "phi": [p for r in results for p in r.phi]},
            stop_threshold_m=req.stop_threshold_m)
        self.last_outcome = out
        self._stopped_q = world.q.copy() if status == "stopped" else None
        return out

    def _wait_for_passage(self, scene: PlanningScene, tracker: OracleObstacleTracker, traj: TimedTrajectory,
                          q0: np.ndarray) -> TimedTrajectory | None:
        """The shortest hold at ``q0`` (a multiple of ``WAIT_STEP_S``, at most ``MAX_WAIT_S``) after which
        ``traj`` is certified under the moving obstacles' constant-velocity prediction, the hold itself
        included; None if there is none (the monitor then stops the arm and the agent replans)."""
        t0 = self.world.t_exec
        pred = _prediction(scene, tracker, t0)
        k_max = int(round(MAX_WAIT_S / WAIT_STEP_S))
        for k in range(1, k_max + 1):
            hold = hold_trajectory(q0, k * WAIT_STEP_S, traj)
            if not check_samples(scene, hold.q, t0 + hold.t, pred).ok:
                return None                 # standing still is not safe for that long: do not wait
            if check_samples(scene, traj.q, t0 + hold.duration_s + traj.t, pred).ok:
                return hold
        return None

    def _monitor_steps(self, dt: float) -> int:
        return max(1, int(math.floor(1.0 / (self.monitor_rate_hz * dt))))


def _prediction(scene: PlanningScene, tracker: OracleObstacleTracker, t0: float) -> ObstaclePrediction:
    idx = {o.id: i for i, o in enumerate(scene.obstacles)}
    moving = [p for p in tracker.primitives if p.id in tracker.links]
    return ObstaclePrediction(t0_s=t0, positions0={idx[p.id]: np.asarray(p.position, dtype=float) for p in moving},
                              velocities={idx[p.id]: np.asarray(p.velocity, dtype=float) for p in moving})


def _req_dict(req: PlanRequest) -> dict:
    return {"planner": req.planner, "velocity_scale": req.velocity_scale, "safety_margin_m": req.safety_margin_m,
            "time_budget_s": req.time_budget_s, "seed": req.seed, "seed_path": req.seed_path is not None,
            "stop_threshold_m": req.stop_threshold_m, "max_checks": req.max_checks}


def _plan_stats(res: PlanResult) -> dict:
    return {"status": res.status, "planner": res.planner, "direct": res.direct, "seed_path_used": res.seeded,
            "goal_index": res.goal_index,
            "n_checked_states": res.n_checked_states, "checked_states_per_s": res.checked_states_per_s,
            "path_length_rad": res.path_length_rad, "waypoints": len(res.path), "min_clearance_m": res.min_clearance_m,
            "timings": dict(res.timings), "message": res.message}
