"""The planner interface: one ``solve`` per planner, one :func:`plan` that wraps it.

``plan(start, goal_configs, scene, time_budget, seed, planner=...)`` runs, for every planner:

1. input checks: the start must be valid (else ``invalid_start``); goal configurations that are
   invalid in the scene are dropped (none left: ``invalid_goal``); so are *goal screening*
   valid goals (and starts) closer than ``MIN_ADVANCE_M`` (0.1 mm) to a requirement, which no
   certified motion can reach: they are refused at once, not searched for until the budget ends
   (a goal with more slack than that is reached by the tight final approach of
   :func:`robonav.planning.validation.check_segment`);
2. a direct connection start -> goal (the certified straight segment) for each goal;
3. the planner proper (``Planner.solve``) within what is left of the budget;
4. simplification (:mod:`robonav.planning.simplify`: OMPL's vertex reduction plus shortcuts
   whose budget scales with what the search cost; BiTRRT's shortcuts must keep the clearance of
   the part they replace);
5. validation of the final path with conservative advancement: a path that fails is never
   returned as a solution (status ``invalid``). A segment that conservative advancement
   (:func:`~robonav.planning.validation.check_segment` / ``certify_gaps``) certified during this
   call, in the same scene, is not certified a second time; every other segment is.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from robonav.planning.scene import PlanningScene
from robonav.planning.simplify import shortcut_budget
from robonav.planning.validation import (MIN_ADVANCE_M, PLANNING_MIN_ADVANCE_M, CertifiedSegments, ValidationReport,
                                         check_segment, validate_path)

#: Status values of a :class:`PlanResult`.
STATUSES = ("exact", "invalid_start", "invalid_goal", "timeout", "invalid", "error")


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns.

    Attributes:
        planner: registry name.
        status: one of ``STATUSES``; ``exact`` means ``path`` is a validated solution.
        path: joint waypoints (list of (7,) [rad]) after simplification, start first; [] if none.
        raw_path: the planner's path before simplification.
        goal_index: index (into the goal configurations passed in) of the goal reached.
        planning_time_s: wall time of the whole call [s] (planning + simplification + validation).
        timings: per stage [s]: ``direct``, ``solve``, ``simplify``, ``validate``.
        n_checked_states: collision passes during the call (all stages).
        check_time_s: wall time spent in those passes [s].
        path_length_rad: joint-space length of ``path``.
        min_clearance_m: smallest believed clearance phi = d_i - sigma_i along ``path`` [m].
        validation: the final :class:`ValidationReport`.
        direct: the path is the direct segment (the planner was not needed).
        message: human-readable detail.
    """

    planner: str
    status: str
    path: list = field(default_factory=list)
    raw_path: list = field(default_factory=list)
    goal_index: int | None = None
    planning_time_s: float = 0.0
    timings: dict = field(default_factory=dict)
    n_checked_states: int = 0
    check_time_s: float = 0.0
    path_length_rad: float = 0.0
    min_clearance_m: float = float("nan")
    validation: ValidationReport | None = None
    direct: bool = False
    seeded: bool = False
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "exact" and bool(self.path)

    @property
    def checked_states_per_s(self) -> float:
        return self.n_checked_states / self.check_time_s if self.check_time_s > 0 else float("nan")


class Planner(Protocol):
    """A planner: finds a raw collision-free path (validity via ``scene``) within a deadline."""

    name: str

    def solve(self, start: np.ndarray, goals: Sequence[np.ndarray], scene: PlanningScene,
              deadline: float, seed: int, max_checks: int | None) -> tuple[list[np.ndarray], int | None, str]:
        """Raw path (start ... goal), index of the goal reached (None: no path), message."""

    def simplify(self, path: list[np.ndarray], scene: PlanningScene, deadline: float, seed: int,
                 max_checks: int | None = None) -> list[np.ndarray]:
        """A shorter valid path through the same free space (``max_checks``: collision passes it may spend)."""


def path_length(path: Sequence[np.ndarray]) -> float:
    return float(sum(np.linalg.norm(np.asarray(b) - np.asarray(a)) for a, b in zip(path[:-1], path[1:])))


def plan_with(planner: Planner, start, goal_configs, scene: PlanningScene, time_budget: float = 1.0,
              seed: int = 0, max_checks: int | None = None, seed_path: Sequence[np.ndarray] | None = None,
              try_direct: bool = True) -> PlanResult:
    """Run ``planner`` with the common pre/post-processing (see module doc).

    Planning and simplification run with the coarser CA threshold ``PLANNING_MIN_ADVANCE_M``; the
    final validation with the fine one (``scene.min_advance_m``)."""
    t0 = time.perf_counter()
    deadline = t0 + max(float(time_budget), 1e-3)
    n0, tc0 = scene.n_checked, scene.check_time_s
    timings = {"direct": 0.0, "solve": 0.0, "simplify": 0.0, "validate": 0.0}
    start = np.asarray(start, dtype=float)
    goals_in = [np.asarray(g, dtype=float) for g in goal_configs]

    seeded = False

    def result(status, path=(), raw=(), gi=None, report=None, direct=False, message=""):
        path = [np.asarray(q, dtype=float) for q in path]
        return PlanResult(
            planner=planner.name, status=status, path=path, raw_path=[np.asarray(q, dtype=float) for q in raw],
            goal_index=gi, planning_time_s=time.perf_counter() - t0, timings=timings,
            n_checked_states=scene.n_checked - n0, check_time_s=scene.check_time_s - tc0,
            path_length_rad=path_length(path) if path else 0.0,
            min_clearance_m=report.min_clearance_m if report is not None else float("nan"),
            validation=report, direct=direct, seeded=seeded, message=message)

    if not scene.is_valid(start):
        bad = ", ".join(f"{k} ({v * 1000:.1f} mm)" for k, v in scene.violations(start)) or "uncertified"
        return result("invalid_start", message=f"start configuration violates: {bad}")
    if scene.slack(start) < MIN_ADVANCE_M:
        return result("invalid_start", message=f"the start is valid but within {MIN_ADVANCE_M * 1000:.1f} mm of a "
                      "requirement: no motion out of it can be certified")
    valid = [(i, g) for i, g in enumerate(goals_in) if scene.is_valid(g)]
    if not valid:
        return result("invalid_goal", message=f"none of the {len(goals_in)} goal configurations is valid")
    # goal screening: a goal closer than the finest CA threshold to a requirement cannot be reached
    # by a certified motion; refuse it up front instead of spending the budget on it
    valid_goals = [(i, g) for i, g in valid if scene.slack(g) >= MIN_ADVANCE_M]
    if not valid_goals:
        return result("invalid_goal", message=f"the {len(valid)} valid goal configuration(s) lie within "
                      f"{MIN_ADVANCE_M * 1000:.1f} mm of a requirement: no motion into them can be certified")

    raw: list[np.ndarray] = []
    gi: int | None = None
    direct = False
    fine_threshold = scene.min_advance_m
    scene.min_advance_m = max(fine_threshold, PLANNING_MIN_ADVANCE_M)
    certified = CertifiedSegments()
    try:
        with certified.recording(scene):
            raw, gi, direct, seeded, early = _search(planner, start, valid_goals, scene, deadline, seed, max_checks,
                                                     seed_path, try_direct, timings, time_budget)
            if early is not None:
                return result(*early)
            path = list(raw)
            if len(path) > 2:
                ts = time.perf_counter()
                budget = shortcut_budget(scene.n_checked - n0)
                try:
                    path = planner.simplify(list(raw), scene, max(deadline, time.perf_counter() + 0.25), seed,
                                            max_checks=budget)
                except Exception:
                    path = list(raw)
                timings["simplify"] = time.perf_counter() - ts
    finally:
        scene.min_advance_m = fine_threshold
    if not _joins(path, start, goals_in[gi] if gi is not None else None):
        return result("invalid", raw=raw, gi=gi,
                      message="the planner's path does not run from the start to a goal configuration")
    ts = time.perf_counter()
    report = validate_path(scene, path, certified=certified)
    if not report.ok and path is not raw:
        # the simplified path failed the independent check: fall back to the raw path
        report_raw = validate_path(scene, raw)
        if report_raw.ok:
            path, report = list(raw), report_raw
    timings["validate"] = time.perf_counter() - ts
    if not report.ok:
        return result("invalid", raw=raw, gi=gi, report=report,
                      message=f"path failed validation at segment {report.failed_index}: {report.reason}")
    return result("exact", path=path, raw=raw, gi=gi, report=report, direct=direct)


def _joins(path: Sequence[np.ndarray], start: np.ndarray, goal: np.ndarray | None, tol_rad: float = 1e-6) -> bool:
    """The path starts at ``start`` and ends at ``goal`` (a planner's answer is not trusted on that)."""
    if len(path) < 2 or goal is None:
        return False
    return bool(np.max(np.abs(path[0] - start)) <= tol_rad and np.max(np.abs(path[-1] - goal)) <= tol_rad)


def _search(planner, start, valid_goals, scene, deadline, seed, max_checks, seed_path, try_direct, timings,
            time_budget):
    """(raw path, goal index, direct, seeded, early result args or None)."""
    raw: list[np.ndarray] = []
    gi = None
    direct = seeded = False
    # a remembered path first (from memory): start -> its interior -> nearest valid goal
    if seed_path:
        interior = [np.asarray(q, dtype=float) for q in list(seed_path)[1:-1]]
        tail = np.asarray(seed_path[-1], dtype=float)
        gi_s, g_s = min(valid_goals, key=lambda ig: float(np.linalg.norm(ig[1] - tail)))
        cand = [start] + interior + [g_s]
        ts = time.perf_counter()
        if validate_path(scene, cand).ok:
            raw, gi, seeded = cand, gi_s, True
        timings["direct"] += time.perf_counter() - ts
    if not raw and try_direct:
        ts = time.perf_counter()
        for i, g in sorted(valid_goals, key=lambda ig: float(np.linalg.norm(ig[1] - start))):
            if check_segment(scene, start, g):
                raw, gi, direct = [start, g], i, True
                break
        timings["direct"] += time.perf_counter() - ts
    if not raw:
        ts = time.perf_counter()
        sub_goals = [g for _, g in valid_goals]
        try:
            raw, k, msg = planner.solve(start, sub_goals, scene, deadline, seed, max_checks)
        except Exception as e:  # a planner bug must not turn into an unsafe path
            timings["solve"] = time.perf_counter() - ts
            return [], None, False, False, ("error", (), (), None, None, False, f"{planner.name} failed: {type(e).__name__}: {e}")
        timings["solve"] = time.perf_counter() - ts
        if k is None or not raw:
            return [], None, False, False, ("timeout", (), (), None, None, False,
                                            msg or f"{planner.name} found no path within {time_budget:.2f} s")
        gi = valid_goals[k][0]
    return raw, gi, direct, seeded, None
