"""The hard planning suite and the peer plumbing of ``robonav bench planners``: stored goal
configurations valid at the default margins, the same (family, seed) giving the same problems,
quick yes/no probes agreeing with the full check, and a missing peer named with its extra."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from robonav.bench.hard import HARD_FAMILIES, hard_problems, parse_families
from robonav.bench.peers import PEER_EXTRA, make_peer, peer_note
from robonav.errors import InputError
from robonav.planning.margins import SafetyMargins
from robonav.planning.scene import build_planning_scene
from robonav.planning.validation import check_segment
from robonav.robot.model import load_robot

pytestmark = pytest.mark.timeout(300)

FAMILIES = ("slot", "cage")


@pytest.fixture(scope="module")
def problems():
    return hard_problems(FAMILIES, [0], load_robot())


def test_goals_stored_valid_at_default_margins(problems):
    robot = load_robot()
    assert {p.family for p in problems} == set(FAMILIES)
    for p in problems:
        ps = build_planning_scene(list(p.primitives), robot, SafetyMargins())
        assert p.goals, p.name
        assert ps.is_valid(p.start), p.name
        assert all(ps.is_valid(g) for g in p.goals), p.name


def test_same_seed_same_problems(problems):
    again = hard_problems(FAMILIES[:1], [0], load_robot())
    first = [p for p in problems if p.family == FAMILIES[0]]
    assert len(again) == len(first)
    for a, b in zip(again, first):
        assert np.array_equal(a.start, b.start) and len(a.goals) == len(b.goals)
        assert all(np.array_equal(x, y) for x, y in zip(a.goals, b.goals))


def test_quick_violation_agrees_with_is_valid(problems):
    robot = load_robot()
    p = problems[0]
    ps = build_planning_scene(list(p.primitives), robot, SafetyMargins())
    rng = np.random.default_rng(3)
    lo, hi = np.maximum(ps.q_lower, -np.pi), np.minimum(ps.q_upper, np.pi)
    qs = [p.start + t * (g - p.start) for g in p.goals for t in np.linspace(0, 1, 9)]
    qs += list(rng.uniform(lo, hi, size=(60, 7)))
    n_bad = 0
    for q in qs:
        bad = ps.quick_violation(q)
        n_bad += bad
        assert bad == (not ps.is_valid(q)), q
    assert 0 < n_bad < len(qs)          # both answers occur among these states


def test_zero_length_segment(problems):
    robot = load_robot()
    p = problems[0]
    ps = build_planning_scene(list(p.primitives), robot, SafetyMargins())
    assert check_segment(ps, p.start, p.start.copy())


def test_unknown_family_refused():
    assert parse_families("all") == list(HARD_FAMILIES)
    with pytest.raises(InputError, match="unknown family"):
        parse_families("slot,nosuch")


def test_missing_peer_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "roboplan", None)       # as if the extra were not installed
    monkeypatch.delitem(sys.modules, "robonav.bench.peers.roboplan_peer", raising=False)
    with pytest.raises(InputError, match=rf"not installed.*robonav\[{PEER_EXTRA}\]"):
        make_peer("roboplan")
    with pytest.raises(InputError, match="unknown peer"):
        make_peer("nosuch")
    assert "roboplan" in peer_note()
