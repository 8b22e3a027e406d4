"""Bookshelves (MotionBenchMaker's ``bookshelf_small`` / ``bookshelf_tall``) beside the robot.

A shelf faces the robot at azimuth +-(35..65) deg (clear of the home pose, which reaches straight
ahead): a plinth, two side walls, a back wall, boards between compartments and a top, all 2 cm
thick. Targets are inside the compartments, the tool pointing horizontally into the shelf, 8-14 cm
past the front edge. Queries: home -> a compartment, compartment -> another compartment, and
back to a third one (shelf to shelf is MotionBenchMaker's hard case).
"""

from __future__ import annotations

import math

import numpy as np

from robonav.bench.hard.layout import Layout, Placement, horizontal_approach, side_sign, uniform

BOARD_M = 0.02


def _shelf(rng: np.random.Generator, n_compartments: tuple[int, int], distance: tuple[float, float],
           heights: tuple[float, float], plinth: tuple[float, float], max_target_z: float) -> Layout:
    az = side_sign(rng) * math.radians(uniform(rng, 35.0, 65.0))
    pl = Placement.facing_robot(uniform(rng, *distance), az)
    width, depth = uniform(rng, 0.48, 0.62), uniform(rng, 0.28, 0.36)
    n = int(rng.integers(n_compartments[0], n_compartments[1] + 1))
    z = uniform(rng, *plinth)
    t, hw = BOARD_M, width / 2
    prims = [pl.box("plinth", "shelf plinth", (0, -hw, 0), (depth, hw, z))]
    floors = []
    for k in range(n):
        floors.append(z)
        z += uniform(rng, *heights)
        prims.append(pl.box(f"board{k + 1}", "shelf board", (0, -hw, z - t), (depth, hw, z)))
    top = z
    prims += [pl.box("side_l", "shelf side", (0, hw, 0), (depth, hw + t, top)),
              pl.box("side_r", "shelf side", (0, -hw - t, 0), (depth, -hw, top)),
              pl.box("back", "shelf back", (depth, -hw - t, 0), (depth + t, hw + t, top))]
    tops = [floors[k + 1] - t if k + 1 < n else top - t for k in range(n)]
    usable = [k for k in range(n) if 0.5 * (floors[k] + tops[k]) <= max_target_z]
    targets = []
    for k in usable:
        mid = 0.5 * (floors[k] + tops[k])
        for j in range(2):
            y = uniform(rng, -hw + 0.14, hw - 0.14)
            x = uniform(rng, 0.08, 0.14)
            targets.append(pl.target(f"compartment {k + 1}", (x, y, mid + uniform(rng, -0.01, 0.01)),
                                     horizontal_approach(az, math.radians(uniform(rng, 0.0, 10.0)))))
    # home -> the first compartment; then across compartments (different ones when there are several)
    order = list(range(len(targets)))
    rng.shuffle(order)
    queries = []
    if order:
        queries.append(("home", order[0]))
        by_comp = {}
        for i in order:
            by_comp.setdefault(targets[i].label, []).append(i)
        firsts = [v[0] for v in by_comp.values()]
        seconds = [v[1] for v in by_comp.values() if len(v) > 1]
        chain = firsts + seconds
        chain = [i for i in chain if i != order[0]]
        prev = order[0]
        for nxt in chain[:2]:
            queries.append((prev, nxt))
            prev = nxt
    return Layout(tuple(prims), tuple(targets), tuple(queries), {"azimuth_rad": az, "compartments": n})


def shelf_small(rng: np.random.Generator) -> Layout:
    return _shelf(rng, (2, 2), (0.50, 0.60), (0.22, 0.27), (0.10, 0.28), 0.95)


def shelf_tall(rng: np.random.Generator) -> Layout:
    return _shelf(rng, (4, 5), (0.45, 0.55), (0.22, 0.27), (0.0, 0.05), 1.0)
