"""``S6``: everyday objects as meshes (issue 12), in dense clutter like S4.

The objects are the project's own closed meshes (:mod:`robonav.world.everyday`: mug with
handle, bowl, bottle with neck, L-bracket, tray, soft blob, stacked books; three variants each,
shipped with their convex pieces), each scaled by 0.9-1.1 and turned by a random yaw. Like S4:
8-11 objects inside the workspace (0.32-0.72 m from the base, azimuth within +-70 deg), packed with
footprint gaps of 3-6 cm (each new object must sit near one already placed), and 1-3 outside
(0.90-1.02 m). The camera sees every centroid; nothing within 5 cm of the robot at home. Goals
(30, 3 cm clearance from the true meshes' convex pieces, as S4's) among them.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.world.everyday import KINDS, LABELS, VARIANTS, mesh_ref
from robonav.world.families.placement import Layout, polar_xy

NAME = "S6"
VERSION = 1
GOAL_CLEARANCE_M = 0.03
N_INSIDE, N_OUTSIDE = (8, 11), (1, 3)
GAP_M = (0.03, 0.06)


def mesh_spec(oid: str, kind: str, variant: int, scale: float, yaw: float) -> dict:
    return dict(id=oid, label=LABELS[kind], shape="mesh", file=mesh_ref(kind, variant), scale=round(float(scale), 3),
                yaw=round(float(yaw), 3))


def _random_spec(rng, oid: str) -> dict:
    kind = KINDS[int(rng.integers(len(KINDS)))]
    return mesh_spec(oid, kind, int(rng.integers(VARIANTS)), rng.uniform(0.9, 1.1), rng.uniform(-math.pi, math.pi))


def _nearest_gap(lay: Layout, spec: dict, xy) -> float:
    from robonav.world.scene_tools import spec_footprint_radius

    r = spec_footprint_radius(spec)
    return min((math.dist(xy, o.position[:2]) - r - o.footprint_radius for o in lay.objects), default=math.inf)


def generate(seed: int, n_goals: int = 30):
    rng = np.random.default_rng([VERSION, 6, seed])
    lay = Layout(NAME)
    target = int(rng.integers(N_INSIDE[0], N_INSIDE[1] + 1))
    for _ in range(6 * target):   # a new object (kind, size) when one finds no place
        if len(lay.objects) >= target:
            break
        spec = _random_spec(rng, lay.next_id())
        for _ in range(100):
            r = math.sqrt(rng.uniform(0.32 ** 2, 0.72 ** 2))
            xy = polar_xy(r, math.radians(rng.uniform(-70.0, 70.0)))
            if lay.objects and _nearest_gap(lay, spec, xy) > GAP_M[1] + 0.10:
                continue   # dense: next to an object already placed
            if lay.add(spec, xy, gap_m=GAP_M[0]) is not None:
                break
    for _ in range(int(rng.integers(N_OUTSIDE[0], N_OUTSIDE[1] + 1))):
        spec = _random_spec(rng, lay.next_id())
        for _ in range(50):
            r = float(rng.uniform(0.90, 1.02))
            if lay.add(spec, polar_xy(r, math.radians(rng.uniform(-50.0, 50.0))), gap_m=0.10) is not None:
                break
    return lay.scene(rng, seed, n_goals, GOAL_CLEARANCE_M)


#: for the registry (robonav.world.families.FAMILIES)
DESCRIPTION = "S4-like dense clutter of everyday mesh objects (mug, bowl, bottle, bracket, tray, blob, books)"
