"""The rules policy: deterministic, valid by construction, uses failures and memory."""

from __future__ import annotations

import numpy as np
from agent_helpers import FLOOR, ctx_for, make_report, state_with

from robonav.agent.backends.rules import RulesBackend
from robonav.agent.decision import allowed_actions, check_decision
from robonav.agent.state import STEPS_PER_RETURNED_PLAN
from robonav.memory.entry import Attempt, MemoryEntry, MemoryHit, Recovery, SafetyContext

rules = RulesBackend()


def decide(st, memory=False):
    ctx = ctx_for(st, memory=memory)
    prop = rules.propose(st, ctx)
    d = check_decision(prop, ctx)  # the policy never proposes what the guardrails refuse
    assert d.action in allowed_actions(ctx)
    return d


def hit(planner="PRM", v=0.3, m=0.05, success=True, kappa=0.9, failed=()):
    e = MemoryEntry(goal=(0.36, 0.64, 0.1), start_q=[0.0] * 7, embedding=[0.0] * 4, success=success,
                    safety=SafetyContext(planner=planner, velocity_scale=v, safety_margin_m=m),
                    recovery=Recovery(failed=[Attempt(planner=p, velocity_scale=0.4, safety_margin_m=0.03, status="failed",
                                                      kind="no_plan") for p in failed]))
    return MemoryHit(entry=e, kappa=kappa, distance=-np.log(kappa))


def test_sequence_sparse_and_dense():
    assert decide(state_with(None)).action == "env"
    d = decide(state_with(make_report(3, 0.12)), memory=True)
    assert (d.action, d.planner) == ("plan", "RRTConnect")  # not critical: no memory needed
    dense = state_with(make_report(9, 0.03))
    assert decide(dense, memory=True).action == "mem"
    dense.mem_since_env = True
    d = decide(dense, memory=True)
    assert (d.action, d.planner, d.velocity_scale) == ("plan", "BiTRRT", 0.4)
    assert d.safety_margin_m >= FLOOR


def test_deterministic():
    a = [decide(state_with(make_report(n, 0.03 + 0.01 * n))).model_dump() for n in range(1, 10)]
    b = [decide(state_with(make_report(n, 0.03 + 0.01 * n))).model_dump() for n in range(1, 10)]
    assert a == b


def test_memory_hit_steers_planner_and_parameters():
    st = state_with(make_report(9, 0.03))
    st.mem_since_env = True
    st.memory_hits = [hit("PRM", 0.3, 0.05, kappa=0.7), hit("RRTstar", 0.6, 0.03, kappa=0.95)]
    d = decide(st, memory=True)
    assert (d.planner, d.velocity_scale, d.safety_margin_m) == ("RRTstar", 0.6, 0.03)
    # failed-only experience: avoid the planners that failed there
    st.memory_hits = [hit(success=False, failed=("BiTRRT",), kappa=0.9)]
    assert decide(st, memory=True).planner != "BiTRRT"


def test_adapts_after_each_failure_kind():
    st = state_with(make_report(4, 0.1))
    st.attempts.append(Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=0.03, status="failed", kind="no_plan"))
    st.mem_since_env = True
    d = decide(st, memory=True)
    assert d.planner == "BiTRRT" and d.safety_margin_m == FLOOR and d.time_budget_s > 1.0
    st.attempts[-1] = Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=0.03, status="stopped",
                              kind="stopped_unsafe")
    d = decide(st, memory=True)
    assert d.planner == "BiTRRT" and d.velocity_scale < 0.7 and d.safety_margin_m > 0.03
    st.attempts[-1] = Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=0.02, status="refused",
                              kind="unreachable_goal")
    assert decide(st, memory=True).action == "abort"
    st.attempts[-1] = Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=0.04, status="refused",
                              kind="goal_in_collision")
    d = decide(st, memory=True)
    assert d.action == "plan" and d.safety_margin_m == FLOOR
    st.attempts[-1] = Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=FLOOR, status="refused",
                              kind="goal_in_collision")
    assert decide(st, memory=True).action == "abort"


def test_a_stop_by_a_movers_predicted_path_keeps_velocity_and_margin():
    """Stopped because the remaining path met a tracked mover's predicted sweep: another planner at
    the same velocity and margin (the wait before it lets the mover pass). Slower and wider, as after
    too little clearance to what stands still, kept the arm longer and nearer in the mover's way: S5
    seed 2 #25 went 0.4 -> 0.1 and 3 -> 6 cm over four stops, each after under 3 s of motion."""
    st = state_with(make_report(4, 0.1))
    st.mem_since_env = True
    st.attempts.append(Attempt(planner="BiTRRT", velocity_scale=0.4, safety_margin_m=0.03, status="stopped",
                               kind="stopped"))
    st.stopped_by_mover = True
    d = decide(st, memory=True)
    assert d.action == "plan" and d.planner != "BiTRRT"
    assert (d.velocity_scale, d.safety_margin_m) == (0.4, 0.03)
    st.stopped_by_mover = False                        # a clearance stop: slower, wider
    d = decide(st, memory=True)
    assert d.velocity_scale < 0.4 and d.safety_margin_m > 0.03


def test_a_plan_a_mover_stopped_gives_its_call_back_up_to_the_wait_budget():
    """Five plans an episode, but a plan a tracked mover stopped was sound when planned: it does
    not use one, at most four times (the waits' budget). S5 seed 2 #13 was stopped five times by
    three movers, each stop followed by a wait, then aborted with the budget used up."""
    st = state_with(make_report(4, 0.1))
    for k in range(6):
        st.attempts.append(Attempt(planner="BiTRRT", velocity_scale=0.4, safety_margin_m=0.03, status="stopped",
                                   kind="stopped"))
        st.mover_stops += 1
        assert st.plans_left(5, 4) == 5 + min(k + 1, 4) - (k + 1)
    assert st.plans_left(5, 4) == 3
    st.attempts += [Attempt(planner="PRM", velocity_scale=0.4, safety_margin_m=0.03, status="failed", kind="no_plan")] * 3
    assert st.plans_left(5, 4) == 0                 # 9 plans: the moving world's most
    assert st.plans_left(5, 0) == -4                # no waits: no plan given back
    calm = state_with(make_report(4, 0.1))
    calm.attempts = st.attempts[:5]
    assert calm.plans_left(5, 4) == 0               # five clearance stops use the five plans


def test_the_step_budget_grows_with_the_plans_a_movers_stop_gave_back():
    """Each given-back plan needs its steps too (perceive, wait, plan): S5 seed 4 #10 and #29 ended
    'step budget (20) used up after 6 / 7 plans' with plans left."""
    st = state_with(make_report(4, 0.1))
    assert st.steps_allowed(20, 4) == 20
    for k in range(6):
        st.mover_stops += 1
        assert st.steps_allowed(20, 4) == 20 + STEPS_PER_RETURNED_PLAN * min(k + 1, 4)
    assert st.steps_allowed(20, 0) == 20            # no waits: no plan given back, no steps either


def test_stale_scene_reperceived_and_budget_ends_in_abort():
    st = state_with(make_report(4, 0.1), fresh=False)
    st.attempts.append(Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=0.03, status="stopped",
                               kind="stopped_unsafe"))
    assert decide(st).action == "env"
    st.scene_fresh = True
    for p in ("BiTRRT", "RRTstar", "PRM", "RRTConnect"):
        st.attempts.append(Attempt(planner=p, velocity_scale=0.4, safety_margin_m=0.03, status="failed", kind="no_plan"))
    assert decide(st).action == "abort"


def test_never_repeats_a_failed_combination():
    st = state_with(make_report(4, 0.1))
    seen = set()
    for _ in range(4):
        d = decide(st)
        if d.action != "plan":
            break
        assert d.params() not in seen
        seen.add(d.params())
        st.attempts.append(Attempt(planner=d.planner, velocity_scale=d.velocity_scale, safety_margin_m=d.safety_margin_m,
                                   status="failed", kind="no_plan"))


def test_recovery_records_of_similar_experience_are_used():
    st = state_with(make_report(9, 0.03))
    st.mem_since_env = True
    # there: BiTRRT at margin 0.03 left the goal inside the inflation, 0.02 then worked
    e = MemoryEntry(goal=(0.36, 0.64, 0.1), start_q=[0.0] * 7, embedding=[0.0] * 4, success=True,
                    safety=SafetyContext(planner="BiTRRT", velocity_scale=0.4, safety_margin_m=0.02),
                    recovery=Recovery(failed=[Attempt(planner="BiTRRT", velocity_scale=0.4, safety_margin_m=0.03,
                                                      status="refused", kind="goal_in_collision")]))
    other = hit("BiTRRT", 0.4, 0.03, kappa=0.97)  # a more similar success that used 0.03 without trouble
    st.memory_hits = [other, MemoryHit(entry=e, kappa=0.9, distance=0.1)]
    d = decide(st, memory=True)
    assert (d.planner, d.safety_margin_m) == ("BiTRRT", 0.02)
    # a stop there at velocity 0.4: slower here
    e2 = e.model_copy(update={"recovery": Recovery(failed=[Attempt(planner="BiTRRT", velocity_scale=0.4,
                                                                   safety_margin_m=0.02, status="stopped",
                                                                   kind="stopped_unsafe")])})
    st.memory_hits = [MemoryHit(entry=e2, kappa=0.9, distance=0.1)]
    assert decide(st, memory=True).velocity_scale < 0.4


def test_unobservable_scene_is_refused():
    rep = make_report(2, 0.2, safe=False)
    rep["view_blocked"] = True
    rep["safety_reasons"] = ["the workspace is not observable: only 10 % of its floor is seen"]
    d = decide(state_with(rep))
    assert d.action == "abort" and "not observable" in d.reasoning



def test_a_view_that_revealed_space_frees_a_goal_refused_at_the_floor():
    """Refused goal_in_collision at the floor: blocked while the scene is the one it was refused in;
    a later view of the same camera that shows space the refused plan's view had not seen (the fused
    map's unknown volume fell by REVEALED_MIN_M3 or more) lifts the block, and the rules plan at the
    floor again with another planner. GAPS seed 2 #5 was aborted with such a view in hand (86 -> 69
    unknown boxes) though the goal was free in it."""
    from robonav.agent.state import REVEALED_MIN_M3

    st = state_with(make_report(4, 0.1))
    st.mem_since_env = True
    st.unknown_volume_m3 = 0.257
    st.unknown_at_attempt = st.unknown_volume_m3
    st.attempts.append(Attempt(planner="BiTRRT", velocity_scale=0.4, safety_margin_m=FLOOR, status="refused",
                               kind="goal_in_collision"))
    st.scene_fresh = True                        # perceived again from the same place
    st.unknown_volume_m3 = 0.257 - REVEALED_MIN_M3 / 2
    assert not st.revealed_since_failure and st.goal_blocked_at_floor(FLOOR)
    assert decide(st, memory=True).action == "abort"
    st.unknown_volume_m3 = 0.257 - 2 * REVEALED_MIN_M3
    assert st.revealed_since_failure and not st.goal_blocked_at_floor(FLOOR)
    d = decide(st, memory=True)
    assert d.action == "plan" and d.safety_margin_m == FLOOR and d.planner != "BiTRRT"
    st.scene_fresh = False                       # a plan since: the reveal is spent
    assert not st.revealed_since_failure
