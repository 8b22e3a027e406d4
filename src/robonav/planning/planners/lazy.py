"""LazyRRTConnect: RRT-Connect that scans its edges coarsely and certifies only the path it returns.

Search (the structure of OMPL's RRTConnect, Kuffner & LaValle 2000, with roboplan's extension
step): a start tree and a goal tree rooted at every goal configuration grow alternately; each
iteration extends one tree by at most ``range_rad`` towards a uniform sample, and the other tree
then *connects* greedily (steps of ``range_rad``) towards the new node until it reaches it or is
blocked. An edge enters a tree when :func:`robonav.planning.validation.scan_segment` finds no
violation at states at most ``scan_travel_m`` apart (any robot point, the lever-arm bound); every
scanned state also certifies the part of the edge its exact slacks cover, so in open space an
edge is certified by the scan itself and only the parts near obstacles remain as *gaps*.

When the trees meet, the path's edges are certified lazily (Bohlin & Kavraki's lazy collision
checking): only their gaps are refined, by conservative advancement
(:func:`robonav.planning.validation.certify_gaps`). An edge whose gaps do not certify is cut from
its tree together with the nodes beyond it, and the search goes on; an edge certified once stays
certified. The path returned therefore consists of certified edges only, and the common
post-processing of :func:`robonav.planning.plan` validates it again.

Why not OMPL's RRTConnect with this validator: OMPL asks a motion validator for a final yes/no per
edge and keeps what it accepted, so a provisional answer cannot be revised later.
"""

from __future__ import annotations

import math
import time

import numpy as np

from robonav.planning.bounds import planning_bounds
from robonav.planning.scene import PlanningScene
from robonav.planning.simplify import simplify_path
from robonav.planning.validation import certify_gaps, scan_segment

#: Largest travel of any robot point between two scanned states [m] (the inflation is 2 cm or more).
SCAN_TRAVEL_M = 0.03


class _Tree:
    """Nodes (N, 7) [rad] with parent, children, evaluation (certificate) and the edge from the
    parent: its uncertified gaps (``[]`` once certified) and the scan's smallest slack / clearance."""

    def __init__(self, capacity: int = 256):
        self.X = np.zeros((capacity, 7))
        self.alive = np.zeros(capacity, dtype=bool)
        self.parent: list[int] = []
        self.children: list[list[int]] = []
        self.root: list[int] = []
        self.cert: list = []
        self.gaps: list = []
        self.known: list = []
        self.n = 0
        self.n_cut = 0

    def add(self, q: np.ndarray, parent: int, cert, gaps=(), known=(math.inf, math.inf)) -> int:
        if self.n == len(self.X):
            self.X = np.vstack([self.X, np.zeros_like(self.X)])
            self.alive = np.concatenate([self.alive, np.zeros_like(self.alive)])
        i = self.n
        self.X[i] = q
        self.alive[i] = True
        self.parent.append(parent)
        self.children.append([])
        self.root.append(i if parent < 0 else self.root[parent])
        self.cert.append(cert)
        self.gaps.append(list(gaps))
        self.known.append(known)
        if parent >= 0:
            self.children[parent].append(i)
        self.n += 1
        return i

    def nearest(self, q: np.ndarray) -> int:
        if self.n == 1:
            return 0
        d = self.X[:self.n] - q
        d2 = np.einsum("ij,ij->i", d, d)
        if self.n_cut:
            d2[~self.alive[:self.n]] = np.inf
        return int(np.argmin(d2))

    def branch(self, i: int) -> list[int]:
        out = []
        while i >= 0:
            out.append(i)
            i = self.parent[i]
        return out        # node ... root

    def cut(self, i: int) -> None:
        """Remove node ``i`` and everything below it."""
        stack = [i]
        while stack:
            k = stack.pop()
            self.alive[k] = False
            self.n_cut += 1
            stack.extend(self.children[k])
        p = self.parent[i]
        if p >= 0:
            self.children[p].remove(i)


class _Samples:
    """Uniform samples in [lo, hi] (7,) [rad], drawn from ``rng`` in blocks (one numpy call per
    block instead of one per sample; the sequence depends only on the generator's seed)."""

    def __init__(self, rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray, block: int = 256):
        self.rng, self.lo, self.hi, self.block = rng, lo, hi, block
        self.buf = np.empty((0, 7))
        self.k = 0

    def next(self) -> np.ndarray:
        if self.k == len(self.buf):
            self.buf = self.rng.uniform(self.lo, self.hi, size=(self.block, 7))
            self.k = 0
        self.k += 1
        return self.buf[self.k - 1]


class LazyRRTConnect:
    """RRT-Connect with coarse scans and lazy certification (see module doc)."""

    name = "LazyRRTConnect"
    anytime = False

    def __init__(self, range_rad: float = 3.0, scan_travel_m: float = SCAN_TRAVEL_M):
        self.range_rad = float(range_rad)
        self.scan_travel_m = float(scan_travel_m)

    def _extend(self, scene: PlanningScene, tree: _Tree, i: int, target: np.ndarray, max_len: float,
                target_cert=None) -> tuple[bool, int, bool]:
        """One edge from node ``i`` towards ``target`` (at most ``max_len`` rad): (added, node, reached)."""
        q0 = tree.X[i]
        d = target - q0
        dist = float(math.sqrt(float(d @ d)))
        if dist < 1e-12:
            return False, i, True
        reach = dist <= max_len
        q1 = target.copy() if reach else q0 + d * (max_len / dist)
        scan = scan_segment(scene, q0, q1, self.scan_travel_m, cert_a=tree.cert[i],
                            cert_b=target_cert if reach else None)
        if not scan.ok:
            return False, i, False
        j = tree.add(q1, i, scan.cert_b, scan.gaps, (scan.min_slack_m, scan.min_clearance_m))
        return True, j, reach

    def _certify(self, scene: PlanningScene, tree: _Tree, nodes: list[int]) -> bool:
        """Certify the edges into ``nodes`` (root first); on failure cut the first bad edge."""
        for k in nodes:
            if tree.parent[k] < 0 or not tree.gaps[k]:
                continue
            p = tree.parent[k]
            if certify_gaps(scene, tree.X[p], tree.X[k], tree.gaps[k], known=tree.known[k]):
                tree.gaps[k] = []
            else:
                tree.cut(k)
                return False
        return True

    def solve(self, start, goals, scene: PlanningScene, deadline: float, seed: int, max_checks: int | None):
        rng = np.random.default_rng([int(seed), 0x1A2C])
        start = np.asarray(start, dtype=float)
        lo, hi = planning_bounds(scene, start, goals)
        samples = _Samples(rng, lo, hi)
        n0 = scene.n_checked
        ta, tb = _Tree(), _Tree()
        ta.add(start, -1, scene.certificate(start))
        for g in goals:
            g = np.asarray(g, dtype=float)
            tb.add(g, -1, scene.certificate(g))
        trees = (ta, tb)
        k = 0
        cuts = 0
        while time.perf_counter() < deadline and (max_checks is None or scene.n_checked - n0 < max_checks):
            grow, other = trees[k % 2], trees[(k + 1) % 2]
            q_rand = samples.next()
            added, new, _ = self._extend(scene, grow, grow.nearest(q_rand), q_rand, self.range_rad)
            if not added:
                continue              # the same tree again: the trees take turns by successful extensions
            k += 1
            q_new = grow.X[new]
            j = other.nearest(q_new)
            while time.perf_counter() < deadline:
                added, j, reached = self._extend(scene, other, j, q_new, self.range_rad, target_cert=grow.cert[new])
                if not added:
                    break
                if reached:
                    a_i, b_i = (new, j) if grow is ta else (j, new)
                    ok_a = self._certify(scene, ta, ta.branch(a_i)[::-1])
                    ok_b = ok_a and self._certify(scene, tb, tb.branch(b_i)[::-1])
                    if ok_a and ok_b:
                        path = [ta.X[i].copy() for i in ta.branch(a_i)[::-1]] + \
                               [tb.X[i].copy() for i in tb.branch(b_i)[1:]]
                        return path, tb.root[b_i], ""
                    cuts += 1
                    break
        return [], None, (f"LazyRRTConnect: no path within the budget ({int(ta.alive.sum())} + {int(tb.alive.sum())} "
                          f"nodes, {cuts} edges cut by certification)")

    def simplify(self, path, scene: PlanningScene, deadline: float, seed: int, max_checks: int | None = None):
        return simplify_path(scene, path, deadline, seed, max_checks=max_checks)
