"""``MANY``: 30-40 small objects spread over the workspace.

Cans, cups, small boxes (4-9 cm, 4-12 cm high) and balls, 30-40 of them, footprints at least
3 cm apart, in the workspace sector (0.28-0.78 m from the base, azimuth within +-80 deg). Goals
(30, 2 cm clearance) among them.
"""

from __future__ import annotations

import numpy as np

from robonav.world.families.placement import Layout, box_spec, cylinder_spec, polar_xy, sphere_spec

NAME = "MANY"
VERSION = 1


def generate(seed: int, n_goals: int = 30):
    rng = np.random.default_rng([VERSION, 14, seed])
    lay = Layout(NAME)
    target = int(rng.integers(30, 41))
    tries = 0
    while len(lay.objects) < target and tries < 3000:
        tries += 1
        k = int(rng.integers(4))
        oid = lay.next_id()
        if k == 0:
            spec = cylinder_spec(oid, "can", rng.uniform(0.025, 0.035), rng.uniform(0.06, 0.12))
        elif k == 1:
            spec = cylinder_spec(oid, "cup", rng.uniform(0.03, 0.04), rng.uniform(0.05, 0.10))
        elif k == 2:
            spec = box_spec(oid, "small box", (rng.uniform(0.04, 0.09), rng.uniform(0.04, 0.09), rng.uniform(0.04, 0.12)),
                            rng.uniform(-1.5, 1.5))
        else:
            spec = sphere_spec(oid, "ball", rng.uniform(0.025, 0.04))
        r = float(np.sqrt(rng.uniform(0.28 ** 2, 0.78 ** 2)))
        lay.add(spec, polar_xy(r, float(rng.uniform(-1.4, 1.4))), gap_m=0.03)
    return lay.scene(rng, seed, n_goals)


#: for the registry (robonav.world.families.FAMILIES)
DESCRIPTION = "30-40 small objects spread over the workspace"
GOAL_CLEARANCE_M = 0.02
