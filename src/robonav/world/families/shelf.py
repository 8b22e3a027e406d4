"""``SHELF``: a board over the table on two legs, a wall, objects under and on the board.

A board (0.30-0.45 x 0.12-0.18 x 0.02 m) at 0.16-0.26 m above the table on two legs, 0.45-0.65 m
from the base; 0-2 small objects under it (the camera behind the robot sees little of them) and
1-2 on it; a wall (2-3 cm thick, 0.30-0.50 m long, 0.25-0.40 m high) elsewhere in the workspace;
2-4 small objects on the table. Goals (30, 2 cm clearance): above and beside the board, by the
wall, among the table objects.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.world.families.placement import Layout, box_spec, cylinder_spec, polar_xy, sphere_spec

NAME = "SHELF"
VERSION = 1


def _small(lay: Layout, rng, max_h: float = 0.14) -> dict:
    k = int(rng.integers(3))
    if k == 0:
        return cylinder_spec(lay.next_id(), "cup", rng.uniform(0.03, 0.045), rng.uniform(0.07, min(0.12, max_h)))
    if k == 1:
        return box_spec(lay.next_id(), "small box", (rng.uniform(0.05, 0.10), rng.uniform(0.05, 0.10),
                                                     rng.uniform(0.04, min(0.12, max_h))), rng.uniform(-1.5, 1.5))
    return sphere_spec(lay.next_id(), "ball", rng.uniform(0.03, min(0.05, max_h / 2)))


def generate(seed: int, n_goals: int = 30):
    rng = np.random.default_rng([VERSION, 12, seed])
    lay = Layout(NAME)
    board_az = float(rng.uniform(-0.8, 0.8))
    for _ in range(60):
        length, depth = float(rng.uniform(0.30, 0.45)), float(rng.uniform(0.12, 0.18))
        h = float(rng.uniform(0.16, 0.26))
        r = float(rng.uniform(0.48, 0.62))
        yaw = board_az + math.pi / 2 + float(rng.uniform(-0.3, 0.3))   # long side roughly tangential
        centre = polar_xy(r, board_az)
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        legs = [centre + s * axis * (length / 2 - 0.015) for s in (-1, 1)]
        n0 = len(lay.objects)
        ok = all(lay.add(box_spec(lay.next_id(), "board leg", (0.03, depth, h), yaw), xy, gap_m=0.02) is not None
                 for xy in legs)
        ok = ok and lay.add(box_spec(lay.next_id(), "shelf board", (length, depth, 0.02), yaw), centre, z=h,
                            force=True) is not None
        if ok:
            break
        del lay.objects[n0:], lay._discs[n0:]
    # under the board (mostly hidden from the camera) and on it
    for _ in range(int(rng.integers(0, 3))):
        for _ in range(30):
            spec = _small(lay, rng, max_h=h - 0.04)
            t = float(rng.uniform(-0.3, 0.3)) * length
            xy = centre + axis * t + rng.uniform(-0.02, 0.02, 2)
            if lay.add(spec, xy, gap_m=0.03, visible=False) is not None:
                break
    for _ in range(int(rng.integers(1, 3))):
        for _ in range(30):
            spec = _small(lay, rng)
            xy = centre + axis * float(rng.uniform(-0.35, 0.35)) * length
            if lay.fits(spec, xy, 0.03, z=h + 0.02) and lay.add(spec, xy, z=h + 0.02, force=True) is not None:
                break
    # a wall elsewhere
    for _ in range(60):
        az = float(rng.uniform(-1.2, 1.2))
        if abs(az - board_az) < 0.6:
            continue
        r = float(rng.uniform(0.55, 0.75))
        yaw = az + (math.pi / 2 if rng.random() < 0.6 else 0.0)
        spec = box_spec(lay.next_id(), "wall", (rng.uniform(0.30, 0.50), rng.uniform(0.02, 0.03), rng.uniform(0.25, 0.40)), yaw)
        if lay.add(spec, polar_xy(r, az), gap_m=0.05) is not None:
            break
    for _ in range(int(rng.integers(2, 5))):
        for _ in range(40):
            spec = _small(lay, rng)
            if lay.add(spec, polar_xy(float(rng.uniform(0.32, 0.75)), float(rng.uniform(-1.3, 1.3))), gap_m=0.04) is not None:
                break
    return lay.scene(rng, seed, n_goals)


#: for the registry (robonav.world.families.FAMILIES)
DESCRIPTION = "a board over the table on legs, a wall, objects under and on the board"
GOAL_CLEARANCE_M = 0.02
