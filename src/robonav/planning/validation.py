"""Validation with a guarantee: conservative advancement (CA) on exact clearances.

MuJoCo/MoveIt-style checking samples an edge at a fixed joint resolution and can step over a
thin obstacle. Here a motion is accepted only if *every* configuration on it is valid:

    At a checked configuration q, every pair (robot geom, obstacle / floor / other robot geom)
    has slack e = distance - requirement >= 0 (exact, see :mod:`robonav.planning.scene`); a pair
    farther than the look-ahead L has e >= L. Along a straight joint segment q(s) = qa + s (qb - qa),
    s in [0, 1], a point of robot link k moves at most  s * sum_{j<=k} R[j, k] |qb_j - qa_j|  (and
    relative to link a < b at most  s * sum_{a<j<=b} R[j, b] |dq_j|), see :class:`LeverArms`.
    Distances between sets change no faster than their points move, so the pair stays valid for
    ds <= e / rate_pair. CA steps s by  ds = min( L / max rate, min over reported pairs e / rate_pair )
    from s = 0 until it reaches the interval certified from the end state s = 1.

The guarantee: an accepted segment keeps distance >= sigma_i to every obstacle (and the floor and
self requirements) at every s in [0, 1], not only at the checked states. A 1 cm wall inflated by
sigma_i >= 2 cm is a 5 cm thick forbidden slab; no accepted motion crosses it, whatever the joint
step. When the certified Cartesian advance falls below ``MIN_ADVANCE_M`` (the robot grazes the
inflated surface) the motion is rejected: CA never accepts what it cannot certify.

The same bound certifies timed trajectories sampled at the control rate (linear interpolation
between samples, which is what the controller tracks): :func:`check_samples` jumps over as many
samples as the slack allows, using prefix sums of the per-pair travel bound, and can move the
obstacles along their predicted (constant-velocity) paths, adding their speed to the bound.
"""

from __future__ import annotations

from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from typing import Callable, Sequence

import numpy as np

from robonav.planning.scene import FLOOR_ID, SELF_ID, PlanningScene

#: CA rejects a motion when it cannot certify at least this much Cartesian travel [m] per step
#: (validation). Planning uses ``PLANNING_MIN_ADVANCE_M``: a motion that grazes the inflated
#: surface closer than that is rejected early, which bounds the cost of a motion to
#: (travel bound) / PLANNING_MIN_ADVANCE_M states; validation then certifies it with the finer one.
MIN_ADVANCE_M = 1e-4
PLANNING_MIN_ADVANCE_M = 2e-3
#: CA gives up on a single motion after this many states (it then rejects it).
MAX_STATES_PER_MOTION = 20000
#: Near a segment end the uncertified threshold shrinks to this fraction of the travel left to the
#: end (see :func:`check_segment`), never below ``MIN_ADVANCE_M``.
APPROACH_FRACTION = 0.1
#: the reason of a state no certificate covers (conservative advancement stagnated, or gave up)
UNCERTIFIED = "uncertified"


@dataclass(frozen=True)
class ValidationReport:
    """Result of validating a path or a trajectory.

    Attributes:
        ok: every configuration on it (continuously) satisfies every requirement.
        n_states: states evaluated (collision passes).
        min_slack_m: smallest distance-minus-requirement seen at a checked state [m] (any pair,
            capped at the look-ahead).
        min_clearance_m: smallest phi = d_i - sigma_i over obstacles at a checked state [m] (the
            believed clearance to the inflated obstacles; capped at the look-ahead).
        failed_index: index of the segment / sample where validation failed (None if ok).
        failed_q: the configuration where it failed (None if ok).
        reason: what failed (an obstacle id, "floor", "self", "limits", ``UNCERTIFIED``), "" if ok.
    """

    ok: bool
    n_states: int
    min_slack_m: float
    min_clearance_m: float
    failed_index: int | None = None
    failed_q: np.ndarray | None = None
    reason: str = ""

    def __bool__(self) -> bool:
        return self.ok


@dataclass
class _Tally:
    n: int = 0
    min_slack: float = float("inf")
    min_clear: float = float("inf")
    reason: str = ""
    bad_q: np.ndarray | None = None

    def take(self, scene: PlanningScene, r, q) -> float:
        """Record one evaluation; returns its min slack (lookahead if nothing was reported)."""
        self.n += 1
        la = scene.lookahead_m
        if r is None:
            self.min_slack = min(self.min_slack, la)
            self.min_clear = min(self.min_clear, la)
            return la
        slack, _, obstacle = r
        ms = min(slack)
        self.min_slack = min(self.min_slack, ms, la)
        for s, o in zip(slack, obstacle):
            if o >= 0 and s < self.min_clear:
                self.min_clear = s
        if ms < 0 and not self.reason:
            k = slack.index(ms)
            o = obstacle[k]
            self.reason = scene.obstacles[o].id if o >= 0 else (FLOOR_ID if o == -2 else SELF_ID)
            self.bad_q = np.array(q, dtype=float)
        return ms

    def report(self, ok: bool, scene: PlanningScene, index: int | None = None, q=None, reason: str = "") -> ValidationReport:
        la = scene.lookahead_m
        return ValidationReport(
            ok=ok, n_states=self.n,
            min_slack_m=float(min(self.min_slack, la)) if self.n else la,
            min_clearance_m=float(min(self.min_clear, la)) if self.n else la,
            failed_index=None if ok else index,
            failed_q=None if ok else (self.bad_q if self.bad_q is not None else (None if q is None else np.asarray(q, dtype=float))),
            reason="" if ok else (reason or self.reason or UNCERTIFIED))


class CertifiedSegments:
    """Segments :func:`check_segment` certified while recording on a scene, with the smallest slack
    and obstacle clearance seen at their checked states: :func:`validate_path` does not certify
    them again (same scene, nothing moved: the log is dropped when the scene changes).

    Keys are the exact bytes of both end configurations, so only the very segment that was
    certified is skipped."""

    def __init__(self):
        self.segments: dict[tuple[bytes, bytes], tuple[float, float]] = {}

    @contextmanager
    def recording(self, scene: PlanningScene):
        prev = scene.certified_log
        scene.certified_log = self.segments
        try:
            yield self
        finally:
            scene.certified_log = prev

    def get(self, qa: np.ndarray, qb: np.ndarray) -> tuple[float, float] | None:
        return self.segments.get((qa.tobytes(), qb.tobytes()))


def _step(r, rates: list, rmax: float, la: float) -> tuple[float, float]:
    """(min slack, certified parameter step) for one evaluation under per-code ``rates``
    (a zero-length segment, ``rmax`` = 0: the whole parameter range)."""
    ds = la / rmax if rmax > 0.0 else float("inf")
    if r is None:
        return la, ds
    ms = la
    for s, c in zip(r[0], r[1]):
        if s < ms:
            ms = s
        rc = rates[c]
        if rc > 0.0:
            v = s / rc
            if v < ds:
                ds = v
    return ms, ds


class _Segment:
    """A straight joint segment qa -> qb under CA: per-pair travel rates [m per unit parameter]
    and the evaluation of states on it (``radius``: the parameter half-width a state certifies)."""

    __slots__ = ("scene", "qa", "qb", "dq", "rates", "rmax", "la", "ev", "tally")

    def __init__(self, scene: PlanningScene, qa: np.ndarray, qb: np.ndarray, tally: _Tally | None, extra_rate: float = 0.0):
        self.scene, self.qa, self.qb, self.tally = scene, qa, qb, tally
        self.dq = qb - qa
        rates_v = scene.levers.rates(np.abs(self.dq)) + extra_rate
        self.rmax = float(rates_v.max())
        self.rates = rates_v.tolist()
        self.la = scene.lookahead_m
        self.ev = partial(scene.certificate, fail_fast=True)     # a violation rejects the segment anyway

    def radius(self, r, q) -> float | None:
        """Certified half-width around a state with evaluation ``r`` (None: it violates a requirement)."""
        if self.tally is not None:
            self.tally.take(self.scene, r, q)
        ms, ds = _step(r, self.rates, self.rmax, self.la)
        return None if ms < 0.0 else ds

    def at(self, s: float) -> np.ndarray:
        return self.qa + s * self.dq

    def cover(self, gaps: deque, min_adv: float, n0: int = 0, provisional_half: float = 0.0,
              certified: list | None = None) -> bool:
        """Evaluate the middle of each parameter gap until all are covered (coarse to fine).

        Certify mode (``provisional_half`` = 0): False on a violation or an uncertified state (see
        :func:`check_segment`). Scan mode (``provisional_half`` > 0): a state covers at least
        ``provisional_half`` on each side, small certificates are not refused, and the certified
        intervals ``(s - ds, s + ds)`` are appended to ``certified``; False only on a violation."""
        rmax = self.rmax
        tally = self.tally
        n = n0
        while gaps:
            lo, hi = gaps.popleft()
            s = 0.5 * (lo + hi)
            q = self.at(s)
            ds = self.radius(self.ev(q), q)
            if ds is None:
                return False
            n += 1
            if provisional_half > 0.0:
                certified.append((s - ds, s + ds))
                ds = max(ds, provisional_half)
            else:
                travel = ds * rmax
                if travel < min_adv:
                    to_end = min(s, 1.0 - s) * rmax
                    if travel < max(MIN_ADVANCE_M, APPROACH_FRACTION * to_end) or to_end * APPROACH_FRACTION >= min_adv:
                        if tally is not None and not tally.reason:
                            tally.reason, tally.bad_q = UNCERTIFIED, q
                        return False
            if n > MAX_STATES_PER_MOTION:
                if tally is not None and not tally.reason:
                    tally.reason, tally.bad_q = UNCERTIFIED, q
                return False
            if lo < s - ds:
                gaps.append((lo, s - ds))
            if s + ds < hi:
                gaps.append((s + ds, hi))
        return True


def _limits_ok(scene: PlanningScene, qa: np.ndarray, qb: np.ndarray, tally: _Tally | None) -> bool:
    if scene.within_limits(qa) and scene.within_limits(qb):
        return True
    if tally is not None and not tally.reason:
        tally.reason = "limits"
        tally.bad_q = qa if not scene.within_limits(qa) else qb
    return False


def check_segment(scene: PlanningScene, qa: np.ndarray, qb: np.ndarray, tally: _Tally | None = None,
                  speed_bound_mps: float = 0.0, duration_s: float = 0.0) -> bool:
    """True iff the straight joint segment qa -> qb is valid at every point (CA, see module doc).

    ``speed_bound_mps`` * ``duration_s``: extra travel of the obstacles during the segment (for
    timed checks against moving obstacles); 0 for geometric paths.

    Order (coarse to fine): the end state, the start state, then the middle of the largest part
    of the segment not yet certified, and so on; every evaluated state certifies the parameter
    interval ``[s - ds, s + ds]`` on *both* sides of it (the travel bound does not depend on the
    direction). A blocked segment is usually rejected after a few states, and a state's certificate
    is used twice as far as by a one-directional sweep.

    Rejection as uncertified (see ``MIN_ADVANCE_M``): a state whose certified travel is below the
    scene's ``min_advance_m``, except closer to a segment end than ``min_advance_m /
    APPROACH_FRACTION`` of travel, where the threshold is ``APPROACH_FRACTION`` times the travel
    left to the end (never below ``MIN_ADVANCE_M``): a motion into (or out of) a configuration with
    little slack, such as a tight goal, is certified by states that close in on it geometrically.
    """
    qa = np.asarray(qa, dtype=float)
    qb = np.asarray(qb, dtype=float)
    if not _limits_ok(scene, qa, qb, tally):
        return False
    log = scene.certified_log if speed_bound_mps * duration_s == 0.0 else None
    if log is not None and tally is None:
        tally = _Tally()          # the log keeps the smallest slack / clearance of what it certifies
    if speed_bound_mps * duration_s == 0.0:
        # cheap yes/no probes inside the segment first: most rejected segments fail at one of them
        dq = qb - qa
        for frac in SEGMENT_PROBES:
            q = qa + frac * dq
            if scene.quick_violation(q):
                if tally is not None:
                    tally.take(scene, scene.certificate(q, True), q)      # what it violates, for the report
                return False
    seg = _Segment(scene, qa, qb, tally, speed_bound_mps * duration_s)
    if seg.rmax <= 0.0:
        return seg.radius(seg.ev(qa), qa) is not None
    db = seg.radius(seg.ev(qb), qb)
    if db is None:
        return False
    da = seg.radius(seg.ev(qa), qa)
    if da is None:
        return False
    gaps = deque([(da, 1.0 - db)] if da < 1.0 - db else [])
    if not seg.cover(gaps, scene.min_advance_m, n0=2):
        return False
    _log(log, qa, qb, tally, seg.la)
    return True


#: Parameters probed yes/no (:meth:`PlanningScene.quick_violation`) before a scan's certificates.
QUICK_PROBES = (1.0, 0.5, 0.25, 0.125)
#: ... and before :func:`check_segment`'s (a segment between two known-valid configurations).
SEGMENT_PROBES = (0.5, 0.25, 0.75)


@dataclass
class Scan:
    """What :func:`scan_segment` found: ``ok`` (no sampled state violates a requirement),
    ``gaps`` (parameter intervals of the segment no certificate covers), ``cert_b`` (the end
    state's evaluation), the smallest slack / obstacle clearance at the sampled states [m]."""

    ok: bool
    gaps: list
    cert_b: object = None
    min_slack_m: float = float("inf")
    min_clearance_m: float = float("inf")


def scan_segment(scene: PlanningScene, qa: np.ndarray, qb: np.ndarray, scan_travel_m: float,
                 cert_a=None, cert_b=None) -> Scan:
    """Lazy check of qa -> qb: states no farther apart than ``scan_travel_m`` of travel (any robot
    point, the CA bound), coarse to fine, each also certifying what its exact slacks allow; where
    certificates cover the segment it is certified, the rest is returned as ``gaps`` for
    :func:`certify_gaps`. ``cert_a`` / ``cert_b``: the end states' evaluations when known.

    A scan proves nothing about the gaps: a planner may use it to search, and must certify the
    gaps of the motions it returns (``certify_gaps``) before anything relies on them."""
    qa = np.asarray(qa, dtype=float)
    qb = np.asarray(qb, dtype=float)
    tally = _Tally()
    if not _limits_ok(scene, qa, qb, tally):
        return Scan(False, [])
    # cheap yes/no probes first, where a blocked edge out of a tree node usually fails: its end,
    # then halfway, a quarter and an eighth of the way (measured on the hard suite: 80-99 % of
    # blocked random edges fail at one of these)
    dq = qb - qa
    for frac in (QUICK_PROBES if cert_b is None else QUICK_PROBES[1:]):
        if scene.quick_violation(qb if frac == 1.0 else qa + frac * dq):
            return Scan(False, [])
    if cert_b is None:
        cert_b = scene.certificate(qb, True)
    seg = _Segment(scene, qa, qb, tally)
    db = seg.radius(cert_b, qb)
    if db is None:
        return Scan(False, [], cert_b)
    if seg.rmax <= 0.0:
        return Scan(True, [], cert_b, tally.min_slack, tally.min_clear)
    da = seg.radius(seg.ev(qa) if cert_a is None else cert_a, qa)
    if da is None:
        return Scan(False, [], cert_b)
    half = 0.5 * scan_travel_m / seg.rmax
    certified = [(-1.0, da), (1.0 - db, 2.0)]
    gaps = deque([(max(da, half), 1.0 - max(db, half))] if max(da, half) < 1.0 - max(db, half) else [])
    if not seg.cover(gaps, 0.0, n0=2, provisional_half=half, certified=certified):
        return Scan(False, [], cert_b)
    return Scan(True, _uncovered(certified), cert_b, tally.min_slack, tally.min_clear)


def _uncovered(intervals: list) -> list:
    """Parts of [0, 1] outside the union of ``intervals`` (lo, hi), in order."""
    out, reach = [], 0.0
    for lo, hi in sorted(intervals):
        if lo > reach:
            out.append((reach, min(lo, 1.0)))
        reach = max(reach, hi)
        if reach >= 1.0:
            break
    if reach < 1.0:
        out.append((reach, 1.0))
    return [(a, b) for a, b in out if b > a]


def certify_gaps(scene: PlanningScene, qa: np.ndarray, qb: np.ndarray, gaps, tally: _Tally | None = None,
                 known: tuple[float, float] | None = None) -> bool:
    """Certify the parameter ``gaps`` of qa -> qb that a :func:`scan_segment` left (CA, certify
    mode, as :func:`check_segment`): True iff the whole segment is then certified. On success the
    segment enters the scene's certified log (``known``: the scan's smallest slack / clearance)."""
    qa = np.asarray(qa, dtype=float)
    qb = np.asarray(qb, dtype=float)
    log = scene.certified_log
    if tally is None:
        tally = _Tally()
    seg = _Segment(scene, qa, qb, tally)
    if gaps and not seg.cover(deque(gaps), scene.min_advance_m):
        return False
    if known is not None:
        tally.min_slack = min(tally.min_slack, known[0])
        tally.min_clear = min(tally.min_clear, known[1])
    _log(log, qa, qb, tally, seg.la)
    return True


def _log(log, qa, qb, tally, la) -> None:
    if log is not None:
        log[(qa.tobytes(), qb.tobytes())] = (min(tally.min_slack, la), min(tally.min_clear, la))


def check_curve(scene: PlanningScene, fn: Callable[[float], np.ndarray], deriv_bound: np.ndarray,
                tally: _Tally | None = None) -> bool:
    """CA along a smooth joint curve ``fn(u)``, u in [0, 1], with ``|d fn_j / du| <= deriv_bound_j``.

    Same bound as :func:`check_segment`: over du a point of link k travels at most
    ``du * sum_j R[j, k] deriv_bound_j``.
    """
    rates_v = scene.levers.rates(np.asarray(deriv_bound, dtype=float))
    rmax = float(rates_v.max())
    la = scene.lookahead_m
    rates = rates_v.tolist()
    u = 0.0
    n = 0
    while True:
        q = np.asarray(fn(min(u, 1.0)), dtype=float)
        if not scene.within_limits(q):
            if tally is not None and not tally.reason:
                tally.reason, tally.bad_q = "limits", q
            return False
        r = scene.certificate(q)
        if tally is not None:
            tally.take(scene, r, q)
        if rmax <= 0.0:
            return (la if r is None else min(r[0])) >= 0.0
        ms, du = _step(r, rates, rmax, la)
        if ms < 0.0:
            return False
        if u >= 1.0:
            return True
        if du * rmax < scene.min_advance_m or n > MAX_STATES_PER_MOTION:
            if tally is not None and not tally.reason:
                tally.reason, tally.bad_q = UNCERTIFIED, q
            return False
        u = min(1.0, u + du) if u + du < 1.0 else 1.0
        n += 1
        if u >= 1.0:
            # the end point is certified by the previous step; evaluate it for the record only
            return True


def validate_path(scene: PlanningScene, path: Sequence[np.ndarray],
                  certified: CertifiedSegments | None = None) -> ValidationReport:
    """Validate a piecewise-linear joint path (waypoints (N, 7) [rad]) with the CA guarantee.

    ``certified``: segments certified already in this scene (:class:`CertifiedSegments`), taken
    as they are (their smallest slack / clearance enter the report)."""
    tally = _Tally()
    Q = [np.asarray(q, dtype=float) for q in path]
    if len(Q) == 0:
        return ValidationReport(False, 0, 0.0, 0.0, 0, None, "empty path")
    if len(Q) == 1:
        ok = check_segment(scene, Q[0], Q[0], tally)
        return tally.report(ok, scene, 0, Q[0])
    for i in range(len(Q) - 1):
        known = certified.get(Q[i], Q[i + 1]) if certified is not None else None
        if known is not None:
            tally.min_slack = min(tally.min_slack, known[0])
            tally.min_clear = min(tally.min_clear, known[1])
            continue
        if not check_segment(scene, Q[i], Q[i + 1], tally):
            return tally.report(False, scene, i, Q[i])
    return tally.report(True, scene)


@dataclass
class ObstaclePrediction:
    """Constant-velocity prediction of moving obstacles for time-indexed validation.

    ``positions0``: obstacle index -> support point [m] at ``t0_s``; ``velocities``: index ->
    velocity [m/s]. Positions at time t are ``positions0 + velocity (t - t0_s)``.
    """

    t0_s: float
    positions0: dict[int, np.ndarray] = field(default_factory=dict)
    velocities: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def max_speed(self) -> float:
        return max((float(np.linalg.norm(v)) for v in self.velocities.values()), default=0.0)

    def at(self, t_s: float) -> dict[int, np.ndarray]:
        dt = t_s - self.t0_s
        return {i: p + dt * self.velocities.get(i, 0.0) for i, p in self.positions0.items()}


def check_samples(scene: PlanningScene, Q: np.ndarray, t: np.ndarray | None = None,
                  prediction: ObstaclePrediction | None = None, start: int = 0) -> ValidationReport:
    """Validate consecutive samples ``Q`` (N, 7) [rad] (linearly interpolated) with CA.

    With ``prediction`` (and sample times ``t`` [s]), obstacles are moved to their predicted
    positions at each checked sample and, for the pairs with a predicted obstacle, the fastest
    one's travel is added to the robot's travel bound, so the check covers the continuous motion
    of both the robot and the obstacles (a static obstacle's pairs close by the robot's travel
    alone). ``start``: first sample.
    """
    Q = np.asarray(Q, dtype=float)
    N = len(Q)
    tally = _Tally()
    la = scene.lookahead_m
    if N - start <= 0:
        return ValidationReport(False, 0, 0.0, 0.0, 0, None, "empty trajectory")
    Qs = Q[start:]
    if not (np.all(Qs >= scene.q_lower - 1e-6) and np.all(Qs <= scene.q_upper + 1e-6)):
        bad = int(np.flatnonzero(np.any((Qs < scene.q_lower - 1e-6) | (Qs > scene.q_upper + 1e-6), axis=1))[0])
        return tally.report(False, scene, start + bad, Qs[bad], "limits")
    moving = prediction is not None and prediction.positions0 and t is not None
    if N - start == 1:
        if moving:
            scene.set_obstacle_positions(prediction.at(float(t[start])))
        r = scene.certificate(Qs[0])
        ms = tally.take(scene, r, Qs[0])
        return tally.report(ms >= 0.0, scene, start, Qs[0])
    absd = np.abs(np.diff(Qs, axis=0))                      # (M, 7)
    R = absd @ scene.levers.W.T                              # (M, 64) travel bound per segment
    # a pair with a static obstacle (or the floor, or the robot itself) closes by the robot's travel
    # alone; a pair with a predicted mover by that plus the fastest mover's travel
    C = np.vstack([np.zeros((1, 64)), np.cumsum(R, axis=0)]).T.copy()   # (64, M+1)
    movers: set = set()
    if moving:
        vmax = prediction.max_speed
        extra = vmax * np.diff(np.asarray(t[start:], dtype=float))
        R = R + extra[:, None]
        movers = set(prediction.positions0)
    Cm = np.vstack([np.zeros((1, 64)), np.cumsum(R, axis=0)]).T.copy() if movers else C
    Cmax = np.concatenate([[0.0], np.cumsum(R.max(axis=1))])   # unreported pairs: any obstacle
    k = 0
    last = len(Qs) - 1
    try:
        while k < last:
            if moving:
                scene.set_obstacle_positions(prediction.at(float(t[start + k])))
            r = scene.certificate(Qs[k])
            ms = tally.take(scene, r, Qs[k])
            if ms < 0.0:
                return tally.report(False, scene, start + k, Qs[k])
            kk = int(np.searchsorted(Cmax, Cmax[k] + la, side="right")) - 1
            if r is not None:
                for s, c, o in zip(r[0], r[1], r[2]):
                    row = Cm[c] if o in movers else C[c]
                    if row[last] - row[k] <= s:
                        continue
                    kc = int(np.searchsorted(row, row[k] + s, side="right")) - 1
                    if kc < kk:
                        kk = kc
            if kk >= last:
                return tally.report(True, scene)
            if kk <= k:
                # this sample's slack does not reach the next one: subdivide the segment
                dt = float(t[start + k + 1] - t[start + k]) if moving else 0.0
                if moving:
                    scene.set_obstacle_positions(prediction.at(float(t[start + k])))
                if not check_segment(scene, Qs[k], Qs[k + 1], tally,
                                     speed_bound_mps=prediction.max_speed if moving else 0.0, duration_s=dt):
                    return tally.report(False, scene, start + k, Qs[k])
                kk = k + 1
            k = kk
        # reached the last sample exactly: evaluate it
        if moving:
            scene.set_obstacle_positions(prediction.at(float(t[start + last])))
        r = scene.certificate(Qs[last])
        ms = tally.take(scene, r, Qs[last])
        return tally.report(ms >= 0.0, scene, start + last, Qs[last])
    finally:
        if moving:
            scene.set_obstacle_positions(prediction.positions0)
