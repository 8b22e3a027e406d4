"""``GAPS``: tall boxes standing in pairs with narrow gaps between them, small objects behind.

Three pairs of tall boxes (0.25-0.40 m high, 6-12 cm deep, 6-15 cm wide) at 0.35-0.65 m from the
base, each pair side by side (tangentially) with a gap of 8-16 cm, the pairs at different
azimuths; 1-3 small objects (cans, cups, small boxes) behind the gaps as seen from the base.
Goals (30, 2 cm clearance) anywhere in the goal region: many lie between, beside or behind the
tall boxes, where the arm must reach through a gap or over a box.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.world.families.placement import Layout, box_spec, cylinder_spec, polar_xy

NAME = "GAPS"
VERSION = 1


def generate(seed: int, n_goals: int = 30):
    rng = np.random.default_rng([VERSION, 11, seed])
    lay = Layout(NAME)
    azimuths = rng.permutation(np.linspace(-1.0, 1.0, 5))[:3]
    for az in azimuths:
        for _ in range(40):
            r = float(rng.uniform(0.38, 0.62))
            gap = float(rng.uniform(0.08, 0.16))
            sizes = [(rng.uniform(0.06, 0.12), rng.uniform(0.06, 0.15), rng.uniform(0.25, 0.40)) for _ in range(2)]
            a = float(az + rng.uniform(-0.1, 0.1))
            tangent = np.array([-math.sin(a), math.cos(a)])
            centre = polar_xy(r, a)
            w0, w1 = sizes[0][1], sizes[1][1]
            xy0 = centre - tangent * (gap / 2 + w0 / 2)
            xy1 = centre + tangent * (gap / 2 + w1 / 2)
            s0 = box_spec(lay.next_id(), "tall box", sizes[0], a)
            if lay.add(s0, xy0, gap_m=0.05) is None:
                continue
            s1 = box_spec(lay.next_id(), "tall box", sizes[1], a)
            if lay.add(s1, xy1, gap_m=0.05) is None:
                lay.objects.pop()
                lay._discs.pop()
                continue
            break
    for _ in range(int(rng.integers(1, 4))):
        for _ in range(40):
            a = float(rng.choice(azimuths) + rng.uniform(-0.15, 0.15))
            r = float(rng.uniform(0.62, 0.78))
            if rng.random() < 0.5:
                spec = cylinder_spec(lay.next_id(), "can", rng.uniform(0.03, 0.04), rng.uniform(0.08, 0.14))
            else:
                spec = box_spec(lay.next_id(), "small box", (rng.uniform(0.05, 0.09), rng.uniform(0.05, 0.09),
                                                             rng.uniform(0.05, 0.12)), rng.uniform(-1.5, 1.5))
            if lay.add(spec, polar_xy(r, a), gap_m=0.04) is not None:
                break
    return lay.scene(rng, seed, n_goals)


#: for the registry (robonav.world.families.FAMILIES)
DESCRIPTION = "tall boxes in pairs with narrow gaps, small objects behind them"
GOAL_CLEARANCE_M = 0.02
