"""OMPL's geometric planners (RRTConnect, RRT*, PRM, ...) on the planning scene.

State validity and motion validity are the scene's (exact clearance; conservative advancement
for motions), plugged into OMPL as a ``StateValidityChecker`` and a ``MotionValidator`` subclass,
so OMPL never accepts an edge by discrete sampling. Goals are several IK solutions
(``ob.GoalStates``). Simplification is OMPL's ``PathSimplifier`` on the same validators.

Determinism: OMPL seeds every random generator it creates from a global seed generator;
``ou.RNG.setSeed`` re-seeds that generator (OMPL logs that sampling "will not be deterministic"
because generators created earlier are unaffected; ours are all created after the call), so the
same seed and scene give the same path, unless the wall-clock budget cuts a run short.
"""

from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from robonav.planning.planners.base import planning_bounds
from robonav.planning.scene import PlanningScene
from robonav.planning.validation import check_segment

ou.setLogLevel(ou.LOG_NONE)

#: Default extension range [rad] of the tree planners (joint-space distance per extension).
DEFAULT_RANGE_RAD = 1.0


def _q(state) -> np.ndarray:
    return np.array([state[0], state[1], state[2], state[3], state[4], state[5], state[6]])


class SceneValidity(ob.StateValidityChecker):
    """OMPL state validity on a :class:`PlanningScene` (``clearance``: the scene's slack)."""

    def __init__(self, si, scene: PlanningScene):
        super().__init__(si)
        self.scene = scene

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL name)
        return self.scene.is_valid(_q(state))

    def clearance(self, state) -> float:
        return self.scene.slack(_q(state))


class _Motion(ob.MotionValidator):
    def __init__(self, si, scene: PlanningScene):
        super().__init__(si)
        self.scene = scene

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL name)
        return check_segment(self.scene, _q(s1), _q(s2))


class JointStateSpace:
    """OMPL's 7-D joint space within ``lo`` .. ``hi`` [rad] and its space information, with the
    state validity checker on ``scene``; it owns the states it allocates. Subclasses add the motion
    validator and the checking resolution, then call ``self.si.setup()``."""

    def __init__(self, scene: PlanningScene, lo: np.ndarray, hi: np.ndarray):
        self.scene = scene
        self.space = ob.RealVectorStateSpace(7)
        b = ob.RealVectorBounds(7)
        for j in range(7):
            b.setLow(j, float(lo[j]))
            b.setHigh(j, float(hi[j]))
        self.space.setBounds(b)
        self.si = ob.SpaceInformation(self.space)
        self.validity = SceneValidity(self.si, scene)
        self.si.setStateValidityChecker(self.validity)
        self._states: list = []

    def state(self, q: np.ndarray):
        s = self.si.allocState()
        for j in range(7):
            s[j] = float(q[j])
        self._states.append(s)
        return s

    def path_from(self, path) -> list[np.ndarray]:
        return [_q(path.getState(i)) for i in range(path.getStateCount())]

    def path_to(self, qs: Sequence[np.ndarray]):
        p = og.PathGeometric(self.si)
        for q in qs:
            p.append(self.state(q))
        return p

    def close(self) -> None:
        # the Python wrappers own the states allocated here (freeing them too would double-free)
        self._states = []


class _Problem(JointStateSpace):
    """One OMPL problem: space, space information, validators, start and goal states."""

    def __init__(self, scene: PlanningScene, start: np.ndarray, goals: Sequence[np.ndarray], seed: int,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None):
        # re-seed OMPL's seed generator before anything allocates a random generator
        ou.RNG.setSeed(int(seed) % 2_000_000_000 + 1)
        lo, hi = bounds if bounds is not None else planning_bounds(scene, start, goals)
        super().__init__(scene, lo, hi)
        self.motion = _Motion(self.si, scene)
        self.si.setMotionValidator(self.motion)
        self.si.setStateValidityCheckingResolution(0.005)
        self.si.setup()
        self.pdef = ob.ProblemDefinition(self.si)
        self.pdef.addStartState(self.state(start))
        self.goal = ob.GoalStates(self.si)
        for g in goals:
            self.goal.addState(self.state(g))
        self.pdef.setGoal(self.goal)
        self.goals = [np.asarray(g, dtype=float) for g in goals]

    def goal_index(self, q_end: np.ndarray) -> int | None:
        d = [float(np.max(np.abs(q_end - g))) for g in self.goals]
        k = int(np.argmin(d))
        return k if d[k] < 1e-6 else None


def _terminator(deadline: float, scene: PlanningScene, max_checks: int | None) -> Callable[[], bool]:
    n0 = scene.n_checked

    def done() -> bool:
        if time.perf_counter() >= deadline:
            return True
        return max_checks is not None and scene.n_checked - n0 >= max_checks

    return done


#: Collision passes the simplifier may spend beyond its first full round (deterministic budget).
SIMPLIFY_MAX_CHECKS = 2500


def ompl_simplify(scene: PlanningScene, path: list[np.ndarray], deadline: float, seed: int,
                  bounds: tuple[np.ndarray, np.ndarray] | None = None,
                  max_checks: int = SIMPLIFY_MAX_CHECKS) -> list[np.ndarray]:
    """OMPL ``PathSimplifier.simplify`` (vertex reduction, shortcutting, vertex collapsing,
    B-spline smoothing, check-and-repair) on ``path`` with the scene's validators.

    It stops between its operations after ``max_checks`` collision passes (a count, so the result
    does not depend on the machine's load) or at ``deadline``; every operation keeps the path valid."""
    if bounds is None:
        bounds = (scene.q_lower, scene.q_upper)
    prob = _Problem(scene, path[0], [path[-1]], seed + 7919, bounds)
    try:
        p = prob.path_to(path)
        ps = og.PathSimplifier(prob.si, prob.goal)
        t_end = max(deadline, time.perf_counter() + 0.05)
        n_end = scene.n_checked + max_checks
        ptc = ob.PlannerTerminationCondition(lambda: time.perf_counter() >= t_end or scene.n_checked >= n_end)
        ps.simplify(p, ptc, False)
        out = prob.path_from(p)
        out[0] = np.asarray(path[0], dtype=float)
        out[-1] = np.asarray(path[-1], dtype=float)
        return out
    finally:
        prob.close()


class OMPLPlanner:
    """A registry entry for one OMPL geometric planner class."""

    def __init__(self, name: str, factory: Callable, configure: Callable | None = None, anytime: bool = False):
        self.name = name
        self._factory = factory
        self._configure = configure
        #: asymptotically optimal planners use the whole budget (they keep improving the path)
        self.anytime = anytime

    def solve(self, start, goals, scene, deadline, seed, max_checks):
        prob = _Problem(scene, start, goals, seed)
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

    def simplify(self, path, scene, deadline, seed):
        from robonav.planning.simplify import simplify_path

        return simplify_path(scene, path, deadline, seed)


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
        import heapq

        prob = _Problem(scene, start, goals, seed)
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
                X = np.array([_q(pd.getVertex(i).getState()) for i in range(n)])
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
