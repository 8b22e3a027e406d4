"""The success denominator: a goal the views showed free vs one only unseen space blocks."""

from __future__ import annotations

import numpy as np

from robonav.bench.metrics import summarize
from robonav.bench.observability import GOAL_CLEARANCE_M, goal_observability
from robonav.world.primitives import Primitive
from robonav.world.scene import BoxObject, Scene

GOAL = (0.50, 0.20, 0.15)


def scene(objects=()):
    return Scene(format="robonav-scene/1", name="obs", goals=[GOAL], objects=list(objects))


def unknown(xy, size, h):
    return Primitive(id="u0", label="unknown space (hidden from the camera)", shape="box",
                     position=np.array([xy[0], xy[1], 0.0]), dims=(size[0], size[1], h), zone="inside",
                     uncertainty_m=0.0, kind="unknown")


def test_free_goal_observable_unknown_around_it_hidden_inside_an_object_no_solution():
    post = BoxObject(id="post", label="box", shape="box", position=(0.62, 0.20, 0.0), size=(0.06, 0.06, 0.30))
    s = scene([post])
    free = goal_observability(s, GOAL, [])
    assert free["label"] == "observable" and free["observable_solutions"] >= 1
    # the same goal, everything around it never seen: clear in truth, hidden to the camera
    veil = unknown((0.50, 0.20), (0.30, 0.30), 0.40)
    hidden = goal_observability(s, GOAL, [veil])
    assert hidden["label"] == "hidden" and hidden["clear_solutions"] >= 1 and hidden["observable_solutions"] == 0
    # unknown space a hand's width away (beyond the margin floor) does not hide it
    beside = unknown((0.50, -0.25), (0.10, 0.10), 0.40)
    assert goal_observability(s, GOAL, [beside])["label"] == "observable"
    # a goal inside a true object has no solution with 2 cm clearance at all
    block = BoxObject(id="block", label="box", shape="box", position=(0.50, 0.20, 0.0), size=(0.12, 0.12, 0.25))
    assert goal_observability(scene([block]), GOAL, [])["label"] == "no_clear_solution"
    assert GOAL_CLEARANCE_M == 0.02


def test_summary_counts_success_on_observable_goals_only():
    def rec(ok, label):
        return {"success": ok, "collided": False, "goal_observability": {"label": label}}
    s = summarize([rec(True, "observable"), rec(False, "observable"), rec(False, "hidden"), rec(True, "hidden")])
    assert s["goal_observability"] == {"hidden": 2, "observable": 2}
    assert s["successful_observable"] == 1 and s["success_rate_observable"] == 0.5
    assert "goal_observability" not in summarize([{"success": True, "collided": False}])


def test_movers_are_judged_where_their_motion_ends():
    from robonav.world.scene import Motion
    # a box that slides onto the goal and stays: the goal is not free once it has passed
    onto = BoxObject(id="m1", label="box", shape="box", position=(0.50, -0.30, 0.0), size=(0.12, 0.12, 0.25),
                     motion=Motion(velocity=(0.0, 0.1, 0.0), stop_s=5.0))
    res = goal_observability(scene([onto]), GOAL, [])
    assert res["label"] == "no_clear_solution" and res["movers"] == "where their motion ends"
    # one that starts on the goal and leaves it: free once it has passed
    away = BoxObject(id="m2", label="box", shape="box", position=(0.50, 0.20, 0.0), size=(0.12, 0.12, 0.25),
                     motion=Motion(velocity=(0.0, -0.1, 0.0), stop_s=5.0))
    assert goal_observability(scene([away]), GOAL, [])["label"] == "observable"
