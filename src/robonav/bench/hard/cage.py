"""A cage (MotionBenchMaker's ``cage``): an open-front box of posts and bars on a pedestal.

Four 2 cm posts at the corners of a 0.34-0.42 m square, a top plate, two bars along each closed
side (left, right, back) and one across the top of the front opening; the goal is inside, the
tool pointing horizontally through the front (tilted down 0-20 deg). Azimuth +-(30..60) deg.
Queries: home -> inside, inside -> another inside point, inside -> 12 cm in front of the cage.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.bench.hard.layout import Layout, Placement, downward_approach, horizontal_approach, side_sign, uniform

POST_M = 0.02
BAR_M = 0.015


def cage(rng: np.random.Generator) -> Layout:
    az = side_sign(rng) * math.radians(uniform(rng, 30.0, 60.0))
    pl = Placement.facing_robot(uniform(rng, 0.42, 0.52), az)
    s = uniform(rng, 0.34, 0.42)
    z0 = uniform(rng, 0.12, 0.25)
    h = uniform(rng, 0.30, 0.36)
    hs, p, b = s / 2, POST_M, BAR_M
    z1 = z0 + h
    prims = [pl.box("pedestal", "pedestal", (0, -hs - 0.05, 0), (s + 0.05, hs + 0.05, z0)),
             pl.box("top", "cage top", (0, -hs, z1), (s, hs, z1 + 0.01))]
    for k, (x, y) in enumerate([(0, -hs), (0, hs - p), (s - p, -hs), (s - p, hs - p)]):
        prims.append(pl.box(f"post{k + 1}", "cage post", (x, y, z0), (x + p, y + p, z1)))
    for k, zb in enumerate((z0 + h / 3, z0 + 2 * h / 3)):
        prims += [pl.box(f"bar_l{k + 1}", "cage bar", (p, hs - b, zb), (s - p, hs, zb + b)),
                  pl.box(f"bar_r{k + 1}", "cage bar", (p, -hs, zb), (s - p, -hs + b, zb + b)),
                  pl.box(f"bar_b{k + 1}", "cage bar", (s - b, -hs + p, zb), (s, hs - p, zb + b))]
    prims.append(pl.box("bar_f", "cage bar", (0, -hs + p, z1 - 0.05), (b, hs - p, z1 - 0.05 + b)))
    targets = []
    for j in range(2):
        x, y = uniform(rng, 0.12, min(0.18, s - 0.16)), uniform(rng, -hs + 0.12, hs - 0.12)
        targets.append(pl.target("inside the cage", (x, y, z0 + uniform(rng, 0.12, min(0.16, h - 0.12))),
                                 horizontal_approach(az, math.radians(uniform(rng, 0.0, 20.0)))))
    targets.append(pl.target("in front of the cage", (-0.12, uniform(rng, -0.1, 0.1), z0 + 0.12),
                             downward_approach(az + math.pi / 2, 0.0)))
    queries = (("home", 0), (0, 1), (1, 2))
    return Layout(tuple(prims), tuple(targets), queries, {"azimuth_rad": az})
