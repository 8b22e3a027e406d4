"""The ``observe`` move: take the arm out of the camera's way and look again.

The planning obstacles include the space no view has seen yet (``robonav.perception.scene_map``:
"unknown space" boxes, ids ``u*``; mostly the arm's own shadow from the fixed camera behind the
robot). When such boxes make the goal infeasible (a plan refused ``goal_in_collision`` or
``no_plan``) and lie near the goal or the way to it, moving the arm aside and perceiving again
shrinks them: the SceneMap keeps only the columns hidden in *every* view.

* **Trigger** (:func:`unknown_near`, :func:`unseen_named`): at least one unknown-space box
  within ``OBSERVE_NEAR_M`` = 0.15 m of the goal or of the straight TCP segment from where the
  tool is now to the goal, or something the camera has not shown lately named by the refusal
  itself (TPEM's ``goal_in_collision`` message lists the obstacles the goal configurations
  violate, e.g. ``nearest: u3 by 14.4 mm``: the arm's links, not only the tool, can be what it
  blocks): an unknown-space box, an object kept from an earlier view (``k*``: the arm may hide
  it, or it has gone), a tracked object no tracker frame measured lately (a mover the arm hides,
  or one that has gone past: the tracker drops it once a frame sees through its place); never
  when the goal lies within the margin floor of an object the latest view measured (no view
  changes that).
* **Viewpoints** (:func:`viewpoints`): TCP positions on the side away from the goal (the arm must
  not stand between the camera and the space it should see; when the goal is near y = 0, away
  from the near boxes' centroid), tried in order, skipping any within ``VIEWPOINT_KEEPOUT_M`` of a
  perceived object, the goal or the TCP now (an arm next to an object hides it from the camera);
  only when none is left there, the same positions on the goal's side (a second observe move from
  a viewpoint: another view can only shrink the unknown space the views share); the first
  one TPEM can plan to is executed. Each is a full TPEM call (planning with validation against the current obstacles,
  unknown space included, time parameterisation, monitored execution), with the framework's
  fixed parameters ``OBSERVE_PLANNER`` (or the registry's first), velocity ``OBSERVE_VELOCITY``,
  margin floor + 0.01 m.
* **Budget**: at most ``DEFAULT_MAX_OBSERVES`` = 2 observe moves per episode, and one per
  refused plan (a new refusal is needed before the next one).
"""

from __future__ import annotations

import re

import numpy as np

from robonav.perception.scene_map import is_kept
from robonav.perception.visibility import is_unknown_space
from robonav.world.primitives import obstacle_distance

OBSERVE_NEAR_M = 0.15
DEFAULT_MAX_OBSERVES = 2
OBSERVE_PLANNER = "RRTConnect"
OBSERVE_VELOCITY = 0.5
OBSERVE_TIME_BUDGET_S = 1.0
#: Kinds of refusal an observe move can fix (the goal or the way to it blocked by what was not seen).
OBSERVE_KINDS = ("goal_in_collision", "no_plan")
#: Candidate viewpoints (x, |y|, z) [m]; y takes the side away from the hidden region. Low and to
#: the side first: the camera looks over the base from behind, so any part of the arm standing high
#: near the base shadows a long strip ahead of it (S1: a side view at z 0.40 left 0.075 m^2 unseen,
#: these 0.03-0.04 m^2, mostly the wedge the base itself hides).
VIEWPOINTS = ((0.05, 0.55, 0.25), (0.00, 0.50, 0.35), (0.15, 0.60, 0.20), (0.35, 0.45, 0.40))
#: A goal with |y| below this has no side: the hidden boxes decide [m].
GOAL_SIDE_MIN_Y_M = 0.05
#: A viewpoint TCP keeps at least this far from every perceived object and from the goal [m].
VIEWPOINT_KEEPOUT_M = 0.15
#: Points sampled along the TCP-to-goal segment for the distance test.
SEGMENT_SAMPLES = 24


def unknown_near(primitives, goal_xyz, tcp_xyz=None, radius_m: float = OBSERVE_NEAR_M) -> list:
    """The unknown-space boxes within ``radius_m`` of the goal or of the segment TCP -> goal."""

    unknown = [p for p in primitives if is_unknown_space(p)]
    if not unknown:
        return []
    g = np.asarray(goal_xyz, dtype=float).reshape(3)
    pts = [g[None]]
    if tcp_xyz is not None:
        t = np.asarray(tcp_xyz, dtype=float).reshape(3)
        s = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)[:, None]
        pts.append(t[None] + s * (g - t)[None])
    pts = np.concatenate(pts)
    return [p for p in unknown if float(np.min(obstacle_distance(pts, [p]))) < radius_m]


def goal_inside_known(primitives, goal_xyz, within_m: float) -> bool:
    """The goal lies inside (or within ``within_m`` of) an object the latest view measured: no
    observe move helps (an object kept from an earlier view may be gone: a new view tells)."""

    known = [p for p in primitives if not is_unknown_space(p) and not is_kept(p)]
    return bool(known) and float(obstacle_distance(np.asarray(goal_xyz, dtype=float).reshape(1, 3), known)[0]) < within_m


_NAMED = re.compile(r"(?:^|[\s(,])([\w:]+) by ")


def named(message: str | None) -> set[str]:
    """The obstacle ids a TPEM refusal message names as violated (``nearest: u3 by 14.4 mm, ...``)."""
    return set(_NAMED.findall(str(message))) if message else set()


def mentioned(ids, text: str | None) -> set[str]:
    """Which of ``ids`` a TPEM message names as a whole word (``violates track:new3 (...``,
    ``(p2 at sample 40)``, ``nearest: u3 by ...``)."""
    if not text:
        return set()
    return {i for i in ids if re.search(rf"(?<![\w:]){re.escape(i)}(?![\w:])", text)}


def unseen_named(primitives, unseen_tracks, message: str | None) -> list:
    """What a TPEM refusal names that the camera has not shown lately: unknown-space boxes, objects
    kept from an earlier view (``robonav.perception.scene_map.is_kept``) and tracked objects no
    tracker frame measured lately (``unseen_tracks``: ``robonav.tpem.TPEM.unseen_tracks``)."""
    ids = named(message)
    if not ids:
        return []
    out = [p for p in primitives if (is_unknown_space(p) or is_kept(p)) and p.id in ids]
    return out + [p for p in unseen_tracks if p.id in ids and all(p.id != o.id for o in out)]


def away_sign(near, goal_xyz) -> float:
    """The y side (+1 / -1) away from the goal; for a goal near y = 0, away from the near boxes' centroid."""
    ref = float(np.asarray(goal_xyz, dtype=float)[1])
    if abs(ref) < GOAL_SIDE_MIN_Y_M and near:
        ref = float(np.mean([float(p.position[1]) for p in near]))
    return -1.0 if ref >= 0 else 1.0


def viewpoints(near, goal_xyz, primitives=(), tcp_xyz=None) -> list[np.ndarray]:
    """Candidate viewpoints in order (see the module doc); ``primitives``: the current obstacles;
    a viewpoint within ``VIEWPOINT_KEEPOUT_M`` of the current TCP is skipped (nothing new to see)."""

    s = away_sign(near, goal_xyz)
    known = [p for p in primitives if not is_unknown_space(p)]
    g = np.asarray(goal_xyz, dtype=float)

    def clear(vp) -> bool:
        if np.linalg.norm(vp - g) < VIEWPOINT_KEEPOUT_M:
            return False
        if tcp_xyz is not None and np.linalg.norm(vp - np.asarray(tcp_xyz, dtype=float)) < VIEWPOINT_KEEPOUT_M:
            return False
        return not (known and float(obstacle_distance(vp[None], known)[0]) < VIEWPOINT_KEEPOUT_M)

    out = [vp for vp in (np.array([x, s * y, z]) for x, y, z in VIEWPOINTS) if clear(vp)]
    if not out:
        # none left on the side away from the goal (the arm stands at one already): the goal's
        # side -- a view from anywhere else can only shrink the unknown space the views share
        out = [vp for vp in (np.array([x, -s * y, z]) for x, y, z in VIEWPOINTS) if clear(vp)]
    return out


def observe_planner(planners: tuple[str, ...]) -> str:
    return OBSERVE_PLANNER if OBSERVE_PLANNER in planners else planners[0]
