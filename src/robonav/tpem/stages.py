"""The stages of one TPEM call, each a function with a typed result, in the order they run.

    start_state     the measured start: valid, or an escape out of the inflation zones it is in
    goal_configs    IK goal configurations the planning scene accepts
    plan_path       a validated joint path (the requested planner)
    retime          time parameterisation within the joint limits times the velocity scale
    certify         validation of the timed trajectory at every control step (+ moving obstacles)
    wait_for_passage  the hold that lets a predicted moving-obstacle crossing pass first
    run_motion      execution of the motion segments in the simulator, with the monitor
    judge           reached / stopped / failed from what was executed

A stage that cannot go on raises :class:`Refused` with the :class:`Failure` (nothing has been
executed at that point). :class:`robonav.tpem.TPEM` chains them; the MoveIt-like baseline
(:mod:`robonav.bench.baseline`) reuses the start, goal, timing, execution and judging stages with
its own planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from robonav.execution.control import CANCELLED
from robonav.execution.executor import ExecutionResult, execute
from robonav.failures import Failure, FailureKind, OutcomeStatus
from robonav.limits import DEFAULT_LIMITS, Limits
from robonav.planning.escape import Escape, find_escape
from robonav.planning.goals import GoalSelection, select_goal_configs
from robonav.planning.planners import PlanResult, plan
from robonav.planning.scene import FLOOR_ID, SELF_ID, PlanningScene
from robonav.planning.timing import TimedTrajectory, TimeParameterizationError, hold_trajectory, time_parameterize
from robonav.planning.validation import ObstaclePrediction, check_samples
from robonav.robot.kinematics import Kinematics
from robonav.robot.model import RobotModel

#: Step of the hold search for a moving-obstacle crossing [s] (the longest hold is ``Limits.max_wait_s``).
WAIT_STEP_S = 0.25


class Refused(Exception):
    """A stage refuses: nothing was (or will be) executed. ``plan_stats``: planner statistics so far."""

    def __init__(self, kind: FailureKind, message: str, plan_stats: dict | None = None):
        super().__init__(message)
        self.failure = Failure(kind, message)
        self.plan_stats = plan_stats or {}


# ----------------------------------------------------------------------------- before motion
def start_state(scene: PlanningScene, q0: np.ndarray, seed: int, *, was_stopped: bool,
                allow_escape: bool = True) -> Escape | None:
    """None when ``q0`` is valid; else an escape out of the inflation zones it is in
    (``robonav.planning.escape``). Refused ``stopped_unsafe`` (the arm is where the monitor stopped
    it) or ``start_in_collision`` when there is none."""
    if scene.is_valid(q0):
        return None
    escape = find_escape(scene, q0, seed) if allow_escape else None
    if escape is None:
        what = describe_violations(scene, q0)
        kind = FailureKind.STOPPED_UNSAFE if was_stopped else FailureKind.START_IN_COLLISION
        tail = " and no safe escape motion exists" if allow_escape else ""
        raise Refused(kind, f"the start configuration violates {what}{tail}")
    return escape


def _depth(slack_m: float) -> str:
    """How far a requirement is violated, in mm below 1 m and in m beyond."""
    d = -float(slack_m)
    return f"{d * 1000:.1f} mm" if d < 1.0 else f"{d:.3g} m"


def describe_violations(scene: PlanningScene, q: np.ndarray) -> str:
    """What ``q`` violates, in the units of each requirement: joints beyond their limits [rad],
    the inflation zones of obstacles, the floor and self clearances [mm, or m beyond 1 m]."""
    q = np.asarray(q, dtype=float)
    parts = []
    for k, slack in scene.violations(q):
        if k == "limits":
            lo, hi = scene.q_lower, scene.q_upper
            joints = [f"q{j + 1} = {q[j]:.4g} rad outside [{lo[j]:.4f}, {hi[j]:.4f}]" for j in range(len(q))
                      if not lo[j] <= q[j] <= hi[j]]
            parts.append("the joint limits (" + ("; ".join(joints) or f"{-slack:.4g} rad beyond") + ")")
        elif k == FLOOR_ID:
            parts.append(f"the floor clearance ({_depth(slack)} too close)")
        elif k == SELF_ID:
            parts.append(f"the self clearance between links ({_depth(slack)} too close)")
        else:
            parts.append(f"{k} ({_depth(slack)} inside its inflation zone)")
    return ", ".join(parts) or "uncertified"


def goal_configs(kin: Kinematics, scene: PlanningScene, position, quat_wxyz, q_from: np.ndarray, seed: int, *,
                 thorough: bool = True) -> GoalSelection:
    """The valid goal configurations (``robonav.planning.goals``); refused ``unreachable_goal`` (no
    IK solution) or ``goal_in_collision`` (every solution violates the scene)."""
    sel = select_goal_configs(kin, scene, position, quat_wxyz, q_from, seed, thorough=thorough)
    if not sel.reachable:
        raise Refused(FailureKind.UNREACHABLE_GOAL,
                      f"no IK solution reaches {np.round(position, 3).tolist()} m with the grasp orientation")
    if not sel.valid:
        raise Refused(FailureKind.GOAL_IN_COLLISION, f"every IK solution ({len(sel.solutions)}) for the goal violates "
                      f"the inflated scene (nearest: {sel.nearest_violation})")
    return sel


def plan_stats(res: PlanResult) -> dict:
    """The planner's statistics as recorded in ``TPEMOutcome.plan``."""
    return {"status": res.status, "planner": res.planner, "direct": res.direct, "seed_path_used": res.seeded,
            "goal_index": res.goal_index,
            "n_checked_states": res.n_checked_states, "checked_states_per_s": res.checked_states_per_s,
            "path_length_rad": res.path_length_rad, "waypoints": len(res.path), "min_clearance_m": res.min_clearance_m,
            "timings": dict(res.timings), "message": res.message}


def plan_path(q_from: np.ndarray, goals: Sequence[np.ndarray], scene: PlanningScene, *, planner: str,
              time_budget_s: float, seed: int, seed_path=None, max_checks: int | None = None) -> PlanResult:
    """A validated path from ``q_from`` to one of ``goals``; refused ``no_plan`` without one."""
    res = plan(q_from, goals, scene, time_budget=time_budget_s, seed=seed, planner=planner, seed_path=seed_path,
               max_checks=max_checks)
    if not res.ok:
        raise Refused(FailureKind.NO_PLAN, f"{planner}: {res.status}: {res.message}", plan_stats(res))
    return res


def retime(path: Sequence[np.ndarray], robot: RobotModel, velocity_scale: float, dt_s: float,
           scene: PlanningScene | None, *, blend_max_rad: float | None = None, stats: dict | None = None) -> TimedTrajectory:
    """TOPP-RA timing of ``path`` (corner blends checked against ``scene`` when given); refused
    ``no_plan`` when it fails."""
    kw = {} if blend_max_rad is None else {"blend_max_rad": blend_max_rad}
    try:
        return time_parameterize(path, robot, velocity_scale, dt_s=dt_s, scene=scene, **kw)
    except TimeParameterizationError as e:
        raise Refused(FailureKind.NO_PLAN, f"time parameterisation failed: {e}", stats) from None


def prediction(scene: PlanningScene, tracker, t0: float) -> ObstaclePrediction:
    """The tracked moving obstacles' constant-velocity prediction from time ``t0`` [s]."""
    idx = {o.id: i for i, o in enumerate(scene.obstacles)}
    moving = tracker.tracked()
    return ObstaclePrediction(t0_s=t0, positions0={idx[p.id]: np.asarray(p.position, dtype=float) for p in moving},
                              velocities={idx[p.id]: np.asarray(p.velocity, dtype=float) for p in moving})


@dataclass(frozen=True)
class Certificate:
    """The timed trajectory passed validation at every control step (``n_states`` checked);
    ``prediction_ok``: it also keeps clear of the moving obstacles' predicted motion."""

    n_states: int
    prediction_ok: bool


def certify(scene: PlanningScene, traj: TimedTrajectory, tracker, t_exec: float,
            stats: dict | None = None) -> Certificate:
    """Validate ``traj`` at every sample (and between them); refused ``no_plan`` if it fails."""
    rep = check_samples(scene, traj.q, traj.t)
    if not rep.ok:
        raise Refused(FailureKind.NO_PLAN, f"the timed trajectory failed validation at sample {rep.failed_index} "
                      f"({rep.reason})", stats)
    ok = True
    if tracker.has_moving:
        ok = check_samples(scene, traj.q, t_exec + traj.t, prediction(scene, tracker, t_exec)).ok
    return Certificate(n_states=rep.n_states, prediction_ok=ok)


def wait_for_passage(scene: PlanningScene, tracker, traj: TimedTrajectory, q0: np.ndarray,
                     t0: float, limits: Limits = DEFAULT_LIMITS) -> TimedTrajectory | None:
    """The shortest hold at ``q0`` (a multiple of ``WAIT_STEP_S``, at most ``limits.max_wait_s``)
    after which ``traj`` is certified under the moving obstacles' constant-velocity prediction,
    the hold itself included; None if there is none (the monitor then stops the arm and the
    agent replans)."""
    pred = prediction(scene, tracker, t0)
    for k in range(1, int(round(limits.max_wait_s / WAIT_STEP_S)) + 1):
        hold = hold_trajectory(q0, k * WAIT_STEP_S, traj)
        if not check_samples(scene, hold.q, t0 + hold.t, pred).ok:
            return None                 # standing still is not safe for that long: do not wait
        if check_samples(scene, traj.q, t0 + hold.duration_s + traj.t, pred).ok:
            return hold
    return None


# ----------------------------------------------------------------------------- motion
@dataclass(frozen=True)
class Segment:
    """One piece of motion: ``traj``, checked (and monitored) with the obstacles relaxed as in
    ``relax`` (an escape), then held for ``settle_s`` (None: the executor's default);
    ``revalidate=False``: obstacle updates do not re-check it (a hold)."""

    traj: TimedTrajectory
    relax: dict | None = None
    settle_s: float | None = None
    revalidate: bool = True


@dataclass
class Motion:
    """What ``run_motion`` executed: one result per segment that ran (in order) and the samples
    joined (``t`` [s], ``q`` (N, 7) [rad]; a later segment's first sample, the previous end, dropped)."""

    results: list[ExecutionResult] = field(default_factory=list)
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))

    @property
    def collided(self) -> bool:
        return any(r.collided for r in self.results)

    @property
    def stopped(self) -> bool:
        return any(r.stopped for r in self.results)

    @property
    def contacts(self) -> list:
        return [c for r in self.results for c in r.contacts]

    @property
    def min_true_clearance_m(self) -> float:
        return min((r.min_true_clearance_m for r in self.results), default=math.inf)

    @property
    def min_believed_clearance_m(self) -> float:
        return min((r.min_believed_clearance_m for r in self.results), default=math.inf)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0


def run_motion(world, segments: Sequence[Segment], scene: PlanningScene, tracker, *,
               stop_threshold_m: float, monitor_period_steps: int, control=None,
               conflict_horizon_s: float | None = None) -> Motion:
    """Execute ``segments`` in order in ``world``, each only if the previous one completed (``control``:
    the operator's :class:`~robonav.execution.control.RunControl`, or None; ``conflict_horizon_s``:
    see :func:`robonav.execution.executor.execute`)."""
    motion = Motion()
    T, Q = [], []
    for seg in segments:
        if motion.results and not motion.results[-1].completed:
            break
        kw = {} if seg.settle_s is None else {"settle_s": seg.settle_s}
        scene.relax(seg.relax)
        try:
            r = execute(world, seg.traj, scene, tracker, stop_threshold_m=stop_threshold_m,
                        monitor_period_steps=monitor_period_steps, revalidate=seg.revalidate, control=control,
                        conflict_horizon_s=conflict_horizon_s, **kw)
        finally:
            scene.relax(None)
        motion.results.append(r)
        T.append(r.t if not T else r.t[1:])
        Q.append(r.q if not Q else r.q[1:])
    if T:
        motion.t, motion.q = np.concatenate(T), np.concatenate(Q)
    return motion


def cancel_failure(motion: Motion) -> Failure | None:
    """The ``cancelled`` failure of a motion the operator cancelled (None: not cancelled)."""
    r = next((r for r in motion.results if r.stop_reason == CANCELLED), None)
    if r is None:
        return None
    return Failure(FailureKind.CANCELLED, f"{r.stop_detail}; braked along the path in {r.braking_s:.3f} s")


def judge(motion: Motion, reached_error_m: float, limits: Limits = DEFAULT_LIMITS) -> tuple[OutcomeStatus, Failure | None]:
    """How an executed call ended: a contact fails it, a monitor stop is ``stopped``, else the TCP's
    distance to the goal decides (``limits.reach_tolerance_m``)."""
    if motion.collided:
        return OutcomeStatus.FAILED, Failure(FailureKind.COLLISION, f"true contact during execution: {motion.contacts[:3]}")
    cancelled = cancel_failure(motion)
    if cancelled is not None:
        return OutcomeStatus.STOPPED, cancelled
    if motion.stopped:
        return OutcomeStatus.STOPPED, None
    if reached_error_m <= limits.reach_tolerance_m:
        return OutcomeStatus.REACHED, None
    return OutcomeStatus.FAILED, Failure(FailureKind.GOAL_NOT_REACHED,
                                         f"execution ended {reached_error_m * 1000:.1f} mm from the goal")
