"""OMPL's geometric planners (RRTConnect, RRT*, PRM, ...) on the planning scene.

State validity and motion validity are the scene's (exact clearance; conservative advancement
for motions), plugged into OMPL as a ``StateValidityChecker`` and a ``MotionValidator`` subclass,
so OMPL never accepts an edge by discrete sampling. Goals are several IK solutions
(``ob.GoalStates``); the space and validators are :mod:`robonav.planning.ompl_space`.
Simplification: :mod:`robonav.planning.simplify`.

Determinism: OMPL seeds every random generator it creates from a global seed generator;
``ou.RNG.setSeed`` re-seeds that generator (OMPL logs that sampling "will not be deterministic"
because generators created earlier are unaffected; ours are all created after the call), so the
same seed and scene give the same path, unless the wall-clock budget cuts a run short.
"""

from __future__ import annotations

import heapq
import time
from typing import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from robonav.planning.ompl_space import JointProblem, joint_vector
from robonav.planning.scene import PlanningScene
from robonav.planning.simplify import simplify_path
from robonav.planning.validation import check_segment

ou.setLogLevel(ou.LOG_NONE)

#: Default extension range [rad] of the tree planners (joint-space distance per extension).
DEFAULT_RANGE_RAD = 1.0


def _terminator(deadline: float, scene: PlanningScene, max_checks: int | None) -> Callable[[], bool]:
    n0 = scene.n_checked

    def done() -> bool:
        if time.perf_counter() >= deadline:
            return True
        return max_checks is not None and scene.n_checked - n0 >= max_checks

    return done


class OMPLPlanner:
    """A registry entry for one OMPL geometric planner class."""

    def __init__(self, name: str, factory: Callable, configure: Callable | None = None, anytime: bool = False):
        self.name = name
        self._factory = factory
        self._configure = configure
        #: asymptotically optimal planners use the whole budget (they keep improving the path)
        self.anytime = anytime

    def solve(self, start, goals, scene, deadline, seed, max_checks):
        prob = JointProblem(scene, start, goals, seed)
        try:
            planner = self._factory(prob.si)
            if self._configure is not None:
                self._configure(planner)
            planner.setProblemDefinition(prob.pdef)
            planner.setup()
            planner.solve(ob.PlannerTerminationCondition(_terminator(deadline, scene, max_checks)))
            if not prob.pdef.hasExactSolution():
                return [], None, f"{self.name}: no exact solution within the budget"
            path = prob.path_from(prob.pdef.getSolutionPath())
            k = prob.goal_index(path[-1])
            if k is None:
                return [], None, f"{self.name}: the solution does not end at a goal configuration"
            return path, k, ""
        finally:
            prob.close()

    def simplify(self, path, scene, deadline, seed, max_checks=None):
        return simplify_path(scene, path, deadline, seed, max_checks=max_checks)


class OMPLRoadmapPlanner(OMPLPlanner):
    """PRM / PRM*: OMPL builds the roadmap (``growRoadmap`` / ``expandRoadmap``, in this thread),
    the query runs here: start and goals join their nearest milestones by certified motions and
    Dijkstra searches the roadmap.

    OMPL's ``PRM::solve`` grows the roadmap in a second thread while the calling thread waits
    holding Python's interpreter lock, which the second thread needs for every validity callback
    (a deadlock with Python validators); driving the roadmap from one thread avoids it.
    """

    K_CONNECT = 10

    def solve(self, start, goals, scene, deadline, seed, max_checks):
        prob = JointProblem(scene, start, goals, seed)
        try:
            prm = self._factory(prob.si)
            prm.setProblemDefinition(prob.pdef)
            prm.setup()
            done = _terminator(deadline, scene, max_checks)
            ends = [np.asarray(start, dtype=float)] + [np.asarray(g, dtype=float) for g in goals]
            links: dict[tuple[int, int], bool] = {}    # (end index, milestone index) -> motion valid
            slice_s = 0.02
            while not done():
                t_end = min(deadline, time.perf_counter() + slice_s)
                prm.growRoadmapPtc(ob.PlannerTerminationCondition(lambda: done() or time.perf_counter() >= t_end))
                if not done():
                    prm.expandRoadmap(max(1e-3, min(0.5 * slice_s, deadline - time.perf_counter())))
                slice_s = min(0.2, slice_s * 1.5)
                pd = ob.PlannerData(prob.si)
                prm.getPlannerData(pd)
                n = pd.numVertices()
                if n == 0:
                    continue
                X = np.array([joint_vector(pd.getVertex(i).getState()) for i in range(n)])
                adj = [pd.getEdges(i) for i in range(n)]
                # connect the query ends to their nearest milestones (certified motions)
                end_adj: list[list[int]] = []
                for e, q in enumerate(ends):
                    near = np.argsort(np.linalg.norm(X - q, axis=1))[: self.K_CONNECT]
                    ok = []
                    for v in near.tolist():
                        key = (e, v)
                        if key not in links:
                            links[key] = check_segment(scene, q, X[v])
                        if links[key]:
                            ok.append(v)
                    end_adj.append(ok)
                # Dijkstra from the start over the roadmap to any goal end
                S, G = n, n + 1
                dist = {S: 0.0}
                prev: dict[int, int] = {}
                goal_of: dict[int, int] = {}
                for gi, lst in enumerate(end_adj[1:]):
                    for v in lst:
                        goal_of.setdefault(v, gi)
                heap = [(0.0, S)]
                found = None
                while heap:
                    dcur, u = heapq.heappop(heap)
                    if dcur > dist.get(u, np.inf):
                        continue
                    if u == G:
                        found = u
                        break
                    qu = ends[0] if u == S else X[u]
                    nbrs = end_adj[0] if u == S else adj[u]
                    for v in nbrs:
                        nd = dcur + float(np.linalg.norm(X[v] - qu))
                        if nd < dist.get(v, np.inf):
                            dist[v], prev[v] = nd, u
                            heapq.heappush(heap, (nd, v))
                    if u != S and u in goal_of:
                        gi = goal_of[u]
                        nd = dcur + float(np.linalg.norm(ends[1 + gi] - X[u]))
                        if nd < dist.get(G, np.inf):
                            dist[G], prev[G] = nd, u
                            goal_of[G] = gi
                            heapq.heappush(heap, (nd, G))
                if found is not None:
                    chain = []
                    u = prev[G]
                    while u != S:
                        chain.append(X[u].copy())
                        u = prev[u]
                    gi = goal_of[G]
                    return [ends[0]] + chain[::-1] + [ends[1 + gi]], gi, ""
            return [], None, f"{self.name}: no roadmap path within the budget"
        finally:
            prob.close()


def _ranged(r: float = DEFAULT_RANGE_RAD):
    def cfg(p):
        p.setRange(r)
    return cfg


def ompl_registry() -> dict[str, OMPLPlanner]:
    """The OMPL planners worth having for a 7-DOF arm in clutter (all bound in OMPL's wheels)."""
    entries = [
        OMPLPlanner("RRTConnect", og.RRTConnect, _ranged()),
        OMPLPlanner("RRT", og.RRT, _ranged()),
        OMPLPlanner("KPIECE1", og.KPIECE1, _ranged()),
        OMPLPlanner("BKPIECE1", og.BKPIECE1, _ranged()),
        OMPLRoadmapPlanner("PRM", og.PRM),
        OMPLPlanner("RRTstar", og.RRTstar, _ranged(), anytime=True),
        OMPLPlanner("InformedRRTstar", og.InformedRRTstar, _ranged(), anytime=True),
        OMPLRoadmapPlanner("PRMstar", og.PRMstar),
        OMPLPlanner("BITstar", og.BITstar, anytime=True),
        # not AORRTC: in ompl 2.0 its solve() can loop without polling the termination condition
        # (S3 seed 0 goal 3, and this suite's S4 query), so no deadline holds for it
    ]
    return {e.name: e for e in entries}
