"""``rules``: the offline, deterministic expert policy (the default backend, and the fallback).

It follows the paper's Decision-Making Prompt with explicit rules over the same inputs
(obstacle count, minimum obstacle distance, goal, previous failures) and the retrieved memory:

0. ``wait`` whenever it is allowed (the latest plan stopped or was refused while the tracker
   follows a moving obstacle, wait budget left): let it pass before perceiving again.
1. No scene, or the scene is stale after a failed / stopped plan: ``env`` -- unless the failure
   cannot be fixed by anything (``unreachable_goal``; goal / start in collision at the margin
   floor): then ``abort`` at once -- unless an observe move may still change the scene (below), or
   one was just made.
1b. ``observe`` whenever it is allowed (:func:`robonav.agent.decision.allowed_actions`: the latest
   plan was refused ``goal_in_collision`` / ``no_plan`` with unknown space near the goal or the
   TCP path, budget left): move the arm aside and look again before any other recovery, since
   the space the arm hides is the likeliest blocker and a new view is the only thing that frees it.
2. Execution-critical conditions (dense clutter, low clearance, any failure; see
   :mod:`robonav.agent.state`) and memory not yet consulted for this scene: ``mem``.
3. The goal reached (simulator): ``done``. Nothing left to try: ``abort``.
4. ``plan`` with:
   * a successful memory hit (kappa >= threshold; the most similar): its planner, velocity and
     margin (what worked in the most similar experience), corrected by the recovery records of
     all hits (:func:`memory_lessons`): a margin that put the goal in collision there, or a
     velocity at which the arm was stopped there, is not tried first here;
   * otherwise by clutter: sparse -> ``RRTConnect``, velocity 0.7; dense or low clearance ->
     ``BiTRRT`` (clearance-seeking), velocity 0.4; margin floor + 1 cm; planners that failed in
     similar remembered experiences are skipped;
   * after a failure, adapted to its kind: ``no_plan`` -> the next planner of the ladder, margin
     1 cm smaller (never below the floor), twice the time budget; stopped (``stopped_unsafe`` or
     status ``stopped``) -> ``BiTRRT`` (or the next planner), velocity x 0.6 (>= 0.1), margin
     1 cm larger (<= ``AgentLimits.stop_margin_max_m`` = 0.06 m); ``goal_in_collision`` -> margin
     at the floor, else abort (after an observe move, a wait, or a view that revealed space the
     refused plan's view had not seen -- ``AgentState.revealed_since_failure`` -- the floor again
     with the next planner: the scene is new); ``start_in_collision`` -> margin at the floor, and once more at the floor
     after the re-perception that follows it (a perceived object overlapping the arm is a
     perception error a new view may correct: the map fuses it, the fit is bounded again), abort
     only when that retry fails too -- also when the first try was at the floor because memory
     said so (a remembered margin is a starting point, not a reason to skip recovery);
     ``unreachable_goal`` -> abort (no parameter changes reachability); stopped because the remaining
     path met a tracked mover's predicted sweep (``AgentState.stopped_by_mover``) -> ``BiTRRT`` (or the
     next planner) at the same velocity and margin: the wait before it lets the mover pass, and a
     slower arm with a wider berth stays longer in its way;
   * never a (planner, velocity, margin) that already failed in this episode.

Planner ladder: ``RRTConnect``, ``LazyRRTConnect`` (when registered; it solved 38 of 42 hard-suite
queries to RRTConnect's 27 and BiTRRT's 11 of 21, docs/planner-benchmark.md), ``BiTRRT``,
``RRTstar``, ``PRM``, then the registry's others.
"""

from __future__ import annotations

from robonav.agent.decision import GuardContext, allowed_actions

LADDER = ("RRTConnect", "LazyRRTConnect", "BiTRRT", "RRTstar", "PRM")
SPARSE_VELOCITY = 0.7
DENSE_VELOCITY = 0.4
STOP_VELOCITY_FACTOR = 0.6
MIN_ADAPTED_VELOCITY = 0.1
DENSE_TIME_BUDGET_S = 2.0


def memory_lessons(hits) -> dict:
    """What similar experiences (retrieved hits) say did *not* work, from their recovery records r_i.

    * ``bad_margin``: the smallest margin that left the goal (or start) inside the inflated
      obstacles there (``goal_in_collision`` / ``start_in_collision``) -- a margin that large is
      not tried first here;
    * ``worked_margins``: margins that reached the goal there;
    * ``stop_velocity``: the smallest velocity at which the monitor stopped the arm there;
    * ``no_plan_planners``: planners that found no plan there (planner-dependent failures only;
      a goal in collision is no planner's fault).
    """
    bad_margin, stop_v, no_plan, worked = None, None, set(), []
    for h in hits:
        e = h.entry
        if e.success and e.safety.safety_margin_m is not None:
            worked.append(float(e.safety.safety_margin_m))
        for a in e.recovery.failed:
            if a.kind in ("goal_in_collision", "start_in_collision"):
                bad_margin = a.safety_margin_m if bad_margin is None else min(bad_margin, a.safety_margin_m)
            elif a.kind in ("stopped_unsafe",) or a.status == "stopped":
                stop_v = a.velocity_scale if stop_v is None else min(stop_v, a.velocity_scale)
            elif a.kind == "no_plan":
                no_plan.add(a.planner)
    return {"bad_margin": bad_margin, "worked_margins": worked, "stop_velocity": stop_v, "no_plan_planners": no_plan}


def ladder(planners: tuple[str, ...]) -> list[str]:
    return [p for p in LADDER if p in planners] + [p for p in planners if p not in LADDER]


class RulesBackend:
    """The deterministic expert policy. ``propose`` returns a proposal dict (never invalid)."""

    name = "rules"
    is_llm = False
    model = None

    def describe(self) -> dict:
        return {"backend": "rules", "model": None}

    def close(self) -> None:
        pass

    def propose(self, state, ctx: GuardContext) -> dict:
        allowed = allowed_actions(ctx)
        if ctx.reached:
            return {"action": "done", "reasoning": "the simulator confirmed the goal reached"}
        if ctx.plans_left <= 0:
            return {"action": "abort", "reasoning": f"the plan budget is used up after {len(state.attempts)} plan(s)"}
        if not ctx.has_scene:
            return {"action": "env", "reasoning": "no scene yet: perceive first"}
        if "wait" in allowed:
            return {"action": "wait", "reasoning": "the last plan stopped or was refused while an obstacle is moving: "
                    "hold and let it pass, then look again"}
        if not ctx.scene_fresh:
            if "abort" in allowed and self._unrecoverable(state, ctx):
                return {"action": "abort", "reasoning": self._abort_reason(state)}
            return {"action": "env", "reasoning": "the last plan failed or stopped: re-perceive before replanning"}
        if allowed == ("abort",) and ctx.scene_unobservable:
            return {"action": "abort", "reasoning": "perception could not observe the workspace: "
                    + "; ".join((state.report or {}).get("safety_reasons") or ["view blocked"])}
        if "observe" in allowed:
            return {"action": "observe", "reasoning": "the last plan was refused with unknown (unseen) space near the "
                    "goal or the path: move the arm out of the camera's way and look again"}
        if "mem" in allowed and state.critical:
            return {"action": "mem", "reasoning": "execution-critical conditions ("
                    + ", ".join(state.critical_reasons()) + "): consult memory before planning"}
        if ctx.goal_blocked:
            return {"action": "abort", "reasoning": self._abort_reason(state)}
        if "plan" not in allowed:
            return {"action": "abort", "reasoning": "no plan call left in the budget"}
        choice = self._choose(state, ctx)
        if choice is None:
            return {"action": "abort", "reasoning": self._abort_reason(state)}
        return choice

    # ------------------------------------------------------------------ planning choice
    @staticmethod
    def _unrecoverable(state, ctx: GuardContext) -> bool:
        """The last failure is one no new perception or parameter can fix (refuse without re-perceiving)."""
        last = state.failures[-1] if state.failures else None
        if last is None:
            return False
        if last.kind == "unreachable_goal":
            return True
        if (ctx.observe_useful and ctx.observe_left > 0) or getattr(state, "observed_since_failure", False):
            return False  # a new view may free the goal (observe next, or just made)
        if getattr(state, "waited_since_failure", False):
            return False  # a moving obstacle had time to pass: the scene is new
        if last.kind == "start_in_collision":
            return state.start_retried(ctx.margin_floor_m)
        return last.kind == "goal_in_collision" and last.safety_margin_m <= ctx.margin_floor_m + 1e-9

    def _abort_reason(self, state) -> str:
        last = state.failures[-1] if state.failures else None
        if last is not None and last.kind == "unreachable_goal":
            return "the goal is unreachable: no planner or margin changes that"
        if last is not None and last.kind in ("goal_in_collision", "start_in_collision"):
            return f"{last.kind} even at the margin floor: refuse safely"
        return "every planner / parameter combination left has failed: refuse safely"

    def _choose(self, state, ctx: GuardContext) -> dict | None:
        lim = ctx.limits
        floor = lim.margin_floor_m
        standard = lim.strategy_margin_m("standard")
        order = ladder(ctx.planners)
        sit = state.situation
        hard = sit is not None and (sit.dense or sit.low_clearance)
        success_hits = [h for h in state.memory_hits if h.entry.success and h.entry.safety.planner in ctx.planners]
        lessons = memory_lessons(state.memory_hits)
        reasons = []
        budget = DENSE_TIME_BUDGET_S if hard else lim.default_time_budget_s
        if success_hits:
            best = max(success_hits, key=lambda h: h.kappa)
            s = best.entry.safety
            planner = s.planner
            velocity = float(s.velocity_scale or (DENSE_VELOCITY if hard else SPARSE_VELOCITY))
            margin = max(floor, float(s.safety_margin_m if s.safety_margin_m is not None else standard))
            reasons.append(f"memory hit {best.entry.id[:8]} (kappa {best.kappa:.2f}) succeeded with {planner}")
        else:
            preferred = "BiTRRT" if hard else "RRTConnect"
            cands = [p for p in [preferred] + order if p in ctx.planners and p not in lessons["no_plan_planners"]] or order
            planner = cands[0]
            velocity = DENSE_VELOCITY if hard else SPARSE_VELOCITY
            margin = standard
            reasons.append(("dense clutter / low clearance" if hard else "sparse scene") + f": {planner}")
            if lessons["no_plan_planners"] & set(order):
                reasons.append("skipping planners that found no plan in similar experience: "
                               + ", ".join(sorted(lessons["no_plan_planners"])))
        # recovery knowledge r_i of similar experience: what failed there is not tried first here
        if lessons["bad_margin"] is not None and margin >= lessons["bad_margin"] - 1e-9:
            ok = [m for m in lessons["worked_margins"] if m < lessons["bad_margin"] - 1e-9]
            new_margin = max(floor, max(ok) if ok else round(lessons["bad_margin"] - 0.01, 4))
            if new_margin < margin:
                reasons.append(f"similar experience: margin {lessons['bad_margin']:g} m put the goal inside the "
                               f"inflation, using {new_margin:g} m")
                margin = new_margin
        if lessons["stop_velocity"] is not None and velocity >= lessons["stop_velocity"] - 1e-9:
            new_v = max(MIN_ADAPTED_VELOCITY, round(lessons["stop_velocity"] * STOP_VELOCITY_FACTOR, 3))
            reasons.append(f"similar experience stopped at velocity {lessons['stop_velocity']:g}: using {new_v:g}")
            velocity = new_v
        last = state.failures[-1] if state.failures else None
        if last is not None:
            kind = last.kind or last.status
            if kind == "unreachable_goal":
                return None
            if kind in ("goal_in_collision", "start_in_collision"):
                observed = any(getattr(state, k, False) for k in
                               ("observed_since_failure", "waited_since_failure", "revealed_since_failure"))
                retry = kind == "start_in_collision" and not state.start_retried(floor)
                if last.safety_margin_m <= floor + 1e-9 and not observed and not retry:
                    return None
                planner, velocity, margin = last.planner, last.velocity_scale, floor
                reasons.append(f"{kind}: margin down to the floor {floor:g} m"
                               + (" (after an observe move, a wait or a view that revealed space: the scene is new)"
                                  if observed else ""))
            elif kind == "no_plan":
                planner = self._next(order, last.planner)
                velocity = last.velocity_scale
                margin = max(floor, round(last.safety_margin_m - 0.01, 4))
                budget = min(lim.time_budget_range_s[1], 2 * budget * (1 + len(state.failures) // 2))
                reasons.append(f"no plan with {last.planner}: switch to {planner}, margin {margin:g} m, budget {budget:g} s")
            else:  # stopped by the monitor
                planner = "BiTRRT" if last.planner != "BiTRRT" and "BiTRRT" in ctx.planners else self._next(order, last.planner)
                if getattr(state, "stopped_by_mover", False):
                    # the remaining path met a tracked object's predicted sweep: slower and wider
                    # would only keep the arm longer, and nearer, in the mover's way
                    velocity, margin = last.velocity_scale, last.safety_margin_m
                    reasons.append(f"stopped by a moving obstacle's predicted path: {planner}, same velocity "
                                   f"({velocity:g}) and margin ({margin:g} m)")
                else:
                    velocity = max(MIN_ADAPTED_VELOCITY, round(last.velocity_scale * STOP_VELOCITY_FACTOR, 3))
                    margin = min(lim.stop_margin_max_m, round(last.safety_margin_m + 0.01, 4))
                    reasons.append(f"stopped ({kind}): {planner}, slower ({velocity:g}), wider margin ({margin:g} m)")
        for cand_planner in [planner] + [p for p in order if p != planner]:
            params = (cand_planner, round(float(velocity), 4), round(float(margin), 4))
            if params not in ctx.failed_params:
                if cand_planner != planner:
                    reasons.append(f"{planner} with these parameters already failed: {cand_planner}")
                return {"action": "plan", "planner": cand_planner, "velocity": round(float(velocity), 4),
                        "safety_margin_m": round(float(margin), 4), "time_budget_s": budget,
                        "safety_strategy": "tight" if margin <= floor + 1e-9 else ("standard" if margin <= standard + 0.005 else "conservative"),
                        "reasoning": "; ".join(reasons)}
        return None

    @staticmethod
    def _next(order: list[str], current: str) -> str:
        if current not in order:
            return order[0]
        return order[(order.index(current) + 1) % len(order)]
