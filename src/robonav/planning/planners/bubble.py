"""BubbleConnect: bidirectional RRT-Connect whose extensions are chains of certified free bubbles.

Every state the planner evaluates carries a *certificate* (its exact slacks per pair, see
:mod:`robonav.planning.scene`): along any joint direction ``u`` it is valid for a step of
``min(L / rmax(u), min_pairs slack / rate_pair(u))`` rad (the conservative-advancement bound of
:class:`robonav.planning.scene.LeverArms`). An extension from a tree node towards a target walks
from bubble to bubble: each step stays inside the certificate of the state it starts from, so the
motion it adds is certified *by construction* (no separate motion check), and, unlike OMPL's
RRT-Connect (whose motion validator can only accept or reject a whole edge), the progress made
before the arm gets close to an obstacle is kept as a new node. A node stores its certificate,
so every later extension from it starts with a free step.

Search (the structure of OMPL's RRTConnect; Kuffner & LaValle 2000):

* a start tree and a goal tree rooted at every goal configuration, grown alternately towards a
  uniform sample in :func:`robonav.planning.bounds.planning_bounds` (``range_rad`` at most);
* after each growth the other tree *connects*: it extends from its nearest node towards the new
  node until it reaches it (the two trees meet: path found) or is trapped;
* an extension is trapped when its next certified step moves no robot point more than
  ``stop_travel_m`` (the arm grazes an inflated obstacle): the last state kept is the farthest one
  whose own step was at least that large.

The path is start ... meeting node ... goal, simplified like the other planners'
(:mod:`robonav.planning.simplify`) and validated again by :func:`robonav.planning.plan` (the
common post-processing), so the guarantee does not rest on this module alone.
"""

from __future__ import annotations

import math
import time

import numpy as np

from robonav.planning.bounds import planning_bounds
from robonav.planning.planners.tree import NodeTree
from robonav.planning.scene import PlanningScene
from robonav.planning.simplify import simplify_path

_TRAPPED, _ADVANCED, _REACHED = 0, 1, 2


class _Tree(NodeTree):
    """Nodes (N, 7) [rad], parents, the root each node descends from, and each node's certificate."""

    def __init__(self, capacity: int = 512):
        super().__init__(capacity)
        self.cert: list = []

    def add(self, q: np.ndarray, parent: int, cert) -> int:
        self.cert.append(cert)
        return self._append(q, parent)

    def nearest(self, q: np.ndarray) -> int:
        return self.nearest_sq(q)[0]


class BubbleConnect:
    """RRT-Connect with certified-bubble extensions (see module doc)."""

    name = "BubbleConnect"
    anytime = False

    def __init__(self, range_rad: float = 3.0, stop_travel_m: float = 0.004, goal_bias: float = 0.15):
        self.range_rad = float(range_rad)
        self.goal_bias = float(goal_bias)
        self.stop_travel_m = float(stop_travel_m)

    # ------------------------------------------------------------------ certificates
    @staticmethod
    def _step_rad(cert, rates: list, rmax: float, la: float) -> float:
        """Certified step [rad] along a unit direction with per-pair ``rates`` [m/rad]."""
        ds = la / rmax
        if cert is None:
            return ds
        for s, c in zip(cert[0], cert[1]):
            rc = rates[c]
            if rc > 0.0:
                v = s / rc
                if v < ds:
                    ds = v
        return ds

    def _extend(self, scene: PlanningScene, tree: _Tree, i: int, target: np.ndarray, max_len: float,
                target_cert=None):
        """Walk from node ``i`` towards ``target`` (at most ``max_len`` rad); returns (result, node)."""
        q0 = tree.X[i]
        d = target - q0
        dist = float(math.sqrt(float(d @ d)))
        if dist < 1e-9:
            return _REACHED, i
        u = d / dist
        rates_v = scene.levers.rates(np.abs(u))
        rmax = float(rates_v.max())
        rates = rates_v.tolist()
        la = scene.lookahead_m
        goal_len = min(dist, max_len)
        reach_target = goal_len >= dist - 1e-12
        # the target's own certificate covers the last part of the way to it
        end_cover = self._step_rad(target_cert, rates, rmax, la) if (reach_target and target_cert is not None) else 0.0
        stop = self.stop_travel_m / rmax
        s, cert = 0.0, tree.cert[i]
        best_s, best_cert = 0.0, None
        while True:
            step = self._step_rad(cert, rates, rmax, la)
            if step < stop:
                break
            best_s, best_cert = s, cert          # the farthest state with a bubble worth leaving from
            if s + step >= goal_len - end_cover:
                if reach_target:
                    cert_t = target_cert if target_cert is not None else scene.certificate(target)
                    return _REACHED, tree.add(target.copy(), i, cert_t)
                q = q0 + goal_len * u
                return _ADVANCED, tree.add(q, i, scene.certificate(q))
            s += step
            cert = scene.certificate(q0 + s * u)
            if cert is not None and min(cert[0]) < 0.0:
                break                              # only rounding at a bubble's rim can do this
        if best_s <= 0.0:
            return _TRAPPED, i
        return _ADVANCED, tree.add(q0 + best_s * u, i, best_cert)

    # ------------------------------------------------------------------ search
    def solve(self, start, goals, scene: PlanningScene, deadline: float, seed: int, max_checks: int | None):
        rng = np.random.default_rng([int(seed), 0xB0B])
        start = np.asarray(start, dtype=float)
        lo, hi = planning_bounds(scene, start, goals)
        n0 = scene.n_checked
        ta, tb = _Tree(), _Tree()
        ta.add(start, -1, scene.certificate(start))
        for g in goals:
            g = np.asarray(g, dtype=float)
            tb.add(g, -1, scene.certificate(g))
        trees = [ta, tb]
        k = 0
        while time.perf_counter() < deadline and (max_checks is None or scene.n_checked - n0 < max_checks):
            grow, other = trees[k % 2], trees[(k + 1) % 2]
            k += 1
            if rng.random() < self.goal_bias:
                # towards a root of the other tree (a goal configuration, or the start)
                q_rand = other.X[int(rng.integers(len(goals) if other is tb else 1))].copy()
                res, new = self._extend(scene, grow, grow.nearest(q_rand), q_rand, math.inf)
            else:
                q_rand = rng.uniform(lo, hi)
                res, new = self._extend(scene, grow, grow.nearest(q_rand), q_rand, self.range_rad)
            if res == _TRAPPED:
                continue
            q_new = grow.X[new]
            j = other.nearest(q_new)
            while time.perf_counter() < deadline:
                res2, j = self._extend(scene, other, j, q_new, math.inf, target_cert=grow.cert[new])
                if res2 == _REACHED:
                    a_i, b_i = (new, j) if grow is ta else (j, new)
                    path = ta.branch(a_i)[::-1] + tb.branch(b_i)[1:]
                    return path, tb.root[b_i], ""
                if res2 == _TRAPPED:
                    break
        return [], None, f"BubbleConnect: no path within the budget ({ta.n} + {tb.n} nodes)"

    def simplify(self, path, scene: PlanningScene, deadline: float, seed: int, max_checks: int | None = None):
        return simplify_path(scene, path, deadline, seed, max_checks=max_checks)
