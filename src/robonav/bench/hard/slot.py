"""A narrow slot between two tall boxes, picked from above.

Two boxes 0.20-0.30 m wide, 0.28-0.36 m deep and 0.45-0.65 m tall stand 0.17-0.21 m apart at
0.40-0.50 m and azimuth +-(25..55) deg; the slot runs away from the robot. Targets are 6-14 cm
below the boxes' tops inside the slot, the tool pointing down with the fingers along the slot
(leaning up to 15 deg along it). Queries: retract -> the slot, the slot -> a point on the other side
of the robot, back into the slot at another depth.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.bench.hard.layout import Layout, Placement, downward_approach, horizontal_approach, side_sign, uniform


def slot(rng: np.random.Generator) -> Layout:
    side = side_sign(rng)
    az = side * math.radians(uniform(rng, 25.0, 55.0))
    pl = Placement.facing_robot(uniform(rng, 0.40, 0.50), az)
    g = uniform(rng, 0.17, 0.21)
    d, h = uniform(rng, 0.28, 0.36), uniform(rng, 0.45, 0.65)
    wl, wr = uniform(rng, 0.20, 0.30), uniform(rng, 0.20, 0.30)
    prims = [pl.box("tower_l", "tall box", (0, g / 2, 0), (d, g / 2 + wl, h)),
             pl.box("tower_r", "tall box", (0, -g / 2 - wr, 0), (d, -g / 2, h))]

    def inside():
        lean = math.radians(uniform(rng, -15.0, 15.0))
        return pl.target("in the slot", (uniform(rng, 0.10, d - 0.10), uniform(rng, -0.01, 0.01), h - uniform(rng, 0.06, 0.14)),
                         downward_approach(az, lean))

    other_az = -side * math.radians(uniform(rng, 20.0, 50.0))
    other = Placement.facing_robot(0.5, other_az).target("open side", (0, 0, uniform(rng, 0.25, 0.4)),
                                                         horizontal_approach(other_az, math.radians(30.0)))
    return Layout(tuple(prims), (inside(), other, inside()), (("retract", 0), (0, 1), (1, 2)), {"azimuth_rad": az})
