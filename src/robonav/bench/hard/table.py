"""A table with a pick under it (MotionBenchMaker's ``table_under_pick``).

A 0.50-0.65 x 0.70-0.90 m table, 3 cm top at 0.45-0.55 m, 4 cm legs, its near edge 0.45-0.55 m from
the base at azimuth +-(30..60) deg. Targets: under the table (the tool horizontal or tilted down
up to 25 deg, 5-12 cm past the near edge, 15-22 cm above the floor) and above it (8-12 cm above the
top, the tool tilted down 30-45 deg). Queries: retract -> under,
under -> on top, on top -> under again (another point): the arm must come out and round the edge.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.bench.hard.layout import Layout, Placement, horizontal_approach, side_sign, uniform

LEG_M = 0.04
TOP_M = 0.03


def table_under(rng: np.random.Generator) -> Layout:
    az = side_sign(rng) * math.radians(uniform(rng, 30.0, 60.0))
    pl = Placement.facing_robot(uniform(rng, 0.45, 0.55), az)
    d, w = uniform(rng, 0.50, 0.65), uniform(rng, 0.70, 0.90)
    ht = uniform(rng, 0.45, 0.55)
    hw = w / 2
    prims = [pl.box("top", "table top", (0, -hw, ht - TOP_M), (d, hw, ht))]
    for k, (x, y) in enumerate([(0.03, -hw + 0.03), (0.03, hw - 0.03 - LEG_M), (d - 0.03 - LEG_M, -hw + 0.03),
                                (d - 0.03 - LEG_M, hw - 0.03 - LEG_M)]):
        prims.append(pl.box(f"leg{k + 1}", "table leg", (x, y, 0), (x + LEG_M, y + LEG_M, ht - TOP_M)))
    under = lambda: pl.target("under the table", (uniform(rng, 0.05, 0.12), uniform(rng, -0.15, 0.15),  # noqa: E731
                                                  uniform(rng, 0.15, 0.22)),
                              horizontal_approach(az, math.radians(uniform(rng, 0.0, 25.0))))
    targets = [under(),
               pl.target("on the table", (uniform(rng, 0.05, 0.15), uniform(rng, -0.2, 0.2), ht + uniform(rng, 0.08, 0.12)),
                         horizontal_approach(az, math.radians(uniform(rng, 30.0, 45.0)))),
               under()]
    return Layout(tuple(prims), tuple(targets), (("retract", 0), (0, 1), (1, 2)), {"azimuth_rad": az})
