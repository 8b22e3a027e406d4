"""Thin walls: three 1 cm radial walls the arm must lift over to get from one side to the other.

Walls at azimuths -32..-22, -5..5 and 22..32 deg, 0.28-0.80 m from the base, 0.38-0.50 m high;
targets low (8-14 cm above the floor, 0.50-0.62 m out, the tool down, fingers radial) at azimuth
-(40..60), +(40..60) deg and between the two walls on the left. Queries: right -> left (over all three), left -> between, between -> right.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.bench.hard.layout import Layout, Placement, downward_approach, uniform

WALL_M = 0.01


def thin_walls(rng: np.random.Generator) -> Layout:
    prims = []
    for k, (lo, hi) in enumerate(((-32.0, -22.0), (-5.0, 5.0), (22.0, 32.0))):
        a = math.radians(uniform(rng, lo, hi))
        pl = Placement((0.0, 0.0), a)
        prims.append(pl.box(f"wall{k + 1}", "thin wall", (uniform(rng, 0.28, 0.32), -WALL_M / 2, 0),
                            (uniform(rng, 0.72, 0.80), WALL_M / 2, uniform(rng, 0.38, 0.50))))

    def low(az_deg: float, label: str):
        a = math.radians(az_deg)
        pl = Placement((0.0, 0.0), a)
        return pl.target(label, (uniform(rng, 0.50, 0.62), 0.0, uniform(rng, 0.08, 0.14)), downward_approach(a))

    targets = (low(-uniform(rng, 40.0, 60.0), "right"), low(uniform(rng, 40.0, 60.0), "left"),
               low(math.degrees(0.5 * (math.atan2(prims[1].position[1], prims[1].position[0])
                                       + math.atan2(prims[2].position[1], prims[2].position[0]))), "between walls"))
    return Layout(tuple(prims), targets, ((0, 1), (1, 2), (2, 0)), {})
