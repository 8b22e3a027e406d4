"""Run a timed trajectory in the simulator with the clearance monitor, and stop safely.

Control: one physics step per trajectory sample (500 Hz for MuJoCo's 2 ms step). Each step
commands the next sample's position and velocity; the velocity reference carries a position
feedback term ``POSITION_GAIN * (q_ref - q)`` (the Gen3's low-level controller closes its
position loop in the same way; it also makes tracking independent of the position servos' gain).

Monitoring, with the *believed* obstacles (the planning scene, moving ones updated):

* every ``monitor_period_steps`` (100 Hz default): phi = min_i d_i - sigma_i at the measured arm;
  stop when phi < ``stop_threshold_m`` (default ``Limits.stop_threshold_m`` = -5 mm: the robot entered the inflated zone by
  more than the tracking error allows);
* every obstacle update (``tracker.rate_hz``, 10 Hz of simulated time; the camera-based
  :class:`robonav.execution.perception_tracker.PerceptionTracker` by default, the simulator's truth
  with ``OracleObstacleTracker``): the moving obstacles move to their new estimates (sigma_i
  follows their speed and uncertainty) and the remaining trajectory is re-validated with the
  obstacles predicted along their velocity; stop if it became invalid. With ``conflict_horizon_s``
  set (TPEM passes ``Limits.conflict_horizon_s``, 2 s), only a predicted conflict the arm would
  reach within that much time of now stops it: one farther ahead is re-judged at the next updates
  (10 per second), when the estimate is better (a new track's velocity is unknown at first), and
  stops the arm once it comes within the horizon -- longer than the update period plus the worst
  braking time (0.9 s), so the arm is at rest before it gets there. The deferrals are counted
  (``n_deferred_conflicts``). None (the default): any conflict on the remaining path stops. The
  tracker keeps running while the arm brakes and settles (estimates only, no decision).

A stop decelerates *along the planned path* (the same certified geometry) as hard as the full
Gen3 acceleration limits allow, then holds. Truth is recorded separately: contacts with the real
objects and the floor (MuJoCo), and the exact true minimum clearance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robonav.execution.control import CANCELLED, RunControl
from robonav.execution.tracking import TrueClearance
from robonav.limits import DEFAULT_LIMITS
from robonav.planning.scene import PlanningScene
from robonav.planning.timing import TimedTrajectory
from robonav.planning.validation import ObstaclePrediction, check_samples

#: Position feedback in the velocity reference [1/s].
POSITION_GAIN = 40.0
#: Hold at the end (or after a stop) for this long [s] so the arm settles.
SETTLE_S = 0.1


@dataclass
class ExecutionResult:
    """What happened in the simulator.

    Attributes:
        t: (N,) execution clock [s] (``SimWorld.t_exec``); q: (N, 7) measured joints [rad], one
            row per control step, the first row the state before the first step.
        completed: the trajectory ran to its end; stopped: a stop was triggered.
        stop_reason: "" or "clearance" (phi < threshold) or "path_invalid" (update invalidated the
            remaining path) or "cancelled" (the operator's cancel, ``RunControl``); stop_detail: text.
        collided: any true contact (robot vs real objects or floor); contacts: first few of them.
        min_true_clearance_m: exact smallest robot-to-real-object distance (capped at 0.10 m).
        min_believed_clearance_m: smallest phi (to the inflated believed obstacles) at the monitor.
        n_monitor_checks, n_obstacle_updates: how often each ran.
        n_deferred_conflicts: obstacle updates that predicted a conflict beyond
            ``conflict_horizon_s`` and so did not stop the arm (re-judged at the next update).
    """

    t: np.ndarray
    q: np.ndarray
    completed: bool
    stopped: bool
    stop_reason: str = ""
    stop_detail: str = ""
    collided: bool = False
    contacts: list = field(default_factory=list)
    min_true_clearance_m: float = 0.10
    closest_object: str | None = None
    min_believed_clearance_m: float = float("inf")
    n_monitor_checks: int = 0
    n_obstacle_updates: int = 0
    n_deferred_conflicts: int = 0
    stop_index: int | None = None
    braking_s: float = 0.0
    phi_t: list = field(default_factory=list)      # monitor times [s] ...
    phi: list = field(default_factory=list)        # ... and phi there [m]


def _braking_profile(traj: TimedTrajectory, k: int, a_max: np.ndarray, dt: float):
    """Path-following braking from sample k: list of (q, qd) references, one per control step."""
    sec = int(traj.section[k])
    path = traj.sections[sec] if traj.sections else None
    if path is None:
        return []
    s, sd = float(traj.s[k]), float(traj.sd[k])
    L = path.length
    out = []
    for _ in range(20000):
        if sd <= 1e-9 or s >= L:
            break
        d1 = path(s, 1)
        d2 = path(s, 2)
        lo, hi = -np.inf, np.inf
        for j in range(len(d1)):
            c = d2[j] * sd * sd
            if abs(d1[j]) < 1e-9:
                continue
            a = (-a_max[j] - c) / d1[j]
            b = (a_max[j] - c) / d1[j]
            if d1[j] < 0:
                a, b = b, a
            lo, hi = max(lo, a), min(hi, b)
        sdd = lo if lo <= hi else 0.5 * (lo + hi)
        sdd = min(sdd, 0.0) if np.isfinite(sdd) else -float(np.min(a_max))
        sd_new = max(0.0, sd + sdd * dt)
        s = min(L, s + 0.5 * (sd + sd_new) * dt)
        sd = sd_new
        out.append((path(s, 0), path(s, 1) * sd))
    return out


class _NoPhantomContacts:
    """Zero the object geoms' collision margins while TPEM steps the world, restore them after.

    With MuJoCo 4.0.1 a contact inside a geom's margin is *active* whatever its ``gap`` (measured:
    ``includemargin == margin``), so the world's 10 cm reporting margin on the objects pushes the
    arm away from anything within 10 cm. During execution TPEM measures true clearance with
    ``mj_geomDistance`` instead and lets only real penetrations into the solver; afterwards the
    margins (and the world's contact list) are as before.
    """

    def __init__(self, world):
        self.world = world
        self.geoms = [g for gs in getattr(world, "object_collision_geoms", {}).values() for g in gs]

    def __enter__(self):
        m = self.world.model
        self.saved = m.geom_margin[self.geoms].copy()
        m.geom_margin[self.geoms] = 0.0
        return self

    def __exit__(self, *exc):
        self.world.model.geom_margin[self.geoms] = self.saved
        self.world.forward()
        return False


def execute(world, traj: TimedTrajectory, scene: PlanningScene, tracker=None,
            stop_threshold_m: float = DEFAULT_LIMITS.stop_threshold_m, monitor_period_steps: int = 5,
            position_gain: float = POSITION_GAIN, a_stop: np.ndarray | None = None,
            settle_s: float = SETTLE_S, revalidate: bool = True, control: RunControl | None = None,
            conflict_horizon_s: float | None = None) -> ExecutionResult:
    """Execute ``traj`` (sampled at the world's timestep) in ``world``; see module doc. ``tracker``: a
    ``PerceptionTracker`` / ``OracleObstacleTracker`` (``robonav.execution.tracking.make_tracker``) or None;
    ``revalidate=False``: obstacle updates do not re-check the remaining motion (a hold: a standing
    arm has nothing to stop); ``control``: the operator's cancel and motion observer
    (:mod:`robonav.execution.control`; a cancel stops like a monitor stop, braking along the path);
    ``conflict_horizon_s`` [s]: an update's predicted conflict stops the arm only if it lies within
    this much time ahead (None: anywhere on the remaining path; see the module docstring)."""
    with _NoPhantomContacts(world):
        return _execute(world, traj, scene, tracker, stop_threshold_m, monitor_period_steps, position_gain,
                        a_stop, settle_s, revalidate, control, conflict_horizon_s)


def _execute(world, traj, scene, tracker, stop_threshold_m, monitor_period_steps, position_gain, a_stop, settle_s,
             revalidate=True, control=None, conflict_horizon_s=None):
    m = world.model
    dt = float(m.opt.timestep)
    if abs(traj.dt_s - dt) > 1e-9:
        raise ValueError(f"trajectory sampled at {traj.dt_s} s, world steps {dt} s")
    a_stop = np.asarray(a_stop if a_stop is not None else scene.robot.a_max, dtype=float)
    truth = TrueClearance(world)
    T = [world.t_exec]
    Q = [world.q]
    res = ExecutionResult(t=np.zeros(0), q=np.zeros((0, 7)), completed=False, stopped=False)
    update_steps = max(1, int(round((tracker.period_s if tracker and tracker.has_moving else 1e9) / dt))) \
        if tracker is not None and tracker.has_moving else None
    idx_of = {o.id: i for i, o in enumerate(scene.obstacles)}

    def record_truth():
        dmin, who = truth.measure(kinematics=True)
        if dmin < res.min_true_clearance_m:
            res.min_true_clearance_m, res.closest_object = dmin, who
        bad = [c for c in world.robot_object_contacts() if c.distance_m < 0] + world.floor_contacts()
        if dmin < 0 and not bad:
            bad = [f"{who} ({dmin * 1000:.1f} mm)"]
        if bad:
            res.collided = True
            if len(res.contacts) < 10:
                res.contacts.extend(str(c) for c in bad[: 10 - len(res.contacts)])

    steps = [0]

    def obstacle_update():
        moved = tracker.update()
        res.n_obstacle_updates += 1
        scene.update_obstacles(moved)
        if control is not None:
            control.tracks_update(world.t_exec, moved)
        return moved

    def step_to(q_ref, qd_ref, track: bool = False):
        q = world.q
        world.step(q_ref, qd_ref + position_gain * (q_ref - q))
        T.append(world.t_exec)
        Q.append(world.q)
        record_truth()
        steps[0] += 1
        if control is not None:
            control.motion_step(steps[0], world.t_exec, world.q)
        if track and update_steps is not None and steps[0] % update_steps == 0:
            obstacle_update()

    N = len(traj.t)
    k = 0
    stop_at = None
    if control is not None:
        control.motion_start(world.t_exec)
    while k < N - 1:
        step_to(traj.q[k + 1], traj.qd[k + 1])
        k += 1
        if control is not None and control.cancelled:
            res.stopped, res.stop_reason = True, CANCELLED
            res.stop_detail = f"cancelled by the operator at t = {world.t_exec:.3f} s"
            stop_at = k
            break
        if k % monitor_period_steps == 0:
            phi = scene.clearance(world.q)
            res.n_monitor_checks += 1
            res.min_believed_clearance_m = min(res.min_believed_clearance_m, phi)
            res.phi_t.append(world.t_exec)
            res.phi.append(phi)
            if phi < stop_threshold_m:
                res.stopped, res.stop_reason = True, "clearance"
                res.stop_detail = f"phi = {phi * 1000:.1f} mm < {stop_threshold_m * 1000:.1f} mm at t = {world.t_exec:.3f} s"
                stop_at = k
                break
        if update_steps is not None and steps[0] % update_steps == 0:
            moved = obstacle_update()
            if not revalidate:
                continue
            pred = ObstaclePrediction(
                t0_s=world.t_exec,
                positions0={idx_of[p.id]: np.asarray(p.position, dtype=float) for p in moved},
                velocities={idx_of[p.id]: np.asarray(p.velocity, dtype=float) for p in moved})
            times = world.t_exec + (traj.t - traj.t[k])
            rep = check_samples(scene, traj.q, times, pred, start=k)
            if not rep.ok and conflict_horizon_s is not None and rep.failed_index is not None \
                    and times[rep.failed_index] - world.t_exec > conflict_horizon_s:
                res.n_deferred_conflicts += 1     # everything before it is valid: re-judged at the next update
                continue
            if not rep.ok:
                res.stopped, res.stop_reason = True, "path_invalid"
                res.stop_detail = (f"remaining path invalid after an obstacle update at t = {world.t_exec:.3f} s "
                                   f"({rep.reason} at sample {rep.failed_index})")
                stop_at = k
                break
    if stop_at is not None:
        res.stop_index = stop_at
        t_b = world.t_exec
        hold = traj.q[stop_at]
        for q_ref, qd_ref in _braking_profile(traj, stop_at, a_stop, dt):
            step_to(q_ref, qd_ref, track=True)
            hold = q_ref
            phi = scene.clearance(world.q)
            res.min_believed_clearance_m = min(res.min_believed_clearance_m, phi)
        res.braking_s = world.t_exec - t_b
        # then hold the last braking reference: a point of the certified path
    else:
        res.completed = True
        hold = traj.q[-1]
    for _ in range(max(0, int(round(settle_s / dt)))):
        step_to(hold, np.zeros(7), track=True)
    if control is not None:
        control.motion_step(steps[0], world.t_exec, world.q, last=True)
    res.t = np.asarray(T)
    res.q = np.asarray(Q)
    return res
