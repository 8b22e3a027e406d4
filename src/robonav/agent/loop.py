"""The decision loop D = <G, S, A>: d_t = backend(a_t, s_t, h_t), then the framework disposes.

Per step: build the guard context from s_t, ask the backend for a proposal (LLM backends get the
Decision-Making Prompt; ``rules`` reads the state; when exactly one action is valid and it takes
no parameters -- ``env`` with no current scene, ``mem`` under critical conditions, ``done`` once
the simulator confirmed the goal -- the framework takes it without an LLM call, recorded as
``decided_by: framework``), check it (:mod:`robonav.agent.decision`),
retry once with the validation error, else let ``rules`` decide that step (``fallback_reason``
recorded), run the tool, append the outcome to h_t. The episode ends when the simulator confirms
the goal reached and the backend says ``done``, on a safe ``abort``, on any contact (the loop
never moves the arm again after a collision), or when the step budget is used up.

Observe moves (:mod:`robonav.agent.observe`): when a plan was refused ``goal_in_collision`` /
``no_plan`` and unknown (never seen) space lies near the goal or the way to it, ``observe`` moves
the arm to a viewpoint out of the camera's way (a full TPEM call: validated against the current
obstacles, unknown space included, executed under the monitor), after which the scene is stale
and ``env`` looks again (the unknown space shrinks: it is what no view has seen). Budget:
``max_observes`` per episode, one per refused plan. An observe move is real motion: its TPEM
outcomes are in ``AgentState.outcomes`` (tagged ``"observe"`` in ``motion_tools``), so they count
in ``executed``, the true clearance / contact metrics, ``execution_time_s``,
``trajectory_points`` and the TPEM planning time; it is not a plan attempt (not in
``attempts``, ``planner_used`` or ``replans``) and a contact during it ends the episode like any other.

Replanning (the paper's replan count): after a failed plan or a monitor stop the scene is stale,
so the next ``plan`` needs a new ``env``; the failure makes the conditions execution-critical,
so memory (when available) is consulted again; and the next plan must change the planner or
its parameters. ``replans`` = plan calls after the first.

LLM fault handling: each step has a deadline of ``llm_timeout_s`` for the LLM (both attempts
together), so a dead, slow or garbage-emitting server costs at most the timeout before the
rules policy takes the step. After ``CIRCUIT_AFTER`` consecutive steps in which no reply came
back at all, the LLM is not asked again in this episode (each later step is a recorded fallback).
``on_llm_failure="abort"`` instead ends the episode safely with failure ``llm_unavailable``.

Watching and cancelling (a caller such as the GUI; the agent never calls it otherwise):
``observer(phase, record, state)`` is called with ``"decided"`` once a step's decision is taken
(before its tool runs) and ``"finished"`` after the tool ran (the ``StepRecord`` then holds its
output); ``control`` (:class:`robonav.execution.control.RunControl`) reaches the executor through
the plan tool. Once ``control.cancel()`` is called the executing arm brakes along its path, the
loop takes no further step and the episode fails with ``cancelled`` (nothing is written to memory).

Secrets: every string that enters the trace passes :meth:`DecisionAgent.redact`, which replaces
the backend's API key (if any) by ``***``, and any piece of it that starts or ends the key
(:func:`robonav.text.redact`). Replies and errors are redacted first, then read and cut: the
record keeps at most ``RAW_MAX_CHARS`` of a reply and ``ERROR_MAX_CHARS`` of an error.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from robonav.agent.backends import Completion, DecisionSpace, RulesBackend
from robonav.agent.backends.grammar import scene_analysis_grammar, scene_analysis_schema
from robonav.agent.decision import (ERROR_MAX_CHARS, RAW_MAX_CHARS, Decision, GuardContext, GuardrailError,
                                    allowed_actions, check_decision, parse_json_object)
from robonav.agent.observe import (DEFAULT_MAX_OBSERVES, OBSERVE_KINDS, OBSERVE_TIME_BUDGET_S, OBSERVE_VELOCITY,
                                   goal_inside_known, mentioned, observe_planner, unknown_near, unseen_named,
                                   viewpoints)
from robonav.agent.prompts import (MAX_OBJECTS_IN_PROMPT, RISKS, SCENE_ANALYSIS_MAX_OBJECTS,
                                   compact_decision_messages, decision_messages, decision_signature,
                                   objects_for_prompt, scene_analysis_messages)
from robonav.agent.state import AgentState, StepRecord, situation_from_report
from robonav.agent.tools import EnvTool, MemTool, PlanTool
from robonav.failures import Failure, FailureKind, OutcomeStatus
from robonav.limits import DEFAULT_AGENT_LIMITS, AgentLimits
from robonav.memory.descriptor import describe, primitives_from_report
from robonav.memory.entry import Attempt, MemoryEntry, Recovery, SafetyContext
from robonav.memory.store import MemoryUnavailable
from robonav.numeric import finite_or_none
from robonav.planning.planners import PLANNERS
from robonav.planning.validation import UNCERTIFIED
from robonav.record import concatenate_executed
from robonav.robot.kinematics import tcp_position
from robonav.text import capped, printable, redact
from robonav.world.scene import GoalPose

DEFAULT_STEP_BUDGET = 20
DEFAULT_MAX_PLANS = 5
DEFAULT_LLM_TIMEOUT_S = 30.0
#: wait actions per episode, and how long each holds the arm [s of simulated time]
DEFAULT_MAX_WAITS = 4
DEFAULT_WAIT_S = 2.0
CIRCUIT_AFTER = 2
#: Parameter-free actions the framework takes without asking an LLM when they are the only valid one.
FORCED_ACTIONS = ("env", "mem", "done", "abort")
_FORCED_WHY = {"env": "no current scene", "mem": "execution-critical conditions: memory before planning",
               "done": "the simulator confirmed the goal", "abort": "nothing left to try"}
#: A remembered trajectory seeds the planner only if it starts this close to the current joints
#: (max abs joint difference, rad) and its goal is this close to ours [m].
SEED_START_TOL_RAD = 0.05
SEED_GOAL_TOL_M = 0.01
#: Waypoint spacing when a remembered trajectory is taken from the executed motion [rad].
TAU_SPACING_RAD = 0.05


def _decision_space(st: AgentState, ctx: GuardContext, allowed, planners, limits) -> DecisionSpace:
    """What a reply may say at this step (see :class:`DecisionSpace`)."""
    blocked = [a.safety_margin_m for a in st.failures if a.kind in ("goal_in_collision", "start_in_collision")]
    return DecisionSpace(allowed, planners, limits, frozenset(ctx.failed_params), min(blocked, default=None))


class Decider:
    """Backend + guardrails + one retry + rules fallback: one checked decision per step.

    ``timeout_s`` bounds the LLM part of a step (both attempts together); ``secrets`` are
    replaced by ``***`` in everything recorded.
    """

    def __init__(self, backend, planners: tuple[str, ...], limits: AgentLimits = DEFAULT_AGENT_LIMITS, *,
                 timeout_s: float = DEFAULT_LLM_TIMEOUT_S, on_llm_failure: str = "rules", seed: int = 0,
                 memory_available=lambda: False):
        self.backend, self.planners, self.limits = backend, planners, limits
        self.llm_timeout_s, self.on_llm_failure, self.seed = float(timeout_s), on_llm_failure, int(seed)
        self.memory_available = memory_available
        self.rules = RulesBackend()
        self._secrets = [s for s in [getattr(backend, "secret", None)] if s and len(s) >= 4]
        self._transport_streak = 0
        self._circuit_open: str | None = None
        self._speculation: _Speculation | None = None

    def redact(self, obj):
        """``obj`` with the backend's key and every piece of it that starts or ends it replaced by ``***``."""
        return redact(obj, self._secrets)

    @property
    def circuit_open(self) -> str | None:
        return self._circuit_open

    def _rules_decision(self, st: AgentState, ctx: GuardContext) -> Decision:
        prop = self.rules.propose(st, ctx)
        try:
            return check_decision(prop, ctx)
        except GuardrailError as e:  # a bug in the policy: fail loudly, never act on it
            raise RuntimeError(f"rules policy proposed an invalid step {prop}: {e}") from e

    def _messages(self, st: AgentState, allowed: tuple[str, ...], feedback: str | None) -> list[dict]:
        """The Decision-Making Prompt in the backend's style (``compact`` for small local models)."""
        if getattr(self.backend, "prompt_style", "full") == "compact":
            return compact_decision_messages(st, allowed, self.memory_available(), feedback)
        return decision_messages(st, allowed, self.planners, self.limits, self.memory_available(), feedback,
                                 max_objects=getattr(self.backend, "prompt_objects", MAX_OBJECTS_IN_PROMPT))

    def speculate(self, st: AgentState, ctx: GuardContext, step: int) -> bool:
        """Ask the LLM now, in a background thread, for the decision of step ``step``, given the state
        ``st`` the agent expects then (the next perception of a world that has not moved since the
        last one). :meth:`decide` uses the reply only if the real state then has the same decision
        signature, and checks it against the real guardrail context. Returns whether it started."""
        allowed = allowed_actions(ctx)
        if (self._circuit_open or not getattr(self.backend, "is_llm", False) or self._speculation is not None
                or (len(allowed) == 1 and allowed[0] in FORCED_ACTIONS)):
            return False
        spec = _Speculation(signature=decision_signature(st, allowed), step=step)
        msgs = self._messages(st, allowed, None)
        space = _decision_space(st, ctx, allowed, self.planners, self.limits)

        def ask():
            spec.completion = self.backend.complete(msgs, space=space, timeout_s=self.llm_timeout_s,
                                                    seed=self.seed * 1000 + step * 2)

        spec.thread = threading.Thread(target=ask, name="llm-speculation", daemon=True)
        spec.thread.start()
        self._speculation = spec
        return True

    def _take_speculation(self, st: AgentState, allowed: tuple[str, ...], step: int, timeout_s: float) -> Completion | None:
        """The speculative reply for this step if its signature matches (waiting for it at most
        ``timeout_s``), else None. A speculation never outlives the step it was made for."""
        spec, self._speculation = self._speculation, None
        if spec is None:
            return None
        spec.thread.join(timeout=max(0.0, timeout_s))
        if spec.thread.is_alive() or spec.completion is None:
            spec.thread.join()   # one model, one caller at a time: never overlap two calls
            return None
        if spec.step != step or spec.signature != decision_signature(st, allowed):
            return None
        return spec.completion

    def _compare_with_rules(self, st: AgentState, ctx: GuardContext, d: Decision, rec: StepRecord) -> None:
        """Record what the rules policy would have proposed in the same state (decision quality)."""
        try:
            r = check_decision(self.rules.propose(st, ctx), ctx)
        except GuardrailError:
            return
        rec.rules_would = {"action": r.action, "planner": r.planner, "velocity_scale": r.velocity_scale,
                           "safety_margin_m": r.safety_margin_m}
        rec.agrees_with_rules = (r.action == d.action and (d.action != "plan" or (
            r.planner == d.planner and r.velocity_scale == d.velocity_scale and r.safety_margin_m == d.safety_margin_m)))

    def decide(self, st: AgentState, ctx: GuardContext, rec: StepRecord) -> Decision:
        t0 = time.perf_counter()
        if not getattr(self.backend, "is_llm", False):
            d = self._rules_decision(st, ctx)
            rec.decided_by, rec.latency_s = "rules", time.perf_counter() - t0
            rec.raw = []
            return d
        rec.backend = self.backend.name
        allowed = allowed_actions(ctx)
        if len(allowed) == 1 and allowed[0] in FORCED_ACTIONS:
            # exactly one valid step and it has no parameters: nothing for the LLM to decide
            rec.decided_by, rec.latency_s = "framework", time.perf_counter() - t0
            return Decision(action=allowed[0], reasoning=f"{allowed[0]} is the only valid action now "
                                                          f"({_FORCED_WHY[allowed[0]]})")
        space = _decision_space(st, ctx, allowed, self.planners, self.limits)
        reason = None
        any_reply = False
        if self._speculation is not None and self._speculation.step != rec.step:
            self._take_speculation(st, allowed, rec.step, 0.0)   # a stale one: wait for it, drop it
        if self._circuit_open:
            reason = self._circuit_open
        else:
            deadline = t0 + self.llm_timeout_s
            feedback = None
            for attempt in range(2):
                remaining = deadline - time.perf_counter()
                if remaining <= 0.05:
                    reason = (reason or "") + (" ; " if reason else "") + "no time left for a retry within the timeout"
                    break
                c = self._take_speculation(st, allowed, rec.step, remaining) if attempt == 0 else None
                if c is not None:
                    rec.speculative = True
                else:
                    c = self.backend.complete(self._messages(st, allowed, feedback), space=space, timeout_s=remaining,
                                              seed=self.seed * 1000 + rec.step * 2 + attempt)
                text, error = self.redact(c.text), self.redact(c.error)   # redact first, then read and cut
                error = printable(error, ERROR_MAX_CHARS) if error is not None else None
                rec.attempts.append({"raw": capped(text, RAW_MAX_CHARS), "error": error,
                                     "latency_s": round(c.latency_s, 4),
                                     **({"cpu_s": round(c.cpu_s, 4)} if c.cpu_s is not None else {})})
                rec.raw.append(capped(text, RAW_MAX_CHARS))
                if text is not None and not c.transport:
                    any_reply = True
                    try:
                        d = check_decision(text, ctx)
                    except GuardrailError as e:
                        feedback = str(e)
                        reason = f"attempt {attempt + 1}: {e}"
                        continue
                    rec.decided_by, rec.latency_s = "llm", time.perf_counter() - t0
                    self._transport_streak = 0
                    self._compare_with_rules(st, ctx, d, rec)
                    return d
                if text is not None:
                    any_reply = True
                feedback = error or "no reply"
                reason = f"attempt {attempt + 1}: {error or 'no reply'}"
            self._transport_streak = 0 if any_reply else self._transport_streak + 1
            if self._transport_streak >= CIRCUIT_AFTER:
                self._circuit_open = (f"llm_unavailable: no reply in {CIRCUIT_AFTER} consecutive steps, "
                                      f"not asked again in this episode")
        rec.fallback_reason = self.redact(reason or "llm refused")
        if self.on_llm_failure == "abort":
            rec.decided_by, rec.latency_s = "fallback", time.perf_counter() - t0
            return Decision(action="abort", reasoning="LLM unavailable or invalid and --on-llm-failure abort",
                            notes=("llm_unavailable",))
        d = self._rules_decision(st, ctx)
        rec.decided_by, rec.latency_s = "fallback", time.perf_counter() - t0
        return d



@dataclass
class _Speculation:
    signature: tuple
    step: int
    thread: threading.Thread | None = None
    completion: Completion | None = None


@dataclass
class Episode:
    """What one run of the loop produced (the run record is built from this)."""

    state: AgentState
    success: bool
    failure: Failure | None
    backend: dict
    memory: dict
    executed_t: np.ndarray
    executed_q: np.ndarray
    steps: int
    wall_time_s: float
    first_report: dict | None = None
    start_q: np.ndarray | None = None
    memory_entry: MemoryEntry | None = None
    final_tcp_error_m: float | None = None
    timings: dict = field(default_factory=dict)


class DecisionAgent:
    """One episode: reach ``goal`` in ``world`` (a SimWorld, reset at the start by the caller).

    ``frames``: recorded frames the env tool perceives instead of the world's camera
    (:class:`robonav.agent.tools.EnvTool`); the world still executes and monitors the motion."""

    def __init__(self, world, goal, backend, *, memory=None, memory_error: str | None = None,
                 detector: str = "geometric", noise: bool = True, seed: int = 0,
                 llm_timeout_s: float = DEFAULT_LLM_TIMEOUT_S, step_budget: int = DEFAULT_STEP_BUDGET,
                 max_plans: int = DEFAULT_MAX_PLANS, on_llm_failure: str = "rules", scene_analysis: bool = False,
                 memory_k: int = 3, memory_write: bool = True, scene_name: str = "", log=None,
                 velocity_scale_override: float | None = None, unknown_space: bool = True,
                 max_observes: int = DEFAULT_MAX_OBSERVES, limits: AgentLimits = DEFAULT_AGENT_LIMITS,
                 tracker: str = "perception", max_waits: int = DEFAULT_MAX_WAITS, wait_s: float = DEFAULT_WAIT_S,
                 frames=None, control=None, observer=None):
        if on_llm_failure not in ("rules", "abort"):
            raise ValueError(f"on_llm_failure must be 'rules' or 'abort', got {on_llm_failure!r}")
        self.world, self.backend = world, backend
        self.goal = goal
        self.goal_xyz = np.asarray(getattr(goal, "position", goal), dtype=float)
        self.memory = memory
        self.memory_info = {"spec": getattr(memory, "spec", None), "store": getattr(memory, "kind", None),
                            "available": memory is not None, "reason": memory_error, "queries": 0,
                            "hits_used": [], "stored": None, "seeded_from": None}
        if memory is None and memory_error:
            self.memory_info["available"] = False
        self.seed = int(seed)
        self.llm_timeout_s = float(llm_timeout_s)
        self.step_budget, self.max_plans = int(step_budget), int(max_plans)
        self.max_observes = max(0, int(max_observes))
        self.max_waits, self.wait_s = max(0, int(max_waits)), float(wait_s)
        self.on_llm_failure = on_llm_failure
        self.scene_analysis = bool(scene_analysis)
        self.velocity_scale_override = velocity_scale_override
        self.memory_write = memory_write
        self.scene_name = scene_name
        self.log = log or (lambda msg: None)
        self.planners, self.limits = PLANNERS, limits
        self.env = EnvTool(world, detector=detector, noise=noise, seed=self.seed, unknown_space=unknown_space,
                           frames=frames)
        self.mem = MemTool(memory, k=memory_k) if memory is not None else None
        self.control, self.observer = control, observer
        self.plan_tool = PlanTool(world, limits, tracker=tracker, control=control)
        self.decider = Decider(backend, self.planners, limits, timeout_s=self.llm_timeout_s,
                               on_llm_failure=on_llm_failure, seed=self.seed, memory_available=self._memory_available)

    # ------------------------------------------------------------------ helpers
    def redact(self, obj):
        return self.decider.redact(obj)

    def _memory_available(self) -> bool:
        return self.mem is not None and bool(self.memory_info["available"])

    def _guard_context(self, st: AgentState) -> GuardContext:
        return GuardContext(
            planners=self.planners, limits=self.limits, has_scene=st.report is not None,
            scene_fresh=st.scene_fresh, memory_available=self._memory_available(), mem_since_env=st.mem_since_env,
            critical=st.critical, reached=st.reached, failed_plans=len(st.failures),
            scene_unsafe=bool(st.situation is not None and not st.situation.safe_to_move),
            scene_unobservable=bool(st.situation is not None and not st.situation.observable),
            failed_params={(a.planner, round(a.velocity_scale, 4), round(a.safety_margin_m, 4)) for a in st.failures},
            plans_left=st.plans_left(self.max_plans, self.max_waits),
            observe_left=self.max_observes - st.observes, observe_useful=bool(self._observe_near(st)),
            recovery_pending=st.start_recovery_pending(self.limits.margin_floor_m),
            goal_blocked=st.goal_blocked_at_floor(self.limits.margin_floor_m),
            waits_left=self.max_waits - st.waits, wait_useful=self._wait_useful(st))

    def _wait_useful(self, st: AgentState) -> bool:
        """The latest plan stopped or was refused, no wait since, and the tracker follows a mover --
        or the refusal / stop named an object the tracker follows, moving or not (one that stopped in
        the way, or that the arm hides: it may go on)."""
        if not st.attempts or st.attempts[-1].status == "reached" or st.waited_at == len(st.attempts):
            return False
        return self.plan_tool.tpem.moving_obstacles() > 0 or st.refusal_tracked

    def _wait_duration_s(self) -> tuple[float, str]:
        """How long a wait holds [s], and why: until the tracked movers are predicted past the arm's
        corridor to the goal (``TPEM.crossing_wait_s``), at least ``wait_s`` and at most
        TPEM's ``Limits.max_wait_s`` (the longest, while a crossing goes on beyond it); ``wait_s`` when no
        mover is in the corridor."""
        tpem = self.plan_tool.tpem
        longest = max(tpem.limits.max_wait_s, self.wait_s)
        clear = tpem.crossing_wait_s(self.goal_xyz)
        if clear is None:
            return longest, "a predicted crossing lasts beyond the longest wait"
        if clear <= self.wait_s:
            return self.wait_s, "no predicted crossing of the arm's corridor beyond the default wait"
        return min(clear, longest), "until the predicted crossing has passed"

    def _do_wait(self, st: AgentState, rec: StepRecord) -> None:
        """Hold the arm (the movers move, the tracker runs) for :meth:`_wait_duration_s`; look again."""
        t0 = time.perf_counter()
        wait_s, why = self._wait_duration_s()
        o = self.plan_tool.tpem.hold(st.primitives, wait_s)
        st.outcomes.append(o)
        st.motion_tools.append("wait")
        st.waits += 1
        st.waited_at = len(st.attempts)
        st.scene_fresh = False
        st.q = np.asarray(self.world.q, dtype=float)
        rec.input = {"wait_s": round(wait_s, 3), "why": why}
        rec.output = {"waited_s": round(o.execution_time_s, 4), "collided": bool(o.collided),
                      "min_true_clearance_m": round(float(o.min_true_clearance_m), 4),
                      "moving_obstacles": self.plan_tool.tpem.moving_obstacles(), "waits_left": self.max_waits - st.waits}
        rec.tool_time_s = time.perf_counter() - t0


    def _observe_near(self, st: AgentState) -> list:
        """Unknown-space boxes near the goal / the TCP path, and what the refusal named that the
        camera has not shown lately (:func:`robonav.agent.observe.unseen_named`), when the latest
        plan was refused in a way unseen space can explain and no observe move was tried since (else [])."""
        if not st.attempts or self.max_observes - st.observes <= 0 or st.report is None:
            return []
        last = st.attempts[-1]
        if last.status == "reached" or last.kind not in OBSERVE_KINDS:
            return []
        if st.observe_tried_at is not None and st.observe_tried_at >= len(st.attempts):
            return []
        if goal_inside_known(st.primitives, self.goal_xyz, self.limits.margin_floor_m):
            return []  # a perceived object holds the goal: no view changes that
        near = unknown_near(st.primitives, self.goal_xyz, self._tcp())
        # what the refusal named that was not seen lately (kept from the obstacles that plan used: ids
        # change with every view)
        return near + [p for p in st.refusal_unseen if not any(np.allclose(p.position, n.position) for n in near)]

    def _decide(self, st: AgentState, rec: StepRecord) -> Decision:
        return self.decider.decide(st, self._guard_context(st), rec)

    # ------------------------------------------------------------------ tools
    def _speculate(self, st: AgentState, step: int) -> None:
        """Before a perception of a world that has not moved since the last one (after a refused
        plan), let the LLM decide the next step meanwhile, on the scene it expects to see again
        (:meth:`Decider.speculate`; used only if the new scene matches)."""
        if st.report is None or st.moved_since_env or self.scene_analysis or not getattr(self.backend, "is_llm", False):
            return
        expected = dataclasses.replace(st, scene_fresh=True, mem_since_env=False, memory_hits=[])
        self.decider.speculate(expected, self._guard_context(expected), step + 1)

    def _do_env(self, st: AgentState, rec: StepRecord) -> None:
        p, rep, out, dt, obstacles = self.env(st.q, self.goal_xyz, moved=self.plan_tool.tpem.moved_ids())
        st.report, st.primitives, st.perception = rep, obstacles, p
        if st.first_primitives is None:
            st.first_primitives = list(obstacles)
        st.situation = situation_from_report(rep, st.primitives, self.goal_xyz)
        st.scene_fresh, st.mem_since_env, st.memory_hits = True, False, []
        st.env_count += 1
        st.outcomes_at_env = len(st.outcomes)
        st.unknown_volume_m3 = (out.get("unknown_space") or {}).get("unknown_volume_m3")
        out["execution_critical"] = st.critical_reasons()
        rec.output, rec.tool_time_s = out, dt
        if self.scene_analysis and getattr(self.backend, "is_llm", False) and not self.decider.circuit_open:
            rec.output["llm_scene_analysis"] = self._scene_analysis(st)

    def _scene_analysis(self, st: AgentState) -> dict:
        """The Scene Analysis Prompt (advisory: recorded, never overrides the geometric report)."""
        ids = [o["id"] for o in objects_for_prompt(st.report, SCENE_ANALYSIS_MAX_OBJECTS)]
        kw = {}
        if self.backend.name == "llamacpp":
            kw["grammar_text"] = scene_analysis_grammar(ids)
        elif self.backend.name == "openai":
            kw["schema"] = scene_analysis_schema(ids)
        c = self.backend.complete(scene_analysis_messages(st), space=None, timeout_s=self.llm_timeout_s,
                                  task="scene", seed=self.seed, **kw)
        text, error = self.redact(c.text), self.redact(c.error)   # redact first, then read and cut
        out = {"raw": capped(text, RAW_MAX_CHARS), "latency_s": round(c.latency_s, 4),
               "error": printable(error, ERROR_MAX_CHARS) if error is not None else None}
        if text is not None:
            try:
                obj = parse_json_object(text)
                items = [{"id": printable(i.get("id", ""), 16), "risk": i.get("risk")}
                         for i in obj.get("obstacle_analysis", []) if isinstance(i, dict) and i.get("risk") in RISKS]
                out["analysis"] = {"obstacle_analysis": items,
                                   "workspace_summary": printable(obj.get("workspace_summary", ""), 200),
                                   "safe_to_move": obj.get("safe_to_move") if isinstance(obj.get("safe_to_move"), bool) else None}
            except GuardrailError as e:
                out["error"] = str(e)
        return out

    def _do_mem(self, st: AgentState, rec: StepRecord) -> None:
        self.memory_info["queries"] += 1
        try:
            hits, out, dt = self.mem(st.primitives, st.q, self.goal_xyz)
        except MemoryUnavailable as e:
            self.memory_info["available"] = False
            self.memory_info["reason"] = str(e)
            self.log(f"memory unavailable ({e}); continuing without memory")
            rec.output = {"hits": [], "error": str(e), "available": False}
            st.mem_since_env = True
            return
        st.memory_hits, st.mem_since_env = hits, True
        rec.output, rec.tool_time_s = out, dt

    def _seed_path(self, st: AgentState, d: Decision):
        for h in sorted(st.memory_hits, key=lambda h: -h.kappa):
            e = h.entry
            if not (e.success and len(e.trajectory) >= 2):
                continue
            tau = np.asarray(e.trajectory, dtype=float)
            if tau.shape[1] != 7:
                continue
            if np.max(np.abs(tau[0] - st.q)) > SEED_START_TOL_RAD:
                continue
            if np.linalg.norm(np.asarray(e.goal) - self.goal_xyz) > SEED_GOAL_TOL_M:
                continue
            return tau, h
        return None, None

    def _do_plan(self, st: AgentState, rec: StepRecord, d: Decision) -> None:
        if self.velocity_scale_override is not None:  # the user fixed the velocity (GUI / --velocity)
            v = self._user_velocity()
            if v != d.velocity_scale:
                d = d.model_copy(update={"velocity_scale": v,
                                         "notes": d.notes + (f"velocity {d.velocity_scale:g} overridden by the user: {v:g}",)})
                rec.notes = list(d.notes)
        seed_path, hit = self._seed_path(st, d)
        rec.input = d.as_input()
        if hit is not None:
            rec.input["seed_path_from"] = hit.entry.id
            rec.input["seed_path_points"] = int(len(seed_path))
            rec.input["seed_path_similarity"] = round(hit.kappa, 4)
        plan_seed = self.seed * 1000 + len(st.attempts)
        call = self.plan_tool(st.primitives, self.goal, d, seed=plan_seed, seed_path=seed_path)
        o = call.outcome
        out = call.output
        st.outcomes.append(o)
        st.motion_tools.append("plan")
        message = o.failure.message if o.failure is not None else None
        st.refusal_unseen = unseen_named(st.primitives, self.plan_tool.tpem.unseen_tracks(), message)
        st.refusal_tracked = bool(mentioned(self.plan_tool.tpem.tracked_ids(), f"{message or ''} {o.stop_detail}"))
        # a stop because the remaining path met a tracked object's predicted sweep (or could not be
        # certified against it): the mover's doing, not too little clearance to what stands still
        st.stopped_by_mover = o.status == OutcomeStatus.STOPPED and o.stop_reason == "path_invalid" and \
            (st.refusal_tracked or UNCERTIFIED in o.stop_detail)
        st.mover_stops += int(st.stopped_by_mover)
        st.q = np.asarray(self.world.q, dtype=float)
        status, kind = o.status, o.failure_kind
        reached = o.success and not o.collided
        if reached:  # independent check in the simulator: where is the TCP now?
            err = self._tcp_error()
            out["simulator_tcp_error_m"] = round(err, 5)
            tol = self.limits.reach_tolerance_m
            if err > tol:
                reached, status, kind = False, OutcomeStatus.FAILED, FailureKind.GOAL_NOT_REACHED
                out["failure"] = Failure(kind, f"TPEM reported reached but the simulated TCP is {err:.4f} m from the "
                                               f"goal (> {tol} m)").to_dict()
        st.unknown_at_attempt = st.unknown_volume_m3
        st.attempts.append(Attempt(planner=d.planner, velocity_scale=d.velocity_scale, safety_margin_m=d.safety_margin_m,
                                   status=OutcomeStatus.REACHED.value if reached else status.value,
                                   kind=None if reached else (kind.value if kind is not None else status.value),
                                   seeded=hit is not None))
        if hit is not None:
            self.memory_info["seeded_from"] = hit.entry.id
        if d.planner in [h.entry.safety.planner for h in st.memory_hits if h.entry.success]:
            self.memory_info["hits_used"].append(next(h.entry.id for h in st.memory_hits
                                                      if h.entry.success and h.entry.safety.planner == d.planner))
        st.reached = reached
        st.scene_fresh = False
        rec.output, rec.tool_time_s = out, call.wall_time_s

    def _do_observe(self, st: AgentState, rec: StepRecord) -> None:
        """Move the arm to the first feasible viewpoint out of the camera's way (TPEM, full validation)."""
        near = self._observe_near(st)
        cands = viewpoints(near, self.goal_xyz, st.primitives, self._tcp())
        v = OBSERVE_VELOCITY if self.velocity_scale_override is None else self._user_velocity()
        dec = Decision(action="plan", planner=observe_planner(self.planners), velocity_scale=v,
                       safety_margin_m=self.limits.strategy_margin_m("standard"), time_budget_s=OBSERVE_TIME_BUDGET_S,
                       reasoning="observe: viewpoint move")
        rec.input = {"purpose": "viewpoint move: take the arm out of the camera's view of the unknown space",
                     "planner": dec.planner, "velocity_scale": dec.velocity_scale,
                     "safety_margin_m": dec.safety_margin_m, "time_budget_s": dec.time_budget_s,
                     "viewpoints": [[round(float(c), 4) for c in vp] for vp in cands],
                     "unknown_near": [p.id for p in near]}
        tries, wall, moved, reached_vp = [], 0.0, False, None
        for i, vp in enumerate(cands):
            seed = self.seed * 1000 + 900 + 10 * st.observes + i
            call = self.plan_tool(st.primitives, GoalPose(position=tuple(float(c) for c in vp)), dec, seed=seed)
            o = call.outcome
            st.outcomes.append(o)
            st.motion_tools.append("observe")
            wall += call.wall_time_s
            out = dict(call.output)
            out["viewpoint"] = [round(float(c), 4) for c in vp]
            tries.append(out)
            if o.moved or o.collided:
                moved, reached_vp = o.moved, out["viewpoint"]
                break
        st.q = np.asarray(self.world.q, dtype=float)
        st.observes += 1
        st.observe_tried_at = len(st.attempts)
        if moved:
            st.observed_at = len(st.attempts)
            st.scene_fresh = False  # the arm moved: look again
        last = tries[-1] if tries else {}
        rec.output = {
            "viewpoint_move": True, "moved": moved, "status": last.get("status"), "failure": last.get("failure"),
            "viewpoint": reached_vp, "tries": tries,
            "executed_samples": int(sum(t.get("executed_samples") or 0 for t in tries)),
            "collided": any(bool(t.get("collided")) for t in tries),
            "execution_time_s": round(sum(t.get("execution_time_s") or 0.0 for t in tries), 4),
            "trajectory_points": int(sum(t.get("trajectory_points") or 0 for t in tries)),
            "planning_time_s": round(sum(t.get("planning_time_s") or 0.0 for t in tries), 4),
            "min_true_clearance_m": last.get("min_true_clearance_m"),
            "observe_moves_left": self.max_observes - st.observes,
        }
        rec.tool_time_s = wall

    def _tcp(self) -> np.ndarray:
        return tcp_position(self.world.q)

    def _user_velocity(self) -> float:
        """The user's fixed velocity scale (GUI / ``--velocity``), clamped to the agent's range."""
        lo, hi = self.limits.velocity_range
        return min(max(float(self.velocity_scale_override), lo), hi)

    def _tcp_error(self) -> float:
        return float(np.linalg.norm(self._tcp() - self.goal_xyz))

    # ------------------------------------------------------------------ episode
    def run(self) -> Episode:
        t_start = time.perf_counter()
        st = AgentState(goal_xyz=self.goal_xyz, q=np.asarray(self.world.q, dtype=float))
        start_q = st.q.copy()
        first_report = None
        failure: Failure | None = None
        finished = False
        step = 0
        # the step budget grows with the plans a mover's stop gave back (AgentState.steps_allowed)
        while step < st.steps_allowed(self.step_budget, self.max_waits):
            if self._cancelled():
                failure, finished = self._cancel_failure(st), True
                break
            rec = StepRecord(step=step, tool="?", backend=getattr(self.backend, "name", "rules"))
            d = self._decide(st, rec)
            rec.tool, rec.reasoning, rec.notes = d.action, self.redact(d.reasoning), list(d.notes)
            self._observe_step("decided", rec, st)
            self.log(f"step {step}: {d.action}" + (f" {d.planner} v={d.velocity_scale} m={d.safety_margin_m}"
                                                     if d.action == "plan" else "")
                     + (f"  [fallback: {rec.fallback_reason}]" if rec.fallback_reason else ""))
            if d.action == "env":
                self._speculate(st, step)
                self._do_env(st, rec)
                if first_report is None:
                    first_report = st.report
            elif d.action == "mem":
                self._do_mem(st, rec)
            elif d.action == "plan":
                self._do_plan(st, rec, d)
            elif d.action == "observe":
                self._do_observe(st, rec)
            elif d.action == "wait":
                self._do_wait(st, rec)
            elif d.action == "done":
                rec.output = {"reached": True, "confirmed_by": "simulator",
                              "tcp_error_m": round(self._tcp_error(), 5)}
                finished = True
            elif d.action == "abort":
                failure = self._abort_failure(st, d)
                rec.output = {"failure": failure.to_dict()}
                finished = True
            st.history.append(rec)
            if d.action in ("plan", "observe", "wait") and st.outcomes and st.outcomes[-1].collided:
                failure = Failure(FailureKind.COLLISION, "contact with a real object during execution; "
                                                         "the episode stops (no further motion)")
                finished = True
            elif self._cancelled():
                failure, finished = self._cancel_failure(st), True
            self._observe_step("finished", rec, st)
            if finished:
                break
            step += 1
        if not finished:
            failure = self._budget_failure(st)
        success = bool(st.reached and failure is None and not any(o.collided for o in st.outcomes))
        if st.reached and failure is not None and failure.kind not in (FailureKind.COLLISION, FailureKind.CANCELLED):
            success, failure = True, None  # budget ended between reaching and saying done: the simulator decides
        t, q = concatenate_executed(st.outcomes)
        ep = Episode(state=st, success=success, failure=failure, backend=self.backend.describe(), memory=self.memory_info,
                     executed_t=t, executed_q=q, steps=len(st.history), wall_time_s=time.perf_counter() - t_start,
                     first_report=first_report, start_q=start_q, final_tcp_error_m=self._tcp_error())
        if (self.memory is not None and self.memory_write and self.memory_info["available"] and st.attempts
                and not self._cancelled()):
            self._store(ep)
        return ep

    def _cancelled(self) -> bool:
        return self.control is not None and self.control.cancelled

    def _cancel_failure(self, st: AgentState) -> Failure:
        """The operator's cancel: the stopped motion's own failure (where and how it braked), if any."""
        last = st.outcomes[-1] if st.outcomes else None
        if last is not None and last.failure is not None and last.failure.kind == FailureKind.CANCELLED:
            return last.failure
        return Failure(FailureKind.CANCELLED, f"cancelled by the operator after {len(st.history)} step(s)")

    def _observe_step(self, phase: str, rec: StepRecord, st: AgentState) -> None:
        if self.observer is not None:
            self.observer(phase, rec, st)

    def _abort_failure(self, st: AgentState, d: Decision) -> Failure:
        if "llm_unavailable" in d.notes:
            return Failure(FailureKind.LLM_UNAVAILABLE, "the LLM gave no valid decision and --on-llm-failure is abort")
        if st.failures:
            last = st.plan_outcomes[-1] if st.plan_outcomes else None
            if last is not None and last.failure is not None:
                return Failure(last.failure.kind, f"{last.failure.message} (agent aborted: {d.reasoning})")
            a = st.failures[-1]
            return Failure(FailureKind(a.kind or a.status),
                           f"agent aborted after {len(st.failures)} failed plan(s): {d.reasoning}")
        if st.situation is not None and (not st.situation.safe_to_move or not st.situation.observable):
            return Failure(FailureKind.UNSAFE_SCENE, "perception reports the scene unsafe to move in: "
                           + "; ".join((st.report or {}).get("safety_reasons") or []))
        return Failure(FailureKind.ABORTED, d.reasoning)

    def _budget_failure(self, st: AgentState) -> Failure:
        if st.failures:
            a = st.failures[-1]
            return Failure(FailureKind(a.kind or FailureKind.NO_PLAN),
                           f"step budget ({st.steps_allowed(self.step_budget, self.max_waits)}) used up after "
                           f"{len(st.attempts)} plan(s); "
                           f"last: {a.planner} {a.kind}")
        return Failure(FailureKind.STEP_BUDGET_EXHAUSTED, f"no plan within the step budget of {self.step_budget}")

    # ------------------------------------------------------------------ memory write
    def _store(self, ep: Episode) -> None:
        st = ep.state
        if ep.first_report is None:
            return
        first = st.first_primitives if st.first_primitives is not None else primitives_from_report(ep.first_report)
        emb = describe(first, ep.start_q, self.goal_xyz)  # the same obstacles a query at the start describes
        worked_i = next((i for i, a in enumerate(st.attempts) if a.status == OutcomeStatus.REACHED), None)
        worked = st.attempts[worked_i] if worked_i is not None else None
        tau: list = []
        safety = SafetyContext()
        if ep.success and worked is not None:
            o = st.plan_outcomes[worked_i]
            chrono = next(i for i, x in enumerate(st.outcomes) if x is o)  # observe moves come before it too
            moved_before = any(x.moved for x in st.outcomes[:chrono])
            if not moved_before and len(o.path) >= 2:
                tau = [list(map(float, w)) for w in o.path]
            else:
                tau = decimate(ep.executed_q)
            safety = SafetyContext(planner=worked.planner, velocity_scale=worked.velocity_scale,
                                   safety_margin_m=worked.safety_margin_m,
                                   min_clearance_m=finite_or_none(min((x.min_true_clearance_m for x in st.outcomes),
                                                                      default=None)),
                                   execution_time_s=finite_or_none(sum(x.execution_time_s for x in st.outcomes)),
                                   planning_time_s=finite_or_none(sum(x.planning_time_s for x in st.outcomes)))
        entry = MemoryEntry(scene=self.scene_name, goal=tuple(float(v) for v in self.goal_xyz),
                            start_q=[float(v) for v in ep.start_q], embedding=[float(v) for v in emb],
                            success=ep.success, trajectory=tau if ep.success else [], safety=safety,
                            recovery=Recovery(failed=[a for a in st.attempts if a.status != OutcomeStatus.REACHED],
                                              worked=worked if ep.success else None),
                            replans=max(0, len(st.attempts) - 1),
                            obstacle_count=int((ep.first_report or {}).get("obstacle_count") or 0))
        try:
            self.memory.add(entry)
            self.memory_info["stored"] = entry.id
            ep.memory_entry = entry
        except MemoryUnavailable as e:
            self.memory_info["available"] = False
            self.memory_info["reason"] = str(e)
            self.memory_info["stored"] = None
            self.log(f"memory unavailable ({e}): this run's experience was not stored")


def decimate(q: np.ndarray, spacing_rad: float = TAU_SPACING_RAD, max_points: int = 200) -> list[list[float]]:
    """Waypoints of an executed joint trajectory: a point whenever any joint moved ``spacing_rad``."""
    q = np.asarray(q, dtype=float)
    if len(q) == 0:
        return []
    out = [q[0]]
    for row in q[1:]:
        if np.max(np.abs(row - out[-1])) >= spacing_rad:
            out.append(row)
    if np.max(np.abs(q[-1] - out[-1])) > 0:
        out.append(q[-1])
    if len(out) > max_points:
        idx = np.linspace(0, len(out) - 1, max_points).round().astype(int)
        out = [out[i] for i in idx]
    return [list(map(float, w)) for w in out]
