"""An open bin (MotionBenchMaker's ``box``): a tote with 1 cm walls on a pedestal, picked from above.

The bin's inner size is 0.30-0.40 x 0.26-0.34 m, walls 0.16-0.22 m high, at 0.45-0.60 m and
azimuth +-(20..60) deg; a second, lower bin stands on the other side. Targets are 5-8 cm above a
bin's bottom, the tool pointing down (fingers along or across the bin at random). Queries: home ->
the first bin, one corner of it -> another, the first bin -> the second (over both rims).
"""

from __future__ import annotations

import math

import numpy as np

from robonav.bench.hard.layout import Layout, Placement, downward_approach, side_sign, uniform

WALL_M = 0.01


def _bin(rng, pl: Placement, tag: str, prims: list, targets: list, n_targets: int):
    lx, ly = uniform(rng, 0.30, 0.40), uniform(rng, 0.26, 0.34)
    zb = uniform(rng, 0.05, 0.18)
    hw = uniform(rng, 0.16, 0.22)
    t, hy = WALL_M, ly / 2
    prims += [pl.box(f"{tag}_stand", "bin stand", (0, -hy - t, 0), (lx + 2 * t, hy + t, zb)),
              pl.box(f"{tag}_near", "bin wall", (0, -hy - t, zb), (t, hy + t, zb + hw)),
              pl.box(f"{tag}_far", "bin wall", (lx + t, -hy - t, zb), (lx + 2 * t, hy + t, zb + hw)),
              pl.box(f"{tag}_left", "bin wall", (t, hy, zb), (lx + t, hy + t, zb + hw)),
              pl.box(f"{tag}_right", "bin wall", (t, -hy - t, zb), (lx + t, -hy, zb + hw))]
    for _ in range(n_targets):
        x, y = uniform(rng, t + 0.09, lx + t - 0.09), uniform(rng, -hy + 0.07, hy - 0.07)
        fingers = pl.yaw + (0.0 if rng.random() < 0.5 else math.pi / 2)
        targets.append(pl.target(f"{tag}", (x, y, zb + uniform(rng, 0.05, 0.08)),
                                 downward_approach(fingers, math.radians(uniform(rng, -10.0, 10.0)))))


def bin_pick(rng: np.random.Generator) -> Layout:
    side = side_sign(rng)
    prims: list = []
    targets: list = []
    _bin(rng, Placement.facing_robot(uniform(rng, 0.42, 0.52), side * math.radians(uniform(rng, 25.0, 55.0))),
         "bin1", prims, targets, 2)
    _bin(rng, Placement.facing_robot(uniform(rng, 0.40, 0.50), -side * math.radians(uniform(rng, 35.0, 60.0))),
         "bin2", prims, targets, 1)
    return Layout(tuple(prims), tuple(targets), (("home", 0), (0, 1), (1, 2)), {})
