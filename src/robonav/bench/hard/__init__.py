"""The hard planning suite: Gen3 versions of MotionBenchMaker's problem families.

    HARD_FAMILIES                       name -> generator (one module per family)
    hard_problems(families, seeds, robot=None) -> list[HardProblem]

Families (seeded, procedurally generated; module docstrings give the ranges):
``shelf_small`` and ``shelf_tall`` (bookshelves, :mod:`.shelves`), ``cage`` (:mod:`.cage`),
``bin`` (open totes picked from above, :mod:`.bin`), ``table_under`` (a pick under a table,
:mod:`.table`), ``slot`` (a narrow slot between tall boxes, :mod:`.slot`) and ``thin_walls``
(1 cm walls to lift over, :mod:`.walls`). Every problem is a joint-space query whose goal
configurations are stored IK solutions valid at the default margins (:mod:`.problems`).

Chamzas et al., "MotionBenchMaker: a tool to generate and benchmark motion planning datasets",
RA-L 2022: the families' idea (shelves, cage, box, table-under-pick), re-drawn for the Gen3 reach.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from robonav.bench.hard.bin import bin_pick
from robonav.bench.hard.cage import cage
from robonav.bench.hard.layout import Layout
from robonav.bench.hard.problems import HardProblem, build_problems
from robonav.bench.hard.shelves import shelf_small, shelf_tall
from robonav.bench.hard.slot import slot
from robonav.bench.hard.table import table_under
from robonav.bench.hard.walls import thin_walls
from robonav.errors import InputError
from robonav.robot.kinematics import Kinematics
from robonav.robot.model import RobotModel, load_robot

#: Suite version: bump when the same (family, seed) would give different problems.
HARD_SUITE_VERSION = 1

HARD_FAMILIES: dict[str, Callable[[np.random.Generator], Layout]] = {
    "shelf_small": shelf_small,
    "shelf_tall": shelf_tall,
    "cage": cage,
    "bin": bin_pick,
    "table_under": table_under,
    "slot": slot,
    "thin_walls": thin_walls,
}


def parse_families(text: str | None) -> list[str]:
    """``all`` / None -> every family; else a comma-separated list of names (InputError naming a bad one)."""
    if text is None or text.strip().lower() in ("", "all"):
        return list(HARD_FAMILIES)
    names = [s.strip().lower() for s in text.split(",") if s.strip()]
    bad = [n for n in names if n not in HARD_FAMILIES]
    if not names or bad:
        raise InputError(f"--families {text!r}: unknown family {bad[0] if bad else ''!r} "
                         f"(valid: all, {', '.join(HARD_FAMILIES)})")
    return list(dict.fromkeys(names))


def hard_problems(families: Sequence[str], seeds: Sequence[int], robot: RobotModel | None = None) -> list[HardProblem]:
    """Every query of every (family, seed), in that order."""
    robot = robot or load_robot()
    kin = Kinematics(robot)
    names = list(HARD_FAMILIES)
    out: list[HardProblem] = []
    for fam in families:
        for seed in seeds:
            out += build_problems(fam, names.index(fam), HARD_FAMILIES[fam], int(seed), robot, kin, HARD_SUITE_VERSION)
    return out


__all__ = ["HARD_FAMILIES", "HARD_SUITE_VERSION", "HardProblem", "hard_problems", "parse_families"]
