"""BiTRRT: bidirectional transition-based RRT (Devaurs, Simeon, Cortes, ICRA 2013 / T-ASE 2016).

OMPL's Python wheels do not bind BiTRRT, so it is implemented here against the same interfaces
(the scene's exact validity and certified motions), following OMPL's C++ BiTRRT:

* two trees (start, and a forest rooted at every goal configuration) grown alternately towards a
  uniform sample, each extension at most ``range_rad`` long;
* the *transition test* on the cost map: a motion whose cost increase ``dc`` (mechanical-work
  cost: the positive part of the state-cost increase, plus a tiny length term) is accepted iff
  ``exp(-dc / T) > 0.5``; on success the temperature falls by ``exp(dc / (0.1 * cost range))``,
  on failure it rises by ``temp_change_factor``;
* *minimum expansion control*: refinement extensions (shorter than ``frontier_threshold``) are
  rejected once they exceed ``frontier_node_ratio`` of the frontier ones;
* after each extension the other tree greedily extends towards the new node (each step a
  transition-tested extension); meeting it closes the path.

The cost map is clearance: ``c(q) = (L - min(phi(q), L)) / L`` with ``phi`` the clearance to the
inflated obstacles and ``L`` the scene's look-ahead, so c = 0 in wide free space and 1 on an
inflated surface; BiTRRT therefore climbs towards obstacles only when it has to and prefers wide
passages. Its path is simplified by :func:`robonav.planning.simplify.simplify_path` with
``preserve_clearance``: a shortcut is taken only if it keeps the clearance of the part it replaces
(or a share ``clearance_keep`` of the look-ahead), so shortcuts do not throw that clearance away.

One deviation from OMPL, for speed: the new state's validity and cost come from one collision
pass, and the transition test runs before the (longer) certified motion check, which therefore
only runs for valid states whose transition was accepted.
"""

from __future__ import annotations

import math
import time

import numpy as np

from robonav.planning.bounds import planning_bounds
from robonav.planning.planners.tree import NodeTree
from robonav.planning.scene import PlanningScene
from robonav.planning.simplify import simplify_path
from robonav.planning.validation import check_segment

_TRAPPED, _ADVANCED, _REACHED = 0, 1, 2


class _Tree(NodeTree):
    """Nodes with the cost (clearance cost) of each."""

    def __init__(self, dof: int = 7, capacity: int = 1024):
        super().__init__(capacity, dof)
        self.cost: list[float] = []

    def add(self, q: np.ndarray, parent: int, cost: float) -> int:
        self.cost.append(cost)
        return self._append(q, parent)

    def nearest(self, q: np.ndarray) -> tuple[int, float]:
        i, d2 = self.nearest_sq(q)
        return i, math.sqrt(d2)


class BiTRRT:
    """BiTRRT with clearance as the cost (see module doc). Parameters follow OMPL's names."""

    name = "BiTRRT"
    anytime = False

    def __init__(self, range_rad: float = 0.5, init_temperature: float = 100.0, temp_change_factor: float = 0.1,
                 cooling: float = 0.3,
                 frontier_threshold: float | None = None, frontier_node_ratio: float = 0.1,
                 path_length_weight: float = 1e-5, connection_range_factor: float = 10.0,
                 clearance_keep: float = 0.8):
        self.range_rad = float(range_rad)
        self.cooling = float(cooling)
        self.init_temperature = float(init_temperature)
        self.temp_change = math.exp(float(temp_change_factor))
        self.frontier_threshold = frontier_threshold
        self.frontier_node_ratio = float(frontier_node_ratio)
        self.path_length_weight = float(path_length_weight)
        self.connection_range = connection_range_factor * self.range_rad
        self.clearance_keep = float(clearance_keep)

    # ------------------------------------------------------------------ cost map
    @staticmethod
    def state_cost(scene: PlanningScene, q: np.ndarray) -> tuple[bool, float]:
        """(valid, c(q)) from one collision pass: c = (L - min(phi, L)) / L."""
        L = scene.lookahead_m
        r = scene.evaluate(q)
        if r is None:
            return True, 0.0
        slack, _, obstacle = r
        if min(slack) < 0.0:
            return False, 1.0
        phi = L
        for s, o in zip(slack, obstacle):
            if o >= 0 and s < phi:
                phi = s
        return True, (L - phi) / L

    # ------------------------------------------------------------------ search
    def solve(self, start, goals, scene: PlanningScene, deadline: float, seed: int, max_checks: int | None):
        rng = np.random.default_rng([int(seed), 0xB17])
        lo, hi = planning_bounds(scene, np.asarray(start), goals)
        extent = float(np.linalg.norm(hi - lo))
        frontier_threshold = self.frontier_threshold if self.frontier_threshold is not None else 0.01 * extent
        n0 = scene.n_checked
        self._temp = self.init_temperature
        self._best, self._worst = math.inf, -math.inf
        self._frontier, self._nonfrontier = 1, 0

        t_start, t_goal = _Tree(), _Tree()
        ok, c = self.state_cost(scene, np.asarray(start, dtype=float))
        t_start.add(np.asarray(start, dtype=float), -1, c)
        self._note_cost(c)
        goal_roots = []
        for g in goals:
            ok, c = self.state_cost(scene, np.asarray(g, dtype=float))
            goal_roots.append(t_goal.add(np.asarray(g, dtype=float), -1, c))
            self._note_cost(c)

        trees = [t_start, t_goal]
        a = 0
        while time.perf_counter() < deadline and (max_checks is None or scene.n_checked - n0 < max_checks):
            q_rand = rng.uniform(lo, hi)
            ta, tb = trees[a], trees[1 - a]
            near, d = ta.nearest(q_rand)
            res, new = self._extend(scene, ta, near, q_rand, d, frontier_threshold, from_start=(a == 0))
            if res != _TRAPPED:
                hit = self._connect(scene, tb, ta.X[new], frontier_threshold, from_start=(a != 0), deadline=deadline)
                if hit is not None:
                    ia, ib = (new, hit) if a == 0 else (hit, new)
                    path = t_start.branch(ia)[::-1] + t_goal.branch(ib)
                    k = goal_roots.index(t_goal.root[ib])
                    return path, k, ""
            a = 1 - a
        return [], None, f"BiTRRT: no path within the budget ({t_start.n} + {t_goal.n} nodes)"

    def _note_cost(self, c: float) -> None:
        self._best = min(self._best, c)
        self._worst = max(self._worst, c)

    def _transition(self, dcost: float) -> bool:
        if dcost < 1e-4:
            return True
        if math.exp(-dcost / self._temp) > 0.5:
            rng_c = self._worst - self._best
            if abs(rng_c) > 1e-4:
                self._temp /= math.exp(dcost / (self.cooling * rng_c))
            return True
        self._temp *= self.temp_change
        return False

    def _extend(self, scene, tree: _Tree, near: int, target: np.ndarray, d: float, frontier_threshold: float,
                from_start: bool) -> tuple[int, int]:
        q_near = tree.X[near]
        reach = True
        if d > self.range_rad:
            target = q_near + (target - q_near) * (self.range_rad / d)
            d = self.range_rad
            reach = False
        if d < 1e-9:
            return _TRAPPED, -1
        ok, c_new = self.state_cost(scene, target)
        if not ok:
            return _TRAPPED, -1
        c_near = tree.cost[near]
        # mechanical work: climbing the cost map in the direction of motion (start tree: near -> new)
        climb = (c_new - c_near) if from_start else (c_near - c_new)
        dcost = max(0.0, climb) + self.path_length_weight * d
        if not self._transition(dcost):
            return _TRAPPED, -1
        if not check_segment(scene, q_near, target):
            return _TRAPPED, -1
        # minimum expansion control
        if d > frontier_threshold:
            self._frontier += 1
        else:
            if self._nonfrontier / self._frontier > self.frontier_node_ratio:
                return _TRAPPED, -1
            self._nonfrontier += 1
        new = tree.add(target, near, c_new)
        self._note_cost(c_new)
        return (_REACHED if reach else _ADVANCED), new

    def _connect(self, scene, tree: _Tree, q_target: np.ndarray, frontier_threshold: float, from_start: bool,
                 deadline: float) -> int | None:
        near, d = tree.nearest(q_target)
        if d > self.connection_range:
            return None
        while time.perf_counter() < deadline:
            res, new = self._extend(scene, tree, near, q_target, d, frontier_threshold, from_start)
            if res == _REACHED:
                return new
            if res == _TRAPPED:
                return None
            near = new
            d = float(np.linalg.norm(q_target - tree.X[near]))
        return None

    # ------------------------------------------------------------------ post-processing
    def simplify(self, path, scene: PlanningScene, deadline: float, seed: int, max_checks: int | None = None):
        """OMPL vertex reduction, then clearance-preserving shortcuts (see :mod:`robonav.planning.simplify`)."""
        return simplify_path(scene, path, deadline, seed, preserve_clearance=True, keep_m=self.clearance_keep * scene.lookahead_m,
                             max_checks=max_checks)
