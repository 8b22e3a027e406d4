"""TPEM: the agent's ``plan`` tool. Plan, validate, time-parameterise, execute with monitoring.

    TPEM(world, robot=None).plan_and_execute(primitives, goal, request) -> TPEMOutcome

One call = one plan decision, the stages of :mod:`robonav.tpem.stages` in order: the request is
checked (:func:`robonav.tpem.request.sanitize_request`); the planning scene inflates every
obstacle by sigma_i (d_safe from the request, never below the floor); the start is checked (an
escape out of an inflation zone if needed); IK goal configurations; planning with the requested
planner, simplification and validation (conservative advancement); time parameterisation
(TOPP-RA within the Gen3 limits times the velocity scale); validation of the timed trajectory at
every control step; execution in the simulator with the clearance monitor and the
moving-obstacle updates. Nothing is executed unless it was validated. When a moving obstacle is
predicted (constant velocity) to cross the validated trajectory, the arm holds its start until
the crossing has passed (at most ``Limits.max_wait_s``, the hold itself certified under the
prediction) instead of starting into a monitor stop.

Statuses (:class:`robonav.failures.OutcomeStatus`): ``refused`` (nothing executed; the failure
kind says why: ``unreachable_goal``, ``goal_in_collision``, ``start_in_collision``, ``no_plan``,
``stopped_unsafe``); ``stopped`` (the monitor brought the arm to rest on its path; the world keeps
the arm there and the next call plans from it); ``reached``; ``failed`` (executed, but a true
contact happened -- never expected -- or the TCP ended out of tolerance).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Sequence

import numpy as np

from robonav.execution.crossing import crossing_clear_s
from robonav.execution.perception_tracker import PARK_M, unseen_tracks
from robonav.execution.tracking import TRACK_ID_PREFIX, TRACKERS, TrueClearance, make_tracker
from robonav.failures import Failure, FailureKind, OutcomeStatus
from robonav.limits import DEFAULT_LIMITS, Limits
from robonav.planning.escape import Escape
from robonav.planning.goals import goal_pose
from robonav.planning.margins import SafetyMargins
from robonav.planning.planners import PlanResult
from robonav.planning.scene import PlanningScene, build_planning_scene
from robonav.planning.timing import TimedTrajectory, hold_trajectory, waypoint_count
from robonav.robot.kinematics import Kinematics
from robonav.robot.model import RobotModel, load_robot
from robonav.tpem.outcome import TPEMOutcome
from robonav.tpem.request import PlanRequest, sanitize_request
from robonav.tpem.stages import (Certificate, Motion, Refused, Segment, cancel_failure, certify, goal_configs, judge,
                                 plan_path, plan_stats, retime, run_motion, start_state, wait_for_passage)
from robonav.world.primitives import Primitive
from robonav.world.scene import GoalPose

#: settle time after an escape motion, before the planned motion starts [s]
ESCAPE_SETTLE_S = 0.05
#: a track faster than this counts as a moving obstacle [m/s]
MOVING_SPEED_MPS = 0.02


@dataclass(frozen=True)
class _Plan:
    """What the planning stages of one call produced: an escape out of an inflation zone (or None),
    the path, its timed trajectory and certificate, and a hold before it (or None)."""

    escape: Escape | None
    res: PlanResult
    traj: TimedTrajectory
    cert: Certificate
    wait: TimedTrajectory | None


def refusal_outcome(world, failure: Failure, request: PlanRequest, *, planning_time_s: float, timings: dict,
                    notes: list, scene: PlanningScene | None = None, plan: dict | None = None) -> TPEMOutcome:
    """The outcome of a call that executed nothing (true and believed clearance where the arm is)."""
    dmin, _ = TrueClearance(world).measure(kinematics=True)
    phi = scene.clearance(world.q) if scene is not None else float("nan")
    return TPEMOutcome(
        status=OutcomeStatus.REFUSED, failure=failure, planner=request.planner, planning_time_s=planning_time_s,
        execution_time_s=0.0, trajectory_points=0, path=[], executed_t=np.zeros(0), executed_q=np.zeros((0, 7)),
        collided=False, min_true_clearance_m=dmin, min_believed_clearance_m=phi, reached_error_m=None,
        stop_reason=None, timings=timings, request=request.to_dict(), adjustments=notes,
        sigma_m=scene.sigmas if scene is not None else {}, plan=plan or {}, stop_threshold_m=request.stop_threshold_m)


def motion_outcome(motion: Motion, status: OutcomeStatus, failure: Failure | None, request: PlanRequest, *,
                   planning_time_s: float, timings: dict, notes: list, scene: PlanningScene, path: list,
                   traj, reached_error_m: float, plan: dict, min_believed_extra_m: float = math.inf,
                   escaped: bool = False) -> TPEMOutcome:
    """The outcome of a call that executed ``motion`` (the planned ``traj`` along ``path``)."""
    last = motion.results[-1]
    stopped = status == OutcomeStatus.STOPPED
    return TPEMOutcome(
        status=status, failure=failure, planner=request.planner, planning_time_s=planning_time_s,
        execution_time_s=motion.duration_s, trajectory_points=waypoint_count(traj.duration_s), path=path,
        executed_t=motion.t, executed_q=motion.q, collided=motion.collided,
        min_true_clearance_m=float(motion.min_true_clearance_m),
        min_believed_clearance_m=float(min(motion.min_believed_clearance_m, min_believed_extra_m)),
        reached_error_m=reached_error_m, stop_reason=(last.stop_reason or None) if stopped else None, timings=timings,
        request=request.to_dict(), adjustments=notes, sigma_m=scene.sigmas, plan=plan,
        stop_detail=" / ".join(r.stop_detail for r in motion.results if r.stop_detail), contacts=motion.contacts,
        goal_config=path[-1] if path else None,
        trajectory={"duration_s": traj.duration_s, "time_optimal_s": traj.time_optimal_s,
                    "lower_bound_s": traj.lower_bound_s, "optimality_ratio": traj.optimality_ratio,
                    "velocity_scale": traj.velocity_scale, "blend_radii": traj.blend_radii},
        escaped=escaped,
        clearance_history={"t": [t for r in motion.results for t in r.phi_t],
                           "phi": [p for r in motion.results for p in r.phi]},
        stop_threshold_m=request.stop_threshold_m)


class TPEM:
    """Trajectory planning and execution on a :class:`SimWorld` (see the module docstring).

    ``monitor_rate_hz`` (>= 50) sets the clearance monitor; the moving obstacles are updated at
    ``tracker_rate_hz`` (>= 10, simulated time) by the ``tracker`` (``"perception"``: the fixed
    camera, :class:`robonav.execution.perception_tracker.PerceptionTracker`, whose background and
    tracks carry over from call to call; ``"oracle"``: the simulator's truth, an ablation).
    ``limits`` are enforced on every request; ``margins`` give the inflation's other terms.
    """

    def __init__(self, world, robot: RobotModel | None = None, *, monitor_rate_hz: float = 100.0,
                 tracker_rate_hz: float = 10.0, margins: SafetyMargins | None = None, limits: Limits = DEFAULT_LIMITS,
                 tracker: str = TRACKERS[0], control=None):
        if monitor_rate_hz < 50 or tracker_rate_hz < 10:
            raise ValueError("monitor_rate_hz must be >= 50 and tracker_rate_hz >= 10")
        if tracker not in TRACKERS:
            raise ValueError(f"tracker must be one of {TRACKERS}, got {tracker!r}")
        self.tracker_kind = tracker
        #: the operator's cancel and motion observer (robonav.execution.control.RunControl), or None
        self.control = control
        #: the tracker of the last call (its ``state`` is carried over to the next call's)
        self._last_tracker = None
        self.world = world
        self.robot = robot or load_robot()
        self.kin = Kinematics(self.robot)
        self.monitor_rate_hz = float(monitor_rate_hz)
        self.tracker_rate_hz = float(tracker_rate_hz)
        self.limits = limits
        self.base_margins = margins or SafetyMargins(limits=limits)
        self.last_outcome: TPEMOutcome | None = None
        #: where the last executed motion stopped (None: it did not stop); refusals do not change it
        self._stopped_q: np.ndarray | None = None

    def _monitor_steps(self, dt: float) -> int:
        return max(1, int(math.floor(1.0 / (self.monitor_rate_hz * dt))))

    def plan_and_execute(self, primitives: Sequence[Primitive], goal: GoalPose, request: PlanRequest) -> TPEMOutcome:
        """Plan to ``goal`` around ``primitives`` and execute in the world (see the module docstring)."""
        t_start = time.perf_counter()
        timings: dict[str, float] = {}
        req, notes = sanitize_request(request, self.limits)
        world = self.world
        was_stopped = self._stopped_q is not None and np.allclose(world.q, self._stopped_q, atol=1e-9)
        q0 = world.q
        pos, quat = goal_pose(goal)

        ts = time.perf_counter()
        tracker = make_tracker(self.tracker_kind, world, list(primitives), rate_hz=self.tracker_rate_hz,
                               horizon_s=self.base_margins.moving_horizon_s, state=self._tracker_state, seed=req.seed)
        self._last_tracker = tracker
        scene = build_planning_scene(tracker.primitives, self.robot, self.base_margins.with_d_safe(req.safety_margin_m))
        timings["scene"] = time.perf_counter() - ts
        stats: dict = {}
        try:
            out = self._plan_and_execute(scene, tracker, q0, pos, quat, req, notes, timings, t_start, was_stopped, stats)
        except Refused as r:
            timings["total"] = time.perf_counter() - t_start
            out = refusal_outcome(world, r.failure, req, planning_time_s=timings["total"], timings=timings, notes=notes,
                                  scene=scene, plan=dict(r.plan_stats or stats))
            out.plan["tracker"] = tracker.summary()
            self.last_outcome = out
            return out
        out.plan["tracker"] = tracker.summary()
        self.last_outcome = out
        self._stopped_q = world.q.copy() if out.status == OutcomeStatus.STOPPED else None
        return out

    def moving_obstacles(self) -> int:
        """How many moving obstacles the tracker follows now (perception: confirmed tracks faster than
        ``MOVING_SPEED_MPS``, and tracks held at rest unseen that were that fast when lost -- the arm may
        hide a mover that goes on; oracle: the moving objects it linked at the last call)."""
        st = self._tracker_state
        if st is not None:
            return sum(1 for tr in st.tracks
                       if max(float(np.hypot(*tr.velocity)), tr.lost_speed if tr.held else 0.0) > MOVING_SPEED_MPS)
        out = self.last_outcome
        return int(((out.plan or {}).get("tracker") or {}).get("tracks", 0)) if out is not None else 0

    def crossing_wait_s(self, goal_xyz) -> float | None:
        """Seconds until the moving obstacles the last call's tracker follows are predicted past the
        arm's corridor to ``goal_xyz`` (3,) [m] and to the tool where it stands
        (:func:`robonav.execution.crossing.crossing_clear_s`, each mover inflated as the base margins
        inflate it): 0.0 when none is in it; None when the crossing does not end within
        ``Limits.max_wait_s``, or no call has run a tracker yet."""
        tracker = self._last_tracker
        if tracker is None:
            return None
        tcp, _ = self.kin.fk(self.world.q)
        return crossing_clear_s(tracker.tracked(), np.asarray(goal_xyz, dtype=float)[:2], tcp[:2],
                                self.base_margins.sigma, self.limits.max_wait_s)

    def unseen_tracks(self) -> list[Primitive]:
        """The tracked objects no tracker frame has measured lately (perception tracker:
        :func:`robonav.execution.perception_tracker.unseen_tracks`; the arm may hide them), with the ids
        a refusal names them by; [] for the oracle."""
        st = self._tracker_state
        return [] if st is None else unseen_tracks(st, float(self.world.t_exec))

    @property
    def _tracker_state(self):
        """The perception tracker's state of the last call (None: no call yet, or the oracle)."""
        return getattr(self._last_tracker, "state", None)

    def moved_ids(self) -> set[str]:
        """Ids of the last call's primitives that its tracker moved (a perceived object it saw move, or
        whose place it saw empty once the object had gone): what perception holds of them is out of
        date (:meth:`robonav.perception.scene_map.SceneMap.forget`). The tracker's own objects
        (``track:...``: reserved slots, the oracle's additions) are not among them."""
        tracker = self._last_tracker
        if tracker is None:
            return set()
        return {pid for pid in tracker.links if not pid.startswith(TRACK_ID_PREFIX)}

    def tracked_ids(self) -> set[str]:
        """Ids of the last call's primitives its tracker follows now (perception: linked objects and
        slots in use, moving or not; oracle: the moving objects it linked)."""
        tracker = self._last_tracker
        if tracker is None:
            return set()
        return {pid for pid, tid in tracker.links.items() if tid != 0}     # 0: a parked slot

    def hold(self, primitives: Sequence[Primitive], duration_s: float) -> TPEMOutcome:
        """Hold the arm where it is for ``duration_s`` [s] (clamped to (0, ``Limits.max_wait_s``]) of
        simulated time: the moving obstacles move, the tracker runs at its rate and the clearance
        monitor watches (a standing arm cannot stop further; a monitor alarm is recorded as a stop).
        The outcome reports what happened (``reached`` = the hold ran to its end, no contact)."""
        t_start = time.perf_counter()
        world = self.world
        duration = min(max(float(duration_s), world.model.opt.timestep), self.limits.max_wait_s)
        req = PlanRequest(planner="hold", velocity_scale=self.limits.velocity_scale_range[0],
                          safety_margin_m=self.limits.margin_floor_m)
        tracker = make_tracker(self.tracker_kind, world, list(primitives), rate_hz=self.tracker_rate_hz,
                               horizon_s=self.base_margins.moving_horizon_s, state=self._tracker_state, seed=0)
        self._last_tracker = tracker
        scene = build_planning_scene(tracker.primitives, self.robot, self.base_margins)
        dt = float(world.model.opt.timestep)
        like = SimpleNamespace(dt_s=dt, v_limit=self.robot.v_max, a_limit=self.robot.a_max, velocity_scale=1.0)
        traj = hold_trajectory(world.q, duration, like)
        motion = run_motion(world, [Segment(traj, settle_s=0.0, revalidate=False)], scene, tracker, stop_threshold_m=-math.inf,
                            monitor_period_steps=self._monitor_steps(dt), control=self.control)
        status = OutcomeStatus.FAILED if motion.collided else OutcomeStatus.REACHED
        failure = Failure(FailureKind.COLLISION, f"true contact while holding: {motion.contacts[:3]}") \
            if motion.collided else None
        if failure is None and cancel_failure(motion) is not None:
            status, failure = OutcomeStatus.STOPPED, cancel_failure(motion)
        timings = {"total": time.perf_counter() - t_start}
        out = motion_outcome(motion, status, failure, req, planning_time_s=0.0, timings=timings, notes=[], scene=scene,
                             path=[world.q], traj=traj, reached_error_m=0.0, plan={"hold_s": duration})
        out.plan["tracker"] = tracker.summary()
        self._stopped_q = world.q.copy() if self._stopped_q is not None else None
        return out

    def _plan(self, scene, tracker, q0, pos, quat, req: PlanRequest, timings, was_stopped, stats) -> _Plan:
        """Start, goal, path, timing and certification on ``scene`` as it stands (raises Refused)."""
        world = self.world
        ts = time.perf_counter()
        try:
            escape = start_state(scene, q0, req.seed, was_stopped=was_stopped)
        finally:
            timings["start"] = timings.get("start", 0.0) + time.perf_counter() - ts
        q_plan = escape.q_end if escape is not None else q0

        ts = time.perf_counter()
        try:
            goals = goal_configs(self.kin, scene, pos, quat, q_plan, req.seed)
        finally:
            timings["ik"] = timings.get("ik", 0.0) + time.perf_counter() - ts

        res = plan_path(q_plan, goals.valid, scene, planner=req.planner, time_budget_s=req.time_budget_s, seed=req.seed,
                        seed_path=req.seed_path, max_checks=req.max_checks)
        timings["plan"] = timings.get("plan", 0.0) + res.planning_time_s
        stats.update(plan_stats(res))

        ts = time.perf_counter()
        dt = float(world.model.opt.timestep)
        try:
            traj = retime(res.path, self.robot, req.velocity_scale, dt, scene, stats=stats)
        finally:
            timings["timing"] = timings.get("timing", 0.0) + time.perf_counter() - ts
        ts = time.perf_counter()
        try:
            cert = certify(scene, traj, tracker, world.t_exec, stats=stats)
        finally:
            timings["validate_trajectory"] = timings.get("validate_trajectory", 0.0) + time.perf_counter() - ts
        stats["trajectory_states_checked"] = cert.n_states
        stats["predicted_conflict"] = not cert.prediction_ok
        wait = None
        if not cert.prediction_ok and escape is None:
            # a moving obstacle is predicted to cross the trajectory: wait for it to pass if standing
            # still meanwhile and starting later are both certified under the prediction
            ts = time.perf_counter()
            wait = wait_for_passage(scene, tracker, traj, q0, world.t_exec, self.limits)
            timings["wait_search"] = timings.get("wait_search", 0.0) + time.perf_counter() - ts
            stats["wait_s"] = None if wait is None else wait.duration_s
        return _Plan(escape, res, traj, cert, wait)

    def _scheduled(self, scene, tracker, q0, pos, quat, req: PlanRequest, timings, was_stopped, stats) -> _Plan | None:
        """The path planned around the static scene alone (the moving obstacles set aside), kept
        only if its timed trajectory -- after a hold, if needed -- is certified under the movers'
        predicted motion: a goal or a way that a mover only crosses is judged by what will be there
        when the arm gets there. None when there is no mover or no such plan."""
        idx = {o.id: i for i, o in enumerate(scene.obstacles)}
        movers = {idx[p.id]: np.asarray(p.position, dtype=float) for p in tracker.tracked()
                  if p.id in idx and p.speed > MOVING_SPEED_MPS}
        if not movers:
            return None
        own: dict = {}
        scene.set_obstacle_positions({i: PARK_M for i in movers})   # set aside, as the tracker parks
        try:
            # start, goal and path against the static scene; certification moves the movers back
            # to their predicted positions (and leaves them where they are now)
            plan = self._plan(scene, tracker, q0, pos, quat, req, timings, was_stopped, own)
        except Refused as r:
            stats["scheduled"] = {"ok": False, "refused": r.failure.kind.value}
            return None
        finally:
            scene.set_obstacle_positions(movers)
        if not (plan.cert.prediction_ok or plan.wait is not None):
            stats["scheduled"] = {"ok": False, "refused": "predicted_conflict"}
            return None
        stats.update(own)
        stats["scheduled"] = {"ok": True, "movers": len(movers)}
        return plan

    def _plan_and_execute(self, scene, tracker, q0, pos, quat, req: PlanRequest, notes, timings, t_start, was_stopped,
                          stats) -> TPEMOutcome:
        world = self.world
        plan = self._scheduled(scene, tracker, q0, pos, quat, req, timings, was_stopped, stats)
        if plan is None:
            plan = self._plan(scene, tracker, q0, pos, quat, req, timings, was_stopped, stats)
        escape, res, traj, wait = plan.escape, plan.res, plan.traj, plan.wait
        dt = float(world.model.opt.timestep)
        planning_time = time.perf_counter() - t_start

        # --- execute (escape first, if the start was inside an inflation zone)
        segments, path_exec = [], list(res.path)
        if escape is not None:
            scene.relax(escape.relax)     # the escape is timed (its blends checked) as it will be executed
            try:
                esc = retime([q0, escape.q_end], self.robot, req.velocity_scale, dt, scene, stats=stats)
            finally:
                scene.relax(None)
            segments.append(Segment(esc, relax=escape.relax, settle_s=ESCAPE_SETTLE_S))
            path_exec = [q0] + path_exec
        if wait is not None:
            segments.append(Segment(wait, settle_s=0.0))
        segments.append(Segment(traj))
        ts = time.perf_counter()
        # planned and certified against the full inflation; executed with the tracked obstacles'
        # hysteresis, so the tracker's next estimates do not stop a path that grazes one
        scene.set_hysteresis(self.limits.track_hysteresis_m)
        try:
            motion = run_motion(world, segments, scene, tracker, stop_threshold_m=req.stop_threshold_m,
                                monitor_period_steps=self._monitor_steps(dt), control=self.control,
                                conflict_horizon_s=self.limits.conflict_horizon_s)
        finally:
            scene.set_hysteresis(0.0)
        stats["deferred_conflicts"] = sum(r.n_deferred_conflicts for r in motion.results)
        if escape is not None and motion.results[0].completed:
            stats["escape_end_error_rad"] = float(np.max(np.abs(motion.results[0].q[-1] - res.path[0])))
        timings["execute"] = time.perf_counter() - ts
        timings["total"] = time.perf_counter() - t_start

        tcp, _ = self.kin.fk(world.q)
        err = float(np.linalg.norm(tcp - pos))
        status, failure = judge(motion, err, self.limits)
        return motion_outcome(motion, status, failure, req, planning_time_s=planning_time, timings=timings, notes=notes,
                              scene=scene, path=path_exec, traj=traj, reached_error_m=err, plan=stats,
                              min_believed_extra_m=res.min_clearance_m, escaped=escape is not None)

