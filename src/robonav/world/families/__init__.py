"""Scenario families beyond the paper's S1-S5: the scenes the built-in generator never makes.

A family is a seeded generator in its own module here, registered in ``FAMILIES`` by name
(upper case, e.g. ``"S6"`` or ``"SHELF"``); :func:`robonav.world.scenarios.generate_scenario`,
``robonav scenario``, ``robonav bench --scenarios`` and ``robonav perceive-eval`` reach every
registered family by its name. Families build their scenes with :mod:`robonav.world.scene_tools`
(camera visibility, clearance checks, goal sampling), so a family's goals mean what S1-S5's mean:
each has a collision-free IK solution with the family's stated clearance.

To add one: a module ``robonav/world/families/<name>.py`` with a ``Family`` instance (``family.Family``), and one line
in ``FAMILIES`` below.
"""

from __future__ import annotations

from robonav.world.families import movers
from robonav.world.families.family import Family

__all__ = ["FAMILIES", "Family"]

#: name -> Family (the built-in S1-S5 are in robonav.world.scenarios)
FAMILIES: dict[str, Family] = {
    movers.NAME: movers.FAMILY,
}
