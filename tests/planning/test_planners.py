"""Planner registry: every planner solves a cluttered query, BiTRRT keeps more clearance in a narrow
passage, runs are repeatable, bad inputs are reported."""

import numpy as np
import pytest
from planning_helpers import IndependentClearance, dense, goal_configs, robot, scene_of, window_primitives

from robonav.planning import PLANNERS, SafetyMargins, build_planning_scene, get_planner, plan, validate_path
from robonav.planning.validation import check_segment
from robonav.world.primitives import primitives_from_scene
from robonav.world.scenarios import generate_scenario


@pytest.fixture(scope="module")
def s4_query():
    sc = generate_scenario("S4", 0)
    r = robot()
    ps = build_planning_scene(primitives_from_scene(sc), r, SafetyMargins(0.02))
    goals = goal_configs(ps, sc.goal(0).position)
    assert goals
    return ps, r.home, goals


def window_query(goal):
    r = robot()
    ps = build_planning_scene(window_primitives(), r, SafetyMargins(0.02))
    goals = [g for g in goal_configs(ps, goal, n_seeds=16, max_solutions=8)
             if not check_segment(ps, r.home, g)]       # only goals the direct motion cannot reach
    assert len(goals) >= 2
    return ps, r.home, goals


@pytest.fixture(scope="module")
def window():
    return window_query((0.62, 0.0, 0.25))


@pytest.fixture(scope="module")
def low_window():
    """The window query 7 cm lower (with the real 2F-85 mounting, RRTConnect solves the 0.25 m
    goal's wrist turn within 20 checks for seed 0)."""
    return window_query((0.62, 0.0, 0.18))


def test_registry_names_and_errors():
    assert {"RRTConnect", "RRTstar", "PRM", "BiTRRT"} <= set(PLANNERS)
    with pytest.raises(KeyError, match="valid:"):
        get_planner("NoSuchPlanner")


@pytest.mark.parametrize("name", PLANNERS)
def test_every_planner_solves_an_s4_query(s4_query, name):
    ps, start, goals = s4_query
    # anytime planners use their whole budget: bound them by collision passes (machine-independent),
    # the wall-clock budget only as a backstop on a loaded machine
    anytime = getattr(get_planner(name), "anytime", False)
    res = plan(start, goals, ps, time_budget=20.0 if anytime else 3.0, seed=1, planner=name, try_direct=False,
               max_checks=20000 if anytime else None)
    assert res.ok, f"{name}: {res.status} {res.message}"
    assert res.planner == name and not res.direct
    assert np.allclose(res.path[0], start) and any(np.allclose(res.path[-1], g) for g in goals)
    assert validate_path(ps, res.path).ok
    assert res.n_checked_states > 0 and res.planning_time_s > 0
    assert set(res.timings) == {"direct", "solve", "simplify", "validate"}


@pytest.mark.parametrize("name", ["RRTConnect", "BiTRRT", "RRT"])
def test_same_seed_same_path(s4_query, name):
    ps, start, goals = s4_query
    a = plan(start, goals, ps, time_budget=5.0, seed=7, planner=name, try_direct=False)
    b = plan(start, goals, ps, time_budget=5.0, seed=7, planner=name, try_direct=False)
    assert a.ok and b.ok
    assert len(a.path) == len(b.path)
    assert all(np.array_equal(p, q) for p, q in zip(a.path, b.path))
    assert all(np.array_equal(p, q) for p, q in zip(a.raw_path, b.raw_path))


def test_bitrrt_solves_the_narrow_passage_with_more_clearance(window):
    ps, start, goals = window
    checker = IndependentClearance(scene_of(window_primitives()))
    clear = {}
    for name in ("RRTConnect", "BiTRRT"):
        vals = []
        for seed in range(5):
            # bounded by collision passes (machine-independent; BiTRRT's seed 2 needs ~40,000 here),
            # the wall-clock budget only as a backstop on a loaded machine
            res = plan(start, goals, ps, time_budget=60.0, seed=seed, planner=name, try_direct=False, max_checks=80000)
            assert res.ok, f"{name} seed {seed}: {res.status} {res.message}"
            # the path's smallest robot-object distance, measured independently along the densely
            # resampled path (the report's figure is the smallest at the states CA evaluated)
            vals.append(min(min(v for k, v in checker.at(q).items() if k != "floor") for q in dense(res.path, 0.01)))
        clear[name] = float(np.mean(vals))
    assert clear["BiTRRT"] > clear["RRTConnect"], clear


def test_direct_connection_and_refusals(s4_query):
    ps, start, goals = s4_query
    res = plan(start, goals, ps, time_budget=1.0, seed=0)
    assert res.ok and res.direct and len(res.path) == 2
    # invalid start: inside the floor requirement
    q_bad = start.copy()
    q_bad[1] = 2.0
    assert plan(q_bad, goals, ps, time_budget=0.5).status == "invalid_start"
    assert plan(start, [q_bad], ps, time_budget=0.5).status == "invalid_goal"


def test_seed_path_is_used_when_valid(s4_query):
    ps, start, goals = s4_query
    first = plan(start, goals, ps, time_budget=2.0, seed=3, try_direct=False)
    assert first.ok
    again = plan(start, goals, ps, time_budget=2.0, seed=4, seed_path=first.path, try_direct=False)
    assert again.ok and again.seeded


def test_check_budget_makes_a_hard_query_fail_deterministically(low_window):
    ps, start, goals = low_window
    res = plan(start, goals, ps, time_budget=5.0, seed=0, planner="RRTConnect", max_checks=20, try_direct=False)
    assert res.status == "timeout" and not res.path
