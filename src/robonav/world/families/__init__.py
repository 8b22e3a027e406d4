"""Scenario families beyond the paper's S1-S5: the scenes the built-in generator never makes.

A family is a seeded generator in its own module here, registered in ``FAMILIES`` by name
(upper case, e.g. ``"S6"`` or ``"SHELF"``); :func:`robonav.world.scenarios.generate_scenario`,
``robonav scenario``, ``robonav bench --scenarios`` and ``robonav perceive-eval`` reach every
registered family by its name. Families build their scenes with :mod:`robonav.world.scene_tools`
(camera visibility, clearance checks, goal sampling), so a family's goals mean what S1-S5's mean:
each has a collision-free IK solution with the family's stated clearance.

To add one: a module ``robonav/world/families/<name>.py`` with a ``Family`` instance, and one line
in ``FAMILIES`` below.
"""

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


# issue 11's families, issue 14's MOVERS and PARK, and issue 12's S6 (everyday meshes) (each module: NAME, DESCRIPTION, generate, GOAL_CLEARANCE_M; they do not
# import this package, so the registry has no import cycle)
from robonav.world.families import behind, everyday, gaps, many, movers, parking, shelf  # noqa: E402

#: name -> Family (the built-in S1-S5 are in robonav.world.scenarios)
FAMILIES: dict[str, Family] = {
    m.NAME: Family(m.NAME, m.DESCRIPTION, m.generate, m.GOAL_CLEARANCE_M) for m in (gaps, shelf, behind, many, movers, parking, everyday)}
