"""Hard planning problems: joint-space queries with stored goal configurations.

A family (:mod:`robonav.bench.hard`) lays out obstacles and TCP targets for a seed
(:class:`robonav.bench.hard.layout.Layout`); :func:`build_problems` turns the layout into
:class:`HardProblem` s:

* every target's goal configurations are its IK solutions (``Kinematics.ik`` from home,
  ``IK_SEEDS`` seeds, up to ``IK_SOLUTIONS``) that are valid in the planning scene at the default
  margins (``SafetyMargins()``: sigma_i = 2 cm, floor 1 cm, self 2 mm), checked and stored;
* a query's start is a keyframe (``home`` / ``retract``), or the stored configuration of its start
  target nearest to home;
* a layout is accepted only if the keyframes it uses are valid and every target used by a query has a
  valid configuration; otherwise the family is drawn again (``attempt`` + 1, at most
  ``MAX_ATTEMPTS``), so the same (family, seed) always gives the same problems.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from robonav.bench.hard.layout import Layout, Target
from robonav.planning.margins import SafetyMargins
from robonav.planning.scene import build_planning_scene
from robonav.robot.kinematics import Kinematics
from robonav.robot.model import RobotModel
from robonav.world.primitives import Primitive

IK_SEEDS = 16
IK_SOLUTIONS = 6
MAX_ATTEMPTS = 12


@dataclass(frozen=True)
class HardProblem:
    """One start -> goal query: ``start`` (7,) [rad], ``goals`` its goal configurations (each (7,)
    [rad], valid at the default margins), the obstacles ``primitives`` (base frame)."""

    family: str
    seed: int
    index: int
    primitives: tuple[Primitive, ...]
    start: np.ndarray
    goals: tuple[np.ndarray, ...]
    start_label: str
    goal_label: str
    goal_target: Target | None
    attempt: int = 0

    @property
    def name(self) -> str:
        return f"{self.family}/{self.seed}/{self.index}"


def _configs(kin: Kinematics, pscene, target: Target, home: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    res = kin.ik(np.asarray(target.position, dtype=float), np.asarray(target.quat_wxyz, dtype=float), start=home,
                 n_seeds=IK_SEEDS, max_solutions=IK_SOLUTIONS, rng=rng)
    return [q for q in res.solutions if pscene.is_valid(q)]


def build_problems(family: str, family_index: int, generate: Callable[[np.random.Generator], Layout], seed: int,
                   robot: RobotModel, kin: Kinematics, version: int) -> list[HardProblem]:
    """The problems of ``family`` for ``seed`` (see the module doc); RuntimeError when no layout
    within ``MAX_ATTEMPTS`` qualifies."""
    home = np.asarray(robot.home, dtype=float)
    keyframes = {"home": home, "retract": np.asarray(robot.retract, dtype=float)}
    why = ""
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([version, family_index, seed, attempt])
        layout = generate(rng)
        pscene = build_planning_scene(list(layout.primitives), robot, SafetyMargins())
        ends = {e for qy in layout.queries for e in qy}
        bad = [k for k in keyframes if k in ends and not pscene.is_valid(keyframes[k])]
        if bad:
            why = f"{bad[0]} is not valid"
            continue
        configs: dict[int, list[np.ndarray]] = {}
        for i in sorted(e for e in ends if isinstance(e, int)):
            configs[i] = _configs(kin, pscene, layout.targets[i], home, rng)
            if not configs[i]:
                why = f"target {i} ({layout.targets[i].label}) has no valid IK solution"
                break
        else:
            out = []
            for k, (a, b) in enumerate(layout.queries):
                start = keyframes[a] if a in keyframes else configs[a][0]
                goals = [keyframes[b]] if b in keyframes else sorted(configs[b], key=lambda q: float(np.linalg.norm(q - start)))
                out.append(HardProblem(
                    family=family, seed=seed, index=k, primitives=tuple(layout.primitives), start=start.copy(),
                    goals=tuple(g.copy() for g in goals),
                    start_label=a if a in keyframes else layout.targets[a].label,
                    goal_label=b if b in keyframes else layout.targets[b].label,
                    goal_target=None if b in keyframes else layout.targets[b], attempt=attempt))
            return out
    raise RuntimeError(f"hard family {family} seed {seed}: no valid layout in {MAX_ATTEMPTS} attempts (last: {why})")
