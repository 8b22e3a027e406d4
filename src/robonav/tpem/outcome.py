"""The result of one TPEM call (``TPEM.plan_and_execute``), typed.

``status`` is an :class:`robonav.failures.OutcomeStatus`, ``failure`` a
:class:`robonav.failures.Failure` or None. :meth:`TPEMOutcome.summary` is the JSON trace of a
call (what the agent records for a ``plan`` step; the big arrays are summarised, not copied).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robonav.failures import Failure, FailureKind, OutcomeStatus
from robonav.limits import DEFAULT_LIMITS
from robonav.numeric import rounded


@dataclass(frozen=True)
class TPEMOutcome:
    """The result of one ``plan_and_execute`` call (SI units; joint vectors in Kinova order).

    Contract fields (docs/ARCHITECTURE.md): status, failure, planner, planning_time_s,
    execution_time_s, trajectory_points, path, executed_t, executed_q, collided,
    min_true_clearance_m, min_believed_clearance_m, reached_error_m, stop_reason, timings.

    Extra fields: request (the effective request, as a dict), adjustments (what TPEM changed in
    it), sigma_m (inflation by obstacle id), plan (planner statistics), stop_detail, contacts,
    goal_config, trajectory (duration, optimum, bound), escaped (an escape motion out of an
    inflation zone was executed first), clearance_history (monitor times and phi), stop_threshold_m.
    """

    status: OutcomeStatus
    failure: Failure | None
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
    stop_threshold_m: float = DEFAULT_LIMITS.stop_threshold_m

    def __post_init__(self):
        object.__setattr__(self, "status", OutcomeStatus(self.status))

    @property
    def success(self) -> bool:
        return self.status == OutcomeStatus.REACHED

    @property
    def failure_kind(self) -> FailureKind | None:
        return None if self.failure is None else self.failure.kind

    @property
    def moved(self) -> bool:
        """Anything was executed (a refusal executes nothing)."""
        return len(self.executed_t) > 0

    @property
    def velocity_scale(self) -> float | None:
        return self.request.get("velocity_scale")

    @property
    def safety_margin_m(self) -> float | None:
        return self.request.get("safety_margin_m")

    @property
    def checked_states(self) -> int | None:
        return self.plan.get("n_checked_states")

    @property
    def seed_path_used(self) -> bool:
        return bool(self.plan.get("seed_path_used", False))

    def summary(self) -> dict:
        """The JSON trace of this call (arrays summarised)."""
        out = {
            "status": self.status.value, "failure": None if self.failure is None else self.failure.to_dict(),
            "planner": self.planner, "planning_time_s": rounded(self.planning_time_s, 4),
            "execution_time_s": rounded(self.execution_time_s, 4), "trajectory_points": self.trajectory_points,
            "path_waypoints": len(self.path), "executed_samples": int(len(self.executed_q)),
            "collided": bool(self.collided), "min_true_clearance_m": rounded(self.min_true_clearance_m, 4),
            "min_believed_clearance_m": rounded(self.min_believed_clearance_m, 4),
            "reached_error_m": rounded(self.reached_error_m, 5), "stop_reason": self.stop_reason,
            "seed_path_used": self.seed_path_used, "adjustments": list(self.adjustments), "escaped": bool(self.escaped),
            "stop_detail": self.stop_detail, "stop_threshold_m": rounded(self.stop_threshold_m, 4),
        }
        if self.plan.get("predicted_conflict") is not None:
            out["predicted_conflict"] = bool(self.plan["predicted_conflict"])
        if self.plan.get("wait_s") is not None:
            out["wait_s"] = rounded(self.plan["wait_s"], 4)
        if self.plan.get("tracker") is not None:
            out["tracker"] = self.plan["tracker"]
        return out

    def to_dict(self) -> dict:
        """Every field, JSON-friendly (arrays as lists)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["status"] = self.status.value
        out["failure"] = None if self.failure is None else self.failure.to_dict()
        out["executed_t"] = np.asarray(self.executed_t).tolist()
        out["executed_q"] = np.asarray(self.executed_q).tolist()
        out["path"] = [np.asarray(q).tolist() for q in self.path]
        out["goal_config"] = None if self.goal_config is None else np.asarray(self.goal_config).tolist()
        return out
