"""The observe move's decision layer: when it is offered, what the rules policy does with it, the
viewpoint choice (no simulator needed)."""

from __future__ import annotations

import numpy as np
import pytest
from agent_helpers import FLOOR, PLANNERS, ctx_for, make_report, state_with

from robonav.agent.backends.grammar import decision_grammar
from robonav.agent.backends.rules import RulesBackend
from robonav.agent.decision import GuardrailError, allowed_actions, check_decision
from robonav.agent.observe import VIEWPOINT_KEEPOUT_M, goal_inside_known, unknown_near, unseen_named, viewpoints
from robonav.memory.entry import Attempt
from robonav.world.primitives import Primitive

rules = RulesBackend()


def unknown_box(i, xy, size=(0.06, 0.06), h=0.3):
    return Primitive(id=f"u{i}", label="unknown space (hidden from the camera)", shape="box",
                     position=np.array([xy[0], xy[1], 0.0]), dims=(size[0], size[1], h), zone="inside", uncertainty_m=0.0)


def refused_state(margin=0.03, fresh=True, kind="goal_in_collision"):
    st = state_with(make_report(3, 0.12), goal=(0.60, 0.02, 0.12), fresh=fresh)
    st.attempts.append(Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=margin, status="refused", kind=kind))
    return st


def ctx(st, useful=True, left=2, memory=False):
    c = ctx_for(st, memory=memory)
    c.observe_useful, c.observe_left = useful, left
    return c


def test_observe_offered_only_after_a_refusal_with_unknown_space_near_and_budget():
    st = refused_state()
    assert "observe" in allowed_actions(ctx(st))
    assert "observe" not in allowed_actions(ctx(st, useful=False))
    assert "observe" not in allowed_actions(ctx(st, left=0))
    st.scene_fresh = False  # after the refusal: look again first
    assert "observe" not in allowed_actions(ctx(st))
    with pytest.raises(GuardrailError, match="env"):
        check_decision('{"action": "observe"}', ctx(st))
    st.scene_fresh = True
    with pytest.raises(GuardrailError, match="budget"):
        check_decision('{"action": "observe"}', ctx(st, left=0))
    with pytest.raises(GuardrailError, match="refused goal_in_collision"):
        check_decision('{"action": "observe"}', ctx(st, useful=False))
    d = check_decision('{"action": "observe", "reasoning": "look again"}', ctx(st))
    assert d.action == "observe" and d.params() is None
    # nothing but abort when perception saw nothing; done when reached
    c = ctx(st)
    c.scene_unobservable = True
    assert allowed_actions(c) == ("abort",)
    c = ctx(st)
    c.reached = True
    assert allowed_actions(c) == ("done",)


def test_observe_needs_no_memory_but_plan_does():
    st = refused_state()
    a = allowed_actions(ctx(st, memory=True))
    assert "observe" in a and "mem" in a and "plan" not in a


def test_grammar_admits_observe_when_allowed():
    g = decision_grammar(("observe", "abort"), PLANNERS)
    assert '"\\"observe\\""' in g and "plan ::=" not in g


def test_rules_reperceive_then_observe_instead_of_aborting():
    st = refused_state(margin=FLOOR, fresh=False)  # goal in collision even at the floor
    assert rules.propose(st, ctx(st, useful=False, left=2))["action"] == "abort"  # nothing hidden near: refuse
    p = rules.propose(st, ctx(st))
    assert p["action"] == "env"
    st.scene_fresh = True
    c = ctx(st, memory=True)
    p = rules.propose(st, c)
    assert p["action"] == "observe" and check_decision(p, c).action == "observe"


def test_rules_after_an_observe_move_retry_at_the_floor_with_a_new_combination():
    st = refused_state(margin=FLOOR)
    st.observes, st.observe_tried_at, st.observed_at = 1, 1, 1
    c = ctx(st, useful=False, left=1)
    p = rules.propose(st, c)
    d = check_decision(p, c)
    assert d.action == "plan" and d.safety_margin_m == FLOOR and d.params() not in c.failed_params
    # a second refusal after the observe move: nothing hidden near any more -> refuse safely
    st.attempts.append(Attempt(planner=d.planner, velocity_scale=d.velocity_scale, safety_margin_m=FLOOR,
                               status="refused", kind="goal_in_collision"))
    st.scene_fresh = False
    assert rules.propose(st, ctx(st, useful=False, left=1))["action"] == "abort"


def test_unknown_near_goal_or_path_and_named_by_the_refusal():
    goal = np.array([0.6, 0.0, 0.1])
    near = unknown_box(0, (0.66, 0.0))
    far = unknown_box(1, (0.2, -0.6))
    on_path = unknown_box(2, (0.45, 0.3))
    prims = [near, far, on_path]
    assert {p.id for p in unknown_near(prims, goal)} == {"u0"}
    assert {p.id for p in unknown_near(prims, goal, tcp_xyz=(0.3, 0.6, 0.4))} == {"u0", "u2"}
    msg = "every IK solution (12) for the goal violates the inflated scene (nearest: u1 by 14.4 mm, p3 by 2.0 mm)"
    assert [p.id for p in unseen_named(prims, [], msg)] == ["u1"]
    assert unseen_named(prims, [], None) == []


def test_refusal_by_what_the_camera_has_not_shown_lately_is_a_case_for_observing():
    """An object kept from an earlier view and a track no frame measured lately (the arm hides
    them, or they have gone) are named like unknown space; a measured object is not."""
    kept = Primitive(id="k1_p6", label="ball", shape="sphere", position=np.array([0.5, -0.3, 0.0]), dims=(0.06,),
                     zone="inside", uncertainty_m=0.01)
    seen = Primitive(id="p2", label="box", shape="box", position=np.array([0.3, 0.3, 0.0]), dims=(0.1, 0.1, 0.1),
                     zone="inside", uncertainty_m=0.01)
    lost = Primitive(id="track:new1", label="tracked object (unseen)", shape="cylinder",
                     position=np.array([0.56, -0.29, 0.0]), dims=(0.1, 0.14))
    msg = "every IK solution (29) for the goal violates the inflated scene (nearest: track:new1 by 425.5 mm, " \
          "k1_p6 by 125.7 mm, p2 by 3.0 mm)"
    assert [p.id for p in unseen_named([kept, seen], [lost], msg)] == ["k1_p6", "track:new1"]
    assert unseen_named([kept, seen], [], "(nearest: p2 by 3.0 mm)") == []
    # a kept object at the goal may be gone: no reason to refuse observing; a measured one is
    assert not goal_inside_known([kept], (0.5, -0.3, 0.03), FLOOR)
    assert goal_inside_known([seen], (0.3, 0.3, 0.05), FLOOR)


def test_goal_inside_a_perceived_object_is_no_case_for_observing():
    box = Primitive(id="p0", label="box", shape="box", position=np.array([0.6, 0.0, 0.0]), dims=(0.1, 0.1, 0.2),
                    zone="critical", uncertainty_m=0.01)
    assert goal_inside_known([box, unknown_box(0, (0.7, 0.0))], (0.6, 0.0, 0.1), FLOOR)
    assert not goal_inside_known([box], (0.6, 0.3, 0.1), FLOOR)


def test_viewpoints_on_the_side_away_from_the_goal_and_clear_of_objects():
    vps = viewpoints([], (0.5, 0.4, 0.1))
    assert vps and all(v[1] < 0 for v in vps)
    vps = viewpoints([], (0.5, -0.4, 0.1))
    assert all(v[1] > 0 for v in vps)
    # goal near y = 0: away from the hidden boxes
    assert all(v[1] < 0 for v in viewpoints([unknown_box(0, (0.5, 0.05))], (0.5, 0.0, 0.1)))
    # a viewpoint next to a perceived object (the arm would hide it) or at the current TCP is skipped
    first = viewpoints([], (0.5, 0.4, 0.1))[0]
    obj = Primitive(id="p0", label="bottle", shape="cylinder", position=np.array([first[0], first[1], 0.0]),
                    dims=(0.03, 0.35), zone="inside", uncertainty_m=0.0)
    rest = viewpoints([], (0.5, 0.4, 0.1), [obj])
    assert all(np.linalg.norm(v - first) > VIEWPOINT_KEEPOUT_M for v in rest)
    rest = viewpoints([], (0.5, 0.4, 0.1), tcp_xyz=first)
    assert all(np.linalg.norm(v - first) > 1e-6 for v in rest)
    # none left on the away side (a board stands by all of them): the same positions on the goal's side
    board = Primitive(id="p1", label="board", shape="box", position=np.array([0.2, -0.5, 0.0]), dims=(0.2, 0.2, 0.45),
                      zone="inside", uncertainty_m=0.0)
    fallback = viewpoints([], (0.5, 0.4, 0.1), [board])
    assert fallback and all(v[1] > 0 for v in fallback)
    assert all(np.linalg.norm(v - (0.5, 0.4, 0.1)) >= VIEWPOINT_KEEPOUT_M for v in fallback)


def test_rules_after_a_wait_for_a_mover_retry_at_the_floor_instead_of_aborting():
    # goal_in_collision at the floor, nothing hidden near: refuse -- unless a moving obstacle has
    # since had time to pass (a wait): then the scene is new and one more plan at the floor is tried
    st = refused_state(margin=FLOOR, fresh=False)
    assert rules.propose(st, ctx(st, useful=False, left=0))["action"] == "abort"
    st.waits, st.waited_at = 1, len(st.attempts)
    assert st.waited_since_failure
    p = rules.propose(st, ctx(st, useful=False, left=0))
    assert p["action"] == "env"
    st.scene_fresh = True
    c = ctx(st, useful=False, left=0)
    p = rules.propose(st, c)
    d = check_decision(p, c)
    assert d.action == "plan" and d.safety_margin_m == FLOOR and d.params() not in c.failed_params


def test_goal_in_collision_at_the_floor_blocks_plan_until_a_new_view_or_a_wait():
    """No planner or velocity frees a goal refused at the margin floor: ``plan`` is not offered (to
    the LLM's grammar nor the guardrails) until an observe move or a wait changed the scene."""
    st = refused_state(margin=FLOOR)
    c = ctx(st)
    assert "plan" not in allowed_actions(c) and "observe" in allowed_actions(c)
    with pytest.raises(GuardrailError, match="margin floor"):
        check_decision('{"action": "plan", "planner": "PRM", "velocity": 0.3, "safety_margin_m": 0.05}', c)
    g = decision_grammar(allowed_actions(c), PLANNERS)
    assert "plan ::=" not in g
    # nothing hidden near: the only way out is a safe refusal, for the rules policy too
    c = ctx(st, useful=False)
    assert allowed_actions(c) == ("abort",)
    assert "margin floor" in rules.propose(st, c)["reasoning"]
    # after an observe move (or a wait) the scene is new: plan is offered again, at the floor
    st.observes, st.observe_tried_at, st.observed_at = 1, 1, 1
    assert "plan" in allowed_actions(ctx(st, useful=False, left=1))
    st2 = refused_state(margin=FLOOR)
    st2.waits, st2.waited_at = 1, 1
    assert "plan" in allowed_actions(ctx(st2, useful=False))
    # a refusal above the floor leaves the smaller margins to try
    st3 = refused_state(margin=FLOOR + 0.01)
    assert "plan" in allowed_actions(ctx(st3))
