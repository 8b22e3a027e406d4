"""Decisions and guardrails: the LLM proposes, the framework disposes.

A backend proposes the next step as one JSON object (the paper's Decision-Making Prompt output,
plus the tool to call)::

    {"action": "plan", "planner": "BiTRRT", "velocity": 0.4, "safety_strategy": "standard",
     "safety_margin_m": 0.04, "reasoning": "dense clutter near the goal"}

:func:`check_decision` turns a proposal into a :class:`Decision` or raises
:class:`GuardrailError` whose message is what the LLM is told on its one retry. The rules,
each documented where it is enforced:

* **Parsing**: one JSON object (a fenced ```json block or surrounding prose is tolerated, a
  second object is not needed); fields typed and finite (pydantic). A reply longer than
  ``REPLY_MAX_CHARS`` is refused unread (a decision is one short object); what the record keeps
  of any reply is capped at ``RAW_MAX_CHARS`` (``reasoning``: ``REASONING_MAX_CHARS``, printable).
* **Actions** (tool order): ``env`` | ``mem`` | ``plan`` | ``observe`` | ``done`` | ``abort``, allowed as
  :func:`allowed_actions` says: ``env`` first (no ``plan`` before a scene exists), and again
  only once the arm has moved (the world changes only during execution); ``plan``
  needs a scene perceived after the last plan (after a failure or a stop the agent re-perceives),
  and not after a ``goal_in_collision`` refusal at the margin floor until an observe move, a wait or
  a view that revealed unseen space (``AgentState.revealed_since_failure``) has changed the scene
  (no planner or velocity can free that goal, and no margin is smaller);
  under execution-critical conditions with memory available, ``mem`` must be consulted after
  the latest ``env`` before ``plan``; ``mem`` only when memory is available and not already
  consulted since the latest ``env``; nothing but ``abort`` when perception could not observe
  the workspace (view blocked, no floor); ``done`` only when the simulator confirmed the goal
  reached (and then only ``done``); ``abort`` only after a failed plan, or when perception
  reports the scene unsafe -- but not while a ``start_in_collision`` refusal awaits its retry
  (one re-perception and one plan at the margin floor; the rules policy's recovery), ``observe`` (move the arm out of the camera's way to a viewpoint the
  framework picks, a full TPEM plan + execution, then re-perceive; :mod:`robonav.agent.observe`)
  only on a scene perceived after the last plan, when the latest plan was refused
  ``goal_in_collision`` / ``no_plan`` with unknown (unseen) space near the goal or the way to it, no
  observe move was tried since, and the episode's observe budget is not used up. ``observe``
  takes no parameters (velocity, margin and planner are the framework's, within the same ranges),
  does not need ``mem`` first (memory is about the goal, not the viewpoint) and is not a plan
  attempt (not in ``planner_used`` / ``replans``). ``wait`` (hold the arm while the moving
  obstacles move and the tracker runs -- until the tracked movers are predicted past the arm's
  corridor to the goal, between the framework's wait time and ``Limits.max_wait_s`` -- then
  re-perceive) only when the latest plan stopped or was refused while the tracker follows a moving
  obstacle (or the refusal / stop named an object the tracker follows: one stopped in the way, or
  hidden by the arm), and the episode's wait budget is not used up; it takes no parameters and is
  not a plan attempt.
The numbers are the agent's limits, :class:`robonav.limits.AgentLimits` (``ctx.limits``, derived
from TPEM's :class:`robonav.limits.Limits` in one place; defaults in brackets):

* **Planner**: a name from the planning registry (``robonav.planning.PLANNERS``), matched
  case-insensitively to its canonical spelling; anything else is refused with the valid list.
* **Velocity scale** (fraction of the Gen3 joint velocity/acceleration limits): the range is
  ``limits.velocity_range`` [0.05, 1.0]. Values in (0, low) or (high, ``velocity_refuse_above``
  = 1.5] are clamped into the range (recorded); values <= 0 or above 1.5 are not a velocity scale
  and are refused (``velocity 50``).
* **Safety margin** d_safe [m]: never below the floor ``limits.margin_floor_m`` [0.02]; values in
  [0, floor) are raised to the floor and values in (``margin_max_m`` [0.10],
  ``margin_refuse_above_m`` [0.25]] lowered to ``margin_max_m`` (recorded); negative values, or
  above 0.25 m, are refused. ``safety_strategy`` (``tight`` | ``standard`` | ``conservative``)
  sets the margin when ``safety_margin_m`` is absent: floor, floor + 0.01, floor + 0.03.
* **Time budget** per plan call ``time_budget_s`` optional, clamped to
  ``limits.time_budget_range_s`` [0.2, 10] s.
* **Adaptation after failure**: a ``plan`` whose (planner, velocity, margin) equals an attempt
  that already failed in this episode is refused: change the planner or the parameters.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from robonav.limits import DEFAULT_AGENT_LIMITS, STRATEGIES, AgentLimits
from robonav.text import printable

ACTIONS = ("env", "mem", "plan", "observe", "wait", "done", "abort")
Action = Literal["env", "mem", "plan", "observe", "wait", "done", "abort"]
#: Longest reasoning text kept from a reply.
REASONING_MAX_CHARS = 500
#: Longest reply the guardrails read (a decision is one JSON object of a few hundred characters).
REPLY_MAX_CHARS = 20_000
#: Longest part of a raw reply / an error text the run record keeps (the rest is counted, not stored).
RAW_MAX_CHARS = 2_000
ERROR_MAX_CHARS = 300


class Proposal(BaseModel):
    """The raw reply schema (what a backend's JSON object may contain)."""

    model_config = ConfigDict(extra="ignore")
    action: str
    planner: str | None = None
    velocity: float | None = Field(default=None, allow_inf_nan=False)
    safety_strategy: str | None = None
    safety_margin_m: float | None = Field(default=None, allow_inf_nan=False)
    time_budget_s: float | None = Field(default=None, allow_inf_nan=False)
    reasoning: str | None = None

    @field_validator("action", mode="before")
    @classmethod
    def _action(cls, v):
        if not isinstance(v, str):
            raise ValueError("action must be a string")
        return v.strip().lower()

    @field_validator("reasoning", mode="before")
    @classmethod
    def _reasoning(cls, v):
        if v is None:
            return None
        return printable(v, REASONING_MAX_CHARS)


class Decision(BaseModel):
    """A checked decision: what the agent will do. ``notes`` lists clamps applied."""

    model_config = ConfigDict(frozen=True)
    action: Action
    planner: str | None = None
    velocity_scale: float | None = None
    safety_margin_m: float | None = None
    safety_strategy: str | None = None
    time_budget_s: float | None = None
    reasoning: str = ""
    notes: tuple[str, ...] = ()

    def params(self) -> tuple | None:
        if self.action != "plan":
            return None
        return (self.planner, round(float(self.velocity_scale), 4), round(float(self.safety_margin_m), 4))

    def as_input(self) -> dict:
        """The tool input recorded in the trace."""
        if self.action != "plan":
            return {}
        return {"planner": self.planner, "velocity_scale": self.velocity_scale,
                "safety_margin_m": self.safety_margin_m, "safety_strategy": self.safety_strategy,
                "time_budget_s": self.time_budget_s}


class GuardrailError(ValueError):
    """A proposal the framework refuses; the message is fed back to the LLM on its retry."""


@dataclass
class GuardContext:
    """What the guardrails need to know about the episode now."""

    planners: tuple[str, ...]
    limits: AgentLimits = DEFAULT_AGENT_LIMITS
    has_scene: bool = False
    scene_fresh: bool = False          # perceived after the last plan call
    memory_available: bool = False
    mem_since_env: bool = False
    critical: bool = False             # execution-critical conditions (dense, low clearance, failures)
    reached: bool = False              # the simulator confirmed the goal reached
    failed_plans: int = 0
    scene_unsafe: bool = False
    scene_unobservable: bool = False   # view blocked / no floor: nothing can be planned safely
    failed_params: set = field(default_factory=set)
    plans_left: int = 1
    observe_left: int = 0              # observe moves left in this episode's budget
    observe_useful: bool = False       # latest plan refused with unknown space near, no observe tried since
    waits_left: int = 0                # wait actions left in this episode's budget
    wait_useful: bool = False          # latest plan stopped / refused by or while a tracked mover
    recovery_pending: bool = False     # latest plan refused start_in_collision, not yet retried after a new view
    goal_blocked: bool = False         # refused goal_in_collision at the floor, no observe / wait / revealing view since

    @property
    def margin_floor_m(self) -> float:
        return self.limits.margin_floor_m


def allowed_actions(ctx: GuardContext) -> tuple[str, ...]:
    """The actions valid now, in the order of :data:`ACTIONS`."""
    if ctx.reached:
        return ("done",)
    if ctx.plans_left <= 0 or (ctx.scene_fresh and ctx.scene_unobservable):
        return ("abort",)
    out = [] if ctx.scene_fresh else ["env"]
    if ctx.has_scene and ctx.memory_available and not ctx.mem_since_env:
        out.append("mem")
    mem_needed = ctx.critical and ctx.memory_available and not ctx.mem_since_env
    if ctx.has_scene and ctx.scene_fresh and not mem_needed and ctx.plans_left > 0 and not ctx.goal_blocked:
        out.append("plan")
    if ctx.has_scene and ctx.scene_fresh and ctx.observe_useful and ctx.observe_left > 0:
        out.append("observe")
    if ctx.has_scene and ctx.wait_useful and ctx.waits_left > 0:
        out.append("wait")
    if (ctx.failed_plans > 0 or ctx.scene_unsafe or ctx.plans_left <= 0) and not (ctx.recovery_pending and ctx.plans_left > 0):
        out.append("abort")
    return tuple(out)


def _why_not(action: str, ctx: GuardContext) -> str:
    if ctx.reached:
        return "the goal is reached: the only valid action is done"
    if action == "env":
        return "env is refused: the scene was just perceived and nothing has moved since"
    if action == "done":
        return "done is refused: the simulator has not confirmed the goal reached"
    if action == "mem":
        if not ctx.memory_available:
            return "mem is refused: no memory store is available in this run"
        if not ctx.has_scene:
            return "mem is refused: perceive first (env), memory is queried with the scene"
        return "mem is refused: memory was already consulted for the current scene"
    if action == "plan":
        if not ctx.has_scene:
            return "plan is refused: no scene yet, call env first"
        if not ctx.scene_fresh:
            return "plan is refused: after a failed or stopped plan, re-perceive (env) first"
        if ctx.plans_left <= 0:
            return "plan is refused: the plan budget of this episode is used up"
        if ctx.scene_unobservable:
            return "plan is refused: perception could not observe the workspace (view blocked or no floor)"
        if ctx.goal_blocked:
            return ("plan is refused: the goal was in collision at the margin floor and the scene has not changed "
                    "since (no observe move, no wait, no view that revealed unseen space): no planner or velocity "
                    "frees it")
        return "plan is refused: execution-critical conditions, consult memory (mem) first"
    if action == "observe":
        if not ctx.scene_fresh:
            return "observe is refused: re-perceive (env) first"
        if ctx.observe_left <= 0:
            return "observe is refused: the observe budget of this episode is used up"
        return ("observe is refused: only after a plan refused goal_in_collision / no_plan with unknown space "
                "near the goal or the path, once per refusal")
    if action == "wait":
        if ctx.waits_left <= 0:
            return "wait is refused: the wait budget of this episode is used up"
        return ("wait is refused: only after a plan stopped or refused while a moving obstacle is tracked, "
                "or naming a tracked object")
    if action == "abort":
        if ctx.recovery_pending:
            return ("abort is refused: the start was refused start_in_collision once; re-perceive (env) and "
                    "plan again at the margin floor first (a perceived object overlapping the arm is a "
                    "perception error a new view may correct)")
        return "abort is refused: no plan has failed and the scene is safe, keep trying"
    return f"{action} is not allowed now"


_JSON_OBJECT = re.compile(r"\{.*\}", re.DOTALL)


def parse_json_object(text: str | None) -> dict:
    """The one JSON object in a reply (tolerating a ``` fence or prose around it)."""
    if text is None or not str(text).strip():
        raise GuardrailError("empty reply: answer with one JSON object")
    s = str(text).strip()
    if len(s) > REPLY_MAX_CHARS:
        raise GuardrailError(f"reply of {len(s)} characters refused unread (at most {REPLY_MAX_CHARS}): "
                             f"answer with one short JSON object")
    try:
        obj = json.loads(s)
    except json.JSONDecodeError:
        m = _JSON_OBJECT.search(s)
        if not m:
            raise GuardrailError("reply is not JSON: answer with one JSON object only") from None
        try:
            obj = json.loads(m.group(0))
        except json.JSONDecodeError as e:
            raise GuardrailError(f"reply is not valid JSON ({e.msg} at char {e.pos}): answer with one JSON object only") from None
    if not isinstance(obj, dict):
        raise GuardrailError(f"reply is a JSON {type(obj).__name__}, expected one JSON object")
    return obj


def check_decision(reply: str | dict | None, ctx: GuardContext) -> Decision:
    """Validate a proposal (raw text or parsed dict) against the rules in the module docstring."""
    obj = reply if isinstance(reply, dict) else parse_json_object(reply)
    try:
        p = Proposal.model_validate(obj)
    except ValidationError as e:
        errs = "; ".join(f"{'.'.join(str(x) for x in er['loc']) or 'reply'}: {er['msg']}" for er in e.errors()[:4])
        raise GuardrailError(f"invalid reply fields: {errs}") from None
    if p.action not in ACTIONS:
        raise GuardrailError(f"unknown action {p.action!r} (valid: {', '.join(ACTIONS)})")
    allowed = allowed_actions(ctx)
    if p.action not in allowed:
        raise GuardrailError(_why_not(p.action, ctx) + f" (valid now: {', '.join(allowed)})")
    reasoning = p.reasoning or ""
    if p.action != "plan":
        return Decision(action=p.action, reasoning=reasoning)

    notes: list[str] = []
    lim = ctx.limits
    vmin, vmax = lim.velocity_range
    # planner from the registry only
    if not p.planner:
        raise GuardrailError(f"plan needs a planner (valid: {', '.join(ctx.planners)})")
    canon = {n.lower(): n for n in ctx.planners}
    planner = canon.get(p.planner.strip().lower())
    if planner is None:
        raise GuardrailError(f"unknown planner {p.planner[:60]!r} (valid: {', '.join(ctx.planners)})")
    # velocity scale
    if p.velocity is None:
        raise GuardrailError(f"plan needs velocity, a scale in [{vmin}, {vmax}]")
    v = float(p.velocity)
    if not (0.0 < v <= lim.velocity_refuse_above):
        raise GuardrailError(f"velocity {v:g} is not a velocity scale: use a value in [{vmin}, {vmax}]")
    if v < vmin or v > vmax:
        nv = min(max(v, vmin), vmax)
        notes.append(f"velocity {v:g} clamped to {nv:g}")
        v = nv
    # safety margin
    strategy = p.safety_strategy.strip().lower() if p.safety_strategy else None
    if strategy is not None and strategy not in STRATEGIES:
        if p.safety_margin_m is None:
            raise GuardrailError(f"unknown safety_strategy {p.safety_strategy[:40]!r} (valid: {', '.join(STRATEGIES)}) "
                                 f"and no safety_margin_m given")
        notes.append(f"safety_strategy {p.safety_strategy[:40]!r} not one of {', '.join(STRATEGIES)}; margin used")
        strategy = None
    if p.safety_margin_m is None:
        if strategy is None:
            raise GuardrailError(f"plan needs safety_margin_m [m] (>= {ctx.margin_floor_m:g}) or safety_strategy "
                                 f"({', '.join(STRATEGIES)})")
        m = lim.strategy_margin_m(strategy)
    else:
        m = float(p.safety_margin_m)
        if m < 0 or m > lim.margin_refuse_above_m:
            raise GuardrailError(f"safety_margin_m {m:g} refused: a margin is a distance in "
                                 f"[{lim.margin_floor_m:g}, {lim.margin_max_m:g}] m")
        if m < lim.margin_floor_m:
            notes.append(f"safety_margin_m {m:g} raised to the floor {lim.margin_floor_m:g}")
            m = lim.margin_floor_m
        elif m > lim.margin_max_m:
            notes.append(f"safety_margin_m {m:g} lowered to {lim.margin_max_m:g}")
            m = lim.margin_max_m
    tb = p.time_budget_s
    if tb is not None:
        lo, hi = lim.time_budget_range_s
        ntb = min(max(float(tb), lo), hi)
        if ntb != tb:
            notes.append(f"time_budget_s {tb:g} clamped to {ntb:g}")
        tb = ntb
    d = Decision(action="plan", planner=planner, velocity_scale=round(v, 4), safety_margin_m=round(m, 4),
                 safety_strategy=strategy, time_budget_s=tb, reasoning=reasoning, notes=tuple(notes))
    if d.params() in ctx.failed_params:
        raise GuardrailError(f"plan with {planner}, velocity {d.velocity_scale:g}, margin {d.safety_margin_m:g} "
                             f"already failed in this episode: change the planner or the parameters")
    return d
