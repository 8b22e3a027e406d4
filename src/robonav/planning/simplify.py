"""Path simplification: OMPL's ``PathSimplifier`` vertex reduction plus budgeted shortcutting.

``simplify_path`` runs, on a piecewise-linear joint path that is already valid:

1. OMPL ``PathSimplifier.reduceVertices`` and ``collapseCloseVertices`` (random vertex-to-vertex
   connections), with the scene's certified motion validator;
2. random shortcuts between two *points* of the path (what OMPL's ``shortcutPath`` does; that
   method is not bound on its own in the wheels, and ``simplify()`` ends with a B-spline pass that
   multiplies the waypoints), each certified by conservative advancement. With
   ``preserve_clearance`` a shortcut is taken only if its smallest clearance is at least that of
   the part it replaces, or at least ``keep_m`` (the acceptance rule of OMPL's shortcutting under
   ``MaximizeMinClearanceObjective``, also not bound): used for BiTRRT so it keeps the clearance it
   found;
3. OMPL ``reduceVertices`` again (skipped with ``preserve_clearance``), then a pass that drops any
   waypoint whose neighbours connect directly (with the clearance rule if asked).

Budgets are counts of collision passes, so the result depends on the seed, not the machine. The
shortcut budget scales with what the search cost (:func:`shortcut_budget`): an easy query is not
charged 3,000 passes of shortcutting, and a path that is already nearly straight in joint space
(length at most ``SHORT_PATH_RATIO`` times the start-goal distance) gets no random shortcuts, only
the vertex reductions.
"""

from __future__ import annotations

import time

import numpy as np
from ompl import geometric as og

from robonav.planning.ompl_space import JointProblem
from robonav.planning.scene import PlanningScene
from robonav.planning.validation import _Tally, check_segment

#: Collision passes the shortcutting may spend (at most).
SHORTCUT_MAX_CHECKS = 3000
#: ... and at least, whatever the search cost.
SHORTCUT_MIN_CHECKS = 300
#: Shortcut passes per collision pass of the search (the budget scales with the query's difficulty).
SHORTCUT_PER_SEARCH_CHECK = 1.0
#: The random shortcuts stop after this many failures in a row (roboplan's convergence count).
SHORTCUT_MAX_FAILS = 20
#: A shortcut candidate is checked only if it shortens the path by this fraction of its length.
SHORTCUT_MIN_GAIN = 0.01
#: A path at most this much longer than the straight start-goal distance gets no random shortcuts.
SHORT_PATH_RATIO = 1.2


def shortcut_budget(search_checks: int) -> int:
    """Collision passes the shortcutting may spend after a search that cost ``search_checks``."""
    return int(min(SHORTCUT_MAX_CHECKS, max(SHORTCUT_MIN_CHECKS, SHORTCUT_PER_SEARCH_CHECK * search_checks)))


def _seg_clear(scene: PlanningScene, a, b, need_clearance: bool = True) -> tuple[bool, float]:
    if not need_clearance:
        return check_segment(scene, a, b), 0.0
    t = _Tally()
    ok = check_segment(scene, a, b, t)
    return ok, (t.min_clear if t.n else scene.lookahead_m)


def shortcut_path(scene: PlanningScene, path, seed: int, deadline: float, preserve_clearance: bool = False,
                  keep_m: float = 0.0, max_checks: int = SHORTCUT_MAX_CHECKS,
                  max_fails: int = SHORTCUT_MAX_FAILS) -> list[np.ndarray]:
    """Random point-to-point shortcuts (see module doc); returns a valid path."""
    rng = np.random.default_rng([int(seed), 0x5C])
    P = [np.asarray(q, dtype=float) for q in path]
    if len(P) < 3:
        return P
    clear = [_seg_clear(scene, a, b)[1] for a, b in zip(P[:-1], P[1:])] if preserve_clearance else [0.0] * (len(P) - 1)
    n0 = scene.n_checked
    fails = 0

    def accept(c_new, c_old) -> bool:
        return (not preserve_clearance) or c_new >= c_old - 1e-6 or c_new >= keep_m

    while len(P) > 2 and fails < max_fails and time.perf_counter() < deadline and scene.n_checked - n0 < max_checks:
        lengths = np.array([np.linalg.norm(b - a) for a, b in zip(P[:-1], P[1:])])
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        s1, s2 = np.sort(rng.uniform(0.0, cum[-1], 2))
        i = min(int(np.searchsorted(cum, s1, "right") - 1), len(lengths) - 1)
        j = min(int(np.searchsorted(cum, s2, "right") - 1), len(lengths) - 1)
        if j - i < 1:
            fails += 1
            continue
        qa = P[i] + (P[i + 1] - P[i]) * ((s1 - cum[i]) / max(lengths[i], 1e-12))
        qb = P[j] + (P[j + 1] - P[j]) * ((s2 - cum[j]) / max(lengths[j], 1e-12))
        if (s2 - s1) - float(np.linalg.norm(qb - qa)) < SHORTCUT_MIN_GAIN * cum[-1]:
            fails += 1         # not worth a check: it would shorten the path by less than the minimum gain
            continue
        ok, c_new = _seg_clear(scene, qa, qb, preserve_clearance)
        if ok and accept(c_new, min(clear[i:j + 1])):
            c_a = _seg_clear(scene, P[i], qa)[1] if preserve_clearance else 0.0
            c_b = _seg_clear(scene, qb, P[j + 1])[1] if preserve_clearance else 0.0
            P = P[:i + 1] + [qa, qb] + P[j + 1:]
            clear = clear[:i] + [c_a, c_new, c_b] + clear[j + 1:]
            fails = 0
        else:
            fails += 1
    # drop waypoints whose neighbours connect directly
    k = 1
    while k < len(P) - 1 and time.perf_counter() < deadline and scene.n_checked - n0 < 2 * max_checks:
        ok, c_new = _seg_clear(scene, P[k - 1], P[k + 1], preserve_clearance)
        if ok and accept(c_new, min(clear[k - 1], clear[k])):
            P = P[:k] + P[k + 1:]
            clear = clear[:k - 1] + [c_new] + clear[k + 1:]
        else:
            k += 1
    return P


def ompl_reduce(scene: PlanningScene, path, seed: int) -> list[np.ndarray]:
    """OMPL ``PathSimplifier.reduceVertices`` + ``collapseCloseVertices`` with the scene's validators."""
    prob = JointProblem(scene, path[0], [path[-1]], seed + 7919, (scene.q_lower, scene.q_upper))
    p = prob.path_to(path)
    ps = og.PathSimplifier(prob.si, prob.goal)
    ps.reduceVertices(p)
    ps.collapseCloseVertices(p)
    out = prob.path_from(p)
    out[0] = np.asarray(path[0], dtype=float)
    out[-1] = np.asarray(path[-1], dtype=float)
    prob.close()
    return out


def simplify_path(scene: PlanningScene, path, deadline: float, seed: int, preserve_clearance: bool = False,
                  keep_m: float = 0.0, max_checks: int | None = None) -> list[np.ndarray]:
    """The full simplification (see module doc); ``max_checks``: the shortcut budget (default
    ``SHORTCUT_MAX_CHECKS``)."""
    P = [np.asarray(q, dtype=float) for q in path]
    if len(P) < 3:
        return P
    if max_checks is None:
        max_checks = SHORTCUT_MAX_CHECKS
    if not preserve_clearance:
        P = ompl_reduce(scene, P, seed)
    straight = float(np.linalg.norm(P[-1] - P[0]))
    length = float(sum(np.linalg.norm(b - a) for a, b in zip(P[:-1], P[1:])))
    if length > SHORT_PATH_RATIO * straight:
        P = shortcut_path(scene, P, seed, deadline, preserve_clearance, keep_m, max_checks)
    if not preserve_clearance and len(P) > 2:
        P = ompl_reduce(scene, P, seed + 1)
    return P
