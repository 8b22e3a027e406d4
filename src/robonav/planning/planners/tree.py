"""The node store of the tree planners written here (BiTRRT, BubbleConnect): configurations in
a growable (N, 7) array [rad], each node's parent (-1 for a root) and the root it descends from.
Planners subclass it to keep their own per-node data (a cost, a certificate)."""

from __future__ import annotations

import numpy as np


class NodeTree:
    def __init__(self, capacity: int = 512, dof: int = 7):
        self.X = np.zeros((capacity, dof))
        self.parent: list[int] = []
        self.root: list[int] = []     # index of the root each node descends from
        self.n = 0

    def _append(self, q: np.ndarray, parent: int) -> int:
        """Store ``q`` as a child of ``parent`` (-1: a new root); returns its index."""
        if self.n == len(self.X):
            self.X = np.vstack([self.X, np.zeros_like(self.X)])
        i = self.n
        self.X[i] = q
        self.parent.append(parent)
        self.root.append(i if parent < 0 else self.root[parent])
        self.n += 1
        return i

    def nearest_sq(self, q: np.ndarray) -> tuple[int, float]:
        """The node nearest ``q`` (Euclidean in joint space) and its squared distance [rad^2]."""
        d = self.X[:self.n] - q
        d2 = np.einsum("ij,ij->i", d, d)
        i = int(np.argmin(d2))
        return i, float(d2[i])

    def branch(self, i: int) -> list[np.ndarray]:
        """The configurations from node ``i`` up to its root (node ... root)."""
        out = []
        while i >= 0:
            out.append(self.X[i].copy())
            i = self.parent[i]
        return out
