"""The agent's state s_t = (goal, joint state, latest scene report) and history h_t.

:class:`Situation` holds the features the Decision-Making Prompt names (obstacle_count,
min_obstacle_distance, goal_pose, previous_failures) plus the execution-critical flags, all
computed from the *perceived* scene (never the ground truth):

* ``dense``: at least ``DENSE_INSIDE_COUNT`` = 7 perceived obstacles inside the workspace
  (S3 scenes have 4-6, S4 scenes 8-11);
* ``low_clearance``: the report's minimum obstacle distance, or the goal's distance to the
  nearest perceived obstacle, below ``LOW_CLEARANCE_M`` = 0.05 m;
* ``failures``: at least one plan of this episode failed or was stopped.

Execution-critical = any of the three; memory is then consulted before planning.

A scene is *unobservable* when perception reports the view blocked or no support plane: the
obstacles it would plan around are unknown, so the only valid step is a safe ``abort``
(failure ``unsafe_scene``); the world does not change until the arm moves, so re-perceiving
would not help.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robonav.memory.entry import Attempt
from robonav.world.primitives import obstacle_distance

DENSE_INSIDE_COUNT = 7
LOW_CLEARANCE_M = 0.05
#: steps a plan given back after a mover's stop needs (perceive again, wait, plan): see
#: ``AgentState.steps_allowed``
STEPS_PER_RETURNED_PLAN = 3
#: a view after a refused plan *revealed* space when the fused map's unknown volume fell by at
#: least this [m^3] (2 litres) since the view that plan was made on (see
#: ``AgentState.revealed_since_failure``)
REVEALED_MIN_M3 = 0.002
@dataclass(frozen=True)
class Situation:
    obstacle_count: int
    inside_count: int
    critical_zone_count: int
    min_obstacle_distance_m: float | None
    goal_clearance_m: float | None
    safe_to_move: bool
    workspace_summary: str
    observable: bool = True            # the camera saw the workspace (not blocked) and the floor


    @property
    def dense(self) -> bool:
        return self.inside_count >= DENSE_INSIDE_COUNT

    @property
    def low_clearance(self) -> bool:
        ds = [d for d in (self.min_obstacle_distance_m, self.goal_clearance_m) if d is not None]
        return bool(ds) and min(ds) < LOW_CLEARANCE_M


def situation_from_report(report: dict, primitives, goal_xyz) -> Situation:
    """Features of a scene report (``robonav-report/1`` dict) and its primitives."""

    objs = report.get("objects", []) or []
    inside = sum(1 for o in objs if o.get("zone") in ("inside", "critical"))
    crit = sum(1 for o in objs if o.get("zone") == "critical")
    gd = None
    if primitives:
        gd = float(max(0.0, obstacle_distance(np.asarray(goal_xyz, dtype=float)[None], primitives)[0]))
    mod = report.get("min_obstacle_distance_m")
    return Situation(
        obstacle_count=int(report.get("obstacle_count", len(objs)) or 0), inside_count=inside,
        critical_zone_count=crit,
        min_obstacle_distance_m=float(mod) if isinstance(mod, (int, float)) else None,
        goal_clearance_m=gd, safe_to_move=bool(report.get("safe_to_move", True)),
        workspace_summary=str(report.get("workspace_summary", "")),
        observable=not bool(report.get("view_blocked", False))
        and bool((report.get("floor") or {}).get("fitted", True)),
    )


@dataclass
class StepRecord:
    """One entry of h_t, exactly as written to ``result.json`` ``decisions``."""

    step: int
    tool: str
    input: dict = field(default_factory=dict)
    output: dict = field(default_factory=dict)
    decided_by: str = "rules"          # rules | llm | fallback | framework
    backend: str = "rules"
    raw: list = field(default_factory=list)       # raw LLM texts of the attempts
    attempts: list = field(default_factory=list)  # [{raw, error, latency_s}]
    latency_s: float = 0.0             # decision latency (backend, retries, fallback)
    tool_time_s: float = 0.0
    fallback_reason: str | None = None
    reasoning: str = ""
    notes: list = field(default_factory=list)
    #: the LLM decided: what the rules policy would have proposed in the same state, and whether
    #: the two agree (same action; for plan also the same planner, velocity and margin)
    rules_would: dict | None = None
    agrees_with_rules: bool | None = None
    #: the LLM's reply was asked for while the previous tool (a perception of an unchanged world) ran
    speculative: bool = False

    def to_json(self) -> dict:
        out = {
            "step": self.step, "tool": self.tool, "input": self.input, "output": self.output,
            "decided_by": self.decided_by, "backend": self.backend, "raw": self.raw,
            "attempts": self.attempts, "latency_s": round(self.latency_s, 6),
            "tool_time_s": round(self.tool_time_s, 6), "fallback_reason": self.fallback_reason,
            "reasoning": self.reasoning, "notes": self.notes,
        }
        if self.rules_would is not None:
            out["rules_would"] = self.rules_would
            out["agrees_with_rules"] = self.agrees_with_rules
        if self.speculative:
            out["speculative"] = True
        return out


@dataclass
class AgentState:
    """s_t and h_t of one episode."""

    goal_xyz: np.ndarray
    q: np.ndarray
    report: dict | None = None
    perception: object = None                        # the latest robonav.perception.Perception
    primitives: list = field(default_factory=list)      # planning obstacles (detections + unknown space)
    first_primitives: list | None = None                # those of the first view (the memory descriptor)
    situation: Situation | None = None
    scene_fresh: bool = False
    mem_since_env: bool = False
    memory_hits: list = field(default_factory=list)   # MemoryHit of the latest mem step
    attempts: list[Attempt] = field(default_factory=list)
    outcomes: list = field(default_factory=list)      # TPEMOutcome of every TPEM call (plans and observe moves), in order
    motion_tools: list = field(default_factory=list)  # "plan" | "observe" | "wait" for each entry of outcomes
    reached: bool = False
    history: list[StepRecord] = field(default_factory=list)
    env_count: int = 0
    observes: int = 0                                 # observe steps taken (the budget counts these)
    observe_tried_at: int | None = None               # len(attempts) at the latest observe step
    waits: int = 0                                    # wait steps taken (the budget counts these)
    waited_at: int | None = None                      # len(attempts) at the latest wait step
    observed_at: int | None = None                    # len(attempts) at the latest observe step that moved the arm
    refusal_unseen: list = field(default_factory=list)   # what the latest refusal named that was not seen lately
    refusal_tracked: bool = False   # the latest refusal / stop named an object the tracker follows
    stopped_by_mover: bool = False  # the latest plan was stopped by a tracked object's predicted motion
    mover_stops: int = 0            # plans a tracked mover stopped (each gives its call back: plans_left)
    outcomes_at_env: int = 0                          # len(outcomes) at the latest env step
    unknown_volume_m3: float | None = None            # the fused map's unknown volume after the latest env step
    unknown_at_attempt: float | None = None           # ... after the env step the latest plan was made on

    def plans_left(self, max_plans: int, max_waits: int) -> int:
        """Plan calls left of the episode's ``max_plans``: a plan a tracked mover stopped gives its
        call back (it was sound when planned; the world moved into it), at most ``max_waits`` of
        them. A moving world gets up to ``max_plans + max_waits`` plans, each such stop normally
        followed by a wait."""
        return int(max_plans) + min(self.mover_stops, int(max_waits)) - len(self.attempts)

    def steps_allowed(self, step_budget: int, max_waits: int) -> int:
        """The episode's step budget with the steps a given-back plan needs (:meth:`plans_left`):
        ``STEPS_PER_RETURNED_PLAN`` for each plan a tracked mover stopped, at most ``max_waits`` of
        them. Without it the fixed budget ends a moving world's episode before its last plans."""
        return int(step_budget) + STEPS_PER_RETURNED_PLAN * min(self.mover_stops, int(max_waits))

    @property
    def moved_since_env(self) -> bool:
        """The arm moved after the latest perception (so the world, as the camera sees it, may differ)."""
        return any(o.moved for o in self.outcomes[self.outcomes_at_env:])

    @property
    def plan_outcomes(self) -> list:
        """The TPEMOutcome of each plan call (aligned with ``attempts``)."""
        return [o for o, k in zip(self.outcomes, self.motion_tools) if k == "plan"]

    @property
    def observed_since_failure(self) -> bool:
        """The arm moved to a viewpoint (and the scene was seen anew) after the latest plan."""
        return self.observed_at is not None and self.observed_at >= len(self.attempts)

    @property
    def waited_since_failure(self) -> bool:
        """The arm held for a moving obstacle (and time passed) after the latest plan."""
        return self.waited_at is not None and self.waited_at >= len(self.attempts) > 0

    @property
    def revealed_since_failure(self) -> bool:
        """A view taken after the latest plan showed space the view that plan was made on had not:
        the fused map's unknown volume fell by at least ``REVEALED_MIN_M3`` (a camera that looks
        again from the same place still adds rays: its sparse rays interleave over views)."""
        return (bool(self.attempts) and self.scene_fresh and self.unknown_at_attempt is not None
                and self.unknown_volume_m3 is not None
                and self.unknown_volume_m3 <= self.unknown_at_attempt - REVEALED_MIN_M3)

    def goal_blocked_at_floor(self, floor_m: float) -> bool:
        """The latest plan was refused ``goal_in_collision`` at the margin floor ``floor_m`` and
        neither an observe move, a wait nor a view that revealed space came after it: the goal stays
        inside the inflated scene whatever the planner or velocity, until a new view or time
        changes the scene."""
        last = self.attempts[-1] if self.attempts else None
        return (last is not None and last.kind == "goal_in_collision" and last.safety_margin_m <= floor_m + 1e-9
                and not self.observed_since_failure and not self.waited_since_failure
                and not self.revealed_since_failure)

    def start_retried(self, floor_m: float) -> bool:
        """The latest two plans were refused ``start_in_collision``, the latest at the margin
        floor ``floor_m``: the re-perception in between did not free the start."""
        last2 = self.attempts[-2:]
        return (len(last2) == 2 and all(a.kind == "start_in_collision" for a in last2)
                and last2[-1].safety_margin_m <= floor_m + 1e-9)

    def start_recovery_pending(self, floor_m: float) -> bool:
        """The latest plan was refused ``start_in_collision`` and its recovery (a new view, one
        more plan at the floor) has not been tried yet: the agent may not abort now."""
        last = self.attempts[-1] if self.attempts else None
        return last is not None and last.kind == "start_in_collision" and not self.start_retried(floor_m)

    @property
    def failures(self) -> list[Attempt]:
        return [a for a in self.attempts if a.status != "reached"]

    @property
    def critical(self) -> bool:
        s = self.situation
        return bool(self.failures) or (s is not None and (s.dense or s.low_clearance))

    def critical_reasons(self) -> list[str]:
        s, out = self.situation, []
        if s is not None and s.dense:
            out.append(f"dense clutter ({s.inside_count} obstacles inside the workspace)")
        if s is not None and s.low_clearance:
            out.append("low clearance")
        if self.failures:
            out.append(f"{len(self.failures)} failed plan(s)")
        return out
