"""``Family``: a registered scenario family (see :mod:`robonav.world.families`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from robonav.world.scene import Scene


@dataclass(frozen=True)
class Family:
    """``generate(seed, n_goals) -> Scene`` (same seed, same scene); ``description`` for listings;
    ``goal_clearance_m``: the clearance every goal's IK solution keeps from every object [m]."""

    name: str
    description: str
    generate: Callable[[int, int], Scene]
    goal_clearance_m: float
