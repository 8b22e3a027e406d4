"""The octree read-back (``octree_io.read_leaves`` and ``OccupancyMap``'s dense grid) against
OctoMap's own per-cell lookups."""

from __future__ import annotations

import numpy as np
import octomap

from robonav.perception.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyMap
from robonav.perception.octree_io import KEY_CENTER, TREE_DEPTH, read_leaves


def _tree(seed: int, prune: bool) -> octomap.OcTree:
    rng = np.random.default_rng(seed)
    t = octomap.OcTree(0.02)
    origin = np.array([-0.5, 0.1, 0.8])
    for _ in range(2):
        ends = np.c_[rng.uniform(0.0, 0.9, 3000), rng.uniform(-0.6, 0.6, 3000), rng.uniform(0.0, 0.4, 3000)]
        t.insertPointCloud(ends, origin, maxrange=-1.0, lazy_eval=not prune)
    t.updateInnerOccupancy()
    return t


def test_leaves_are_octomaps_leaves():
    for seed, prune in ((0, False), (1, True)):
        t = _tree(seed, prune)
        leaves = read_leaves(t.write())
        assert len(leaves.packed) == t.getNumLeafNodes()
        assert leaves.keys.shape == (len(leaves.packed), 3)
        assert np.array_equal(leaves.keys[:, 1], leaves.axis(1))
        if prune:
            assert (leaves.depth < TREE_DEPTH).any()       # the pruned tree has coarse leaves
        rng = np.random.default_rng(seed)
        for i in rng.choice(len(leaves.packed), 300, replace=False):
            k = leaves.keys[i]
            centre = (k - KEY_CENTER + 0.5) * leaves.resolution_m if leaves.depth[i] == TREE_DEPTH else None
            if centre is None:                              # a coarse leaf: any cell inside it
                half = 1 << (TREE_DEPTH - 1 - int(leaves.depth[i]))
                centre = (k - half - KEY_CENTER + 0.5) * leaves.resolution_m
            assert np.isclose(t.search(centre).getLogOdds(), leaves.log_odds[i], atol=1e-6)


def test_grid_labels_are_octomaps_labels():
    m = OccupancyMap()
    rng = np.random.default_rng(3)
    ends = np.c_[rng.uniform(0.0, 0.9, 4000), rng.uniform(-0.6, 0.6, 4000), rng.uniform(0.0, 0.4, 4000)]
    m.tree.insertPointCloud(ends, np.array([-0.5, 0.1, 0.8]), maxrange=-1.0, lazy_eval=True)
    m.tree.updateInnerOccupancy()
    grid = m._read_grid()
    labels = grid.labels.ravel()
    assert (labels == FREE).any() and (labels == OCCUPIED).any() and (labels == UNKNOWN).any()
    centres = grid.centres()
    thr = m.tree.getOccupancyThresLog()
    for i in rng.choice(len(labels), 3000, replace=False):
        try:
            log_odds = m.tree.search(centres[i]).getLogOdds()
        except octomap.NullPointerException:                # no node: never observed
            log_odds = None
        want = UNKNOWN if log_odds is None else (OCCUPIED if log_odds >= thr else FREE)
        assert labels[i] == want, (i, centres[i])
