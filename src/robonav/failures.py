"""Typed outcomes: why a run or a TPEM call did not reach its goal, and how a TPEM call ended.

Records (``result.json``, the agent's trace) carry a failure as ``{"kind": "...", "message": "..."}``;
the kinds are the values of :class:`FailureKind`, one spelling per case. Both enums are ``StrEnum``:
a member compares equal to its string and serialises as it.

Refusals (nothing executed): ``unreachable_goal``, ``goal_in_collision``, ``start_in_collision``,
``no_plan``, ``stopped_unsafe``, ``unsafe_scene``, ``llm_unavailable``, ``aborted``,
``step_budget_exhausted``. After motion: ``collision`` (a true contact; never expected),
``goal_not_reached`` (the motion ended out of tolerance), ``stopped`` (the monitor stopped the arm
and the episode's plan budget ended before the goal was reached), ``cancelled`` (the operator
cancelled the run: the arm braked along its path and the agent took no further step).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class FailureKind(StrEnum):
    #: no IK solution reaches the goal with the grasp orientation
    UNREACHABLE_GOAL = "unreachable_goal"
    #: every IK solution violates an inflated obstacle, the floor or the robot itself
    GOAL_IN_COLLISION = "goal_in_collision"
    #: the measured start violates a hard requirement, or an inflation zone it cannot back out of
    START_IN_COLLISION = "start_in_collision"
    #: no validated path / trajectory within the budget
    NO_PLAN = "no_plan"
    #: after a monitor stop, the arm is inside an inflation zone it cannot leave safely
    STOPPED_UNSAFE = "stopped_unsafe"
    #: the monitor stopped the arm and the plan budget ended before the goal was reached
    STOPPED = "stopped"
    #: a true contact during execution (the episode stops; never expected)
    COLLISION = "collision"
    #: the motion ended farther from the goal than the reach tolerance
    GOAL_NOT_REACHED = "goal_not_reached"
    #: perception reports the scene unsafe to move in (view blocked, no floor, ...)
    UNSAFE_SCENE = "unsafe_scene"
    #: the LLM gave no valid decision and the run was told to abort then
    LLM_UNAVAILABLE = "llm_unavailable"
    #: the agent aborted without a failed plan to name
    ABORTED = "aborted"
    #: the decision step budget ended with no plan tried
    STEP_BUDGET_EXHAUSTED = "step_budget_exhausted"
    #: the operator cancelled the run (GUI Cancel): a safe stop, no further step
    CANCELLED = "cancelled"


FAILURE_KINDS = tuple(k.value for k in FailureKind)


class OutcomeStatus(StrEnum):
    """How one TPEM call ended."""

    REACHED = "reached"      # executed, the TCP ended within tolerance, no contact
    STOPPED = "stopped"      # the monitor stopped the arm on its path (the next call plans from there)
    REFUSED = "refused"      # nothing executed (a failure kind says why)
    FAILED = "failed"        # executed, but a contact happened or the goal was not reached


STATUSES = tuple(s.value for s in OutcomeStatus)


@dataclass(frozen=True)
class Failure:
    """A failure: its kind and a message for people (what, where, by how much)."""

    kind: FailureKind
    message: str = ""

    def __post_init__(self):
        object.__setattr__(self, "kind", FailureKind(self.kind))   # a valid kind, or ValueError
        object.__setattr__(self, "message", str(self.message))

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "message": self.message}

    @classmethod
    def from_dict(cls, d: dict | None) -> "Failure | None":
        return None if d is None else cls(FailureKind(d["kind"]), str(d.get("message", "")))
