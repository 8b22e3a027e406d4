"""Read an OctoMap octree's leaves into numpy arrays, from the tree's own serialisation.

The Python bindings of OctoMap (``octomap-python``) read cells one at a time (``getLabels``,
``begin_leafs_bbx``: about 1 to 2.5 us per cell here, 0.1 to 0.3 s for a workspace). The tree's
full serialisation ``OcTree.write()`` (OctoMap's ``.ot`` format, written in C++ without changing
the tree) carries every node's log-odds, so all leaves are decoded here in one vectorised pass.

The ``.ot`` body (after the text header ending in ``data\\n``) lists the nodes in depth-first
pre-order; each node is a little-endian float32 log-odds followed by one byte whose bit ``i`` says
whether child ``i`` exists (OctoMap's ``OcTreeBaseImpl::writeNodesRecurs``). Child ``i`` of a node
at depth ``d`` with key ``k`` has, per axis ``a`` (x, y, z = bits 0, 1, 2 of ``i``), the key
``k + (bit ? o : -o)`` with ``o = 32768 >> (d + 1)``, and ``k + (bit ? 0 : -1)`` at the last level
(OctoMap's ``computeChildKey``). A node at depth ``d < 16`` covers the cell keys
``[k - 2^(15-d), k + 2^(15-d))`` per axis; a depth-16 leaf is the single cell ``k``, whose centre is
at ``(k - 32768 + 0.5) * resolution`` [m].

Decoding: the subtree of node ``i`` ends at the first ``j > i`` where the count of nodes still to be
read drops below its value before ``i`` (each node takes one pending slot and adds one per child),
so every node's next sibling is found by a grouped search; the keys then follow level by level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TREE_DEPTH = 16
KEY_CENTER = 32768
_RECORD = np.dtype([("value", "<f4"), ("children", "u1")])
#: child slot order: bits of each byte value (-1 padded) and their number
_BITS = np.full((256, 8), -1, np.intp)
for _m in range(256):
    _b = [i for i in range(8) if _m >> i & 1]
    _BITS[_m, :len(_b)] = _b
_COUNT = (_BITS >= 0).sum(axis=1)
#: keys are packed into one int64 (x << 32 | y << 16 | z) while walking the tree
_SHIFT = np.array([32, 16, 0])
_SLOT_UNIT = np.array([sum(((s >> a) & 1) << int(_SHIFT[a]) for a in range(3)) for s in range(8)], np.int64)
_ONES = sum(1 << int(s) for s in _SHIFT)


@dataclass(frozen=True)
class OctreeLeaves:
    """The leaves of an octree: ``packed`` (N,) int64 OctoMap keys (the node's centre key, see
    the module docstring) packed as ``x << 32 | y << 16 | z`` (``keys``: the same as (N, 3)),
    ``depth`` (N,) int8 (16 = one cell), ``log_odds`` (N,) float32, ``resolution_m`` the tree's
    cell size [m]."""

    packed: np.ndarray
    depth: np.ndarray
    log_odds: np.ndarray
    resolution_m: float

    def axis(self, a: int) -> np.ndarray:
        """Key component ``a`` (0, 1, 2 = x, y, z) of every leaf, (N,) int64."""
        return (self.packed >> int(_SHIFT[a])) & 0xFFFF

    @property
    def keys(self) -> np.ndarray:
        """(N, 3) int64 OctoMap keys."""
        return np.stack([self.axis(a) for a in range(3)], axis=1)


def read_leaves(data: bytes) -> OctreeLeaves:
    """Decode ``OcTree.write()`` bytes (the ``.ot`` format of an ``OcTree``) into its leaves."""
    start = data.find(b"data\n")
    if not data.startswith(b"# Octomap OcTree file") or start < 0:
        raise ValueError("not an OctoMap .ot stream (OcTree.write())")
    header = data[:start].decode("ascii", "replace").splitlines()
    if "id OcTree" not in header:
        raise ValueError(f"unsupported octree type: {[h for h in header if h.startswith('id ')]}")
    res = float(next(h.split()[1] for h in header if h.startswith("res ")))
    body = data[start + 5:]
    if len(body) % _RECORD.itemsize:
        raise ValueError("truncated .ot stream")
    rec = np.frombuffer(body, dtype=_RECORD)
    n = len(rec)
    if n == 0:
        return OctreeLeaves(np.zeros(0, np.int64), np.zeros(0, np.int8), np.zeros(0, np.float32), res)
    mask = rec["children"].astype(np.intp)
    nchild = _COUNT[mask]
    # pending[j]: nodes still to be read before node j (pending[n] == 0 for a well-formed stream)
    pending = np.empty(n + 1, np.int64)
    pending[0] = 1
    np.cumsum(nchild - 1, out=pending[1:])
    pending[1:] += 1
    if pending[-1] != 0 or pending[:-1].min() < 1:
        raise ValueError("malformed .ot stream (node count does not close the tree)")
    # end[i]: first j > i with pending[j] == pending[i] - 1 (the node after i's subtree)
    # (pending is at most 7 per level + 1: as int16 numpy's stable sort is a radix sort)
    order = np.argsort(pending.astype(np.int16) if pending.max() < 2 ** 15 else pending, kind="stable")
    bounds = np.concatenate([[0], np.cumsum(np.bincount(pending))])
    end = np.empty(n, np.intp)
    for v in range(1, len(bounds) - 1):
        group = order[bounds[v]:bounds[v + 1]]
        group = group[group < n]
        target = order[bounds[v - 1]:bounds[v]]
        end[group] = target[np.searchsorted(target, group + 1)]
    key = np.zeros(n, np.int64)
    depth = np.zeros(n, np.int8)
    key[0] = KEY_CENTER * _ONES
    frontier = np.zeros(1, np.intp)
    d = 0
    while len(frontier):
        off = KEY_CENTER >> (d + 1)
        step = 2 * off * _SLOT_UNIT - off * _ONES if off else _SLOT_UNIT - _ONES
        parent = frontier[nchild[frontier] > 0]
        pos = parent + 1                       # first child follows its parent
        nxt = []
        for k in range(8):
            if k > 0:                          # the next sibling starts where the previous subtree ends
                sel = nchild[parent] > k
                parent, pos = parent[sel], end[pos[sel]]
            if not len(parent):
                break
            key[pos] = key[parent] + step[_BITS[mask[parent], k]]
            nxt.append(pos)
        frontier = np.concatenate(nxt) if nxt else np.zeros(0, np.intp)
        d += 1
        depth[frontier] = d
        if d > TREE_DEPTH and len(frontier):
            raise ValueError("malformed .ot stream (deeper than 16 levels)")
    leaf = nchild == 0
    return OctreeLeaves(packed=key[leaf], depth=depth[leaf], log_odds=rec["value"][leaf].copy(), resolution_m=res)
