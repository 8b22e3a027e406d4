"""``BEHIND``: objects standing behind other objects, as seen from the fixed camera.

3-4 front objects (boxes 0.18-0.30 m high, 0.10-0.20 m wide) at 0.35-0.55 m from the base, each
with a smaller object (0.06-0.20 m high) 4-12 cm behind it along the camera's line of sight, so
that most of it is hidden from the camera; 1-2 free-standing objects. Goals (30, 2 cm clearance)
anywhere in the goal region, many beside or behind the front row.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.sensing.camera import T_base_optical
from robonav.world.families.placement import Layout, box_spec, cylinder_spec, footprint_radius, polar_xy

NAME = "BEHIND"
VERSION = 1


def generate(seed: int, n_goals: int = 30):
    rng = np.random.default_rng([VERSION, 13, seed])
    lay = Layout(NAME)
    cam = T_base_optical()[:3, 3]
    n_front = int(rng.integers(3, 5))
    azs = rng.permutation(np.linspace(-1.1, 1.1, 6))[:n_front]
    for az in azs:
        for _ in range(40):
            r = float(rng.uniform(0.36, 0.55))
            xy = polar_xy(r, float(az + rng.uniform(-0.08, 0.08)))
            sight = xy - cam[:2]
            sight /= np.linalg.norm(sight)
            yaw = math.atan2(sight[1], sight[0]) + math.pi / 2          # broad side towards the camera
            front = box_spec(lay.next_id(), "box", (rng.uniform(0.10, 0.20), rng.uniform(0.06, 0.12),
                                                    rng.uniform(0.18, 0.30)), yaw)
            if lay.add(front, xy, gap_m=0.06) is None:
                continue
            if rng.random() < 0.5:
                back = cylinder_spec(lay.next_id(), "bottle", rng.uniform(0.03, 0.045), rng.uniform(0.06, 0.20))
            else:
                back = box_spec(lay.next_id(), "box", (rng.uniform(0.06, 0.12), rng.uniform(0.06, 0.12),
                                                       rng.uniform(0.06, 0.20)), rng.uniform(-1.5, 1.5))
            d = footprint_radius(front) * 0.5 + footprint_radius(back) + float(rng.uniform(0.04, 0.12))
            if lay.add(back, xy + sight * d, gap_m=0.03, visible=False) is None:
                lay.objects.pop()
                lay._discs.pop()
                continue
            break
    for _ in range(int(rng.integers(1, 3))):
        for _ in range(40):
            spec = cylinder_spec(lay.next_id(), "can", rng.uniform(0.03, 0.04), rng.uniform(0.08, 0.14))
            if lay.add(spec, polar_xy(float(rng.uniform(0.32, 0.75)), float(rng.uniform(-1.3, 1.3))), gap_m=0.05) is not None:
                break
    return lay.scene(rng, seed, n_goals)


#: for the registry (robonav.world.families.FAMILIES)
DESCRIPTION = "objects standing behind other objects (mostly hidden from the camera)"
GOAL_CLEARANCE_M = 0.02
