"""The problem sets of ``robonav bench planners``: joint-space queries (start, goal configurations,
obstacles), one :class:`Query` each.

* ``easy``: the S1-S4 scenes, the scene's start to goal ``i`` (its IK solutions: 8 seeds, up to 6;
  what the benchmark always measured).
* ``blocked``: S3 / S4 queries from one goal to another whose straight joint segment is blocked
  (not certified free): the start is goal ``i``'s first valid IK solution, the goals are goal
  ``j``'s valid IK solutions, for pairs (i, j) in a fixed order, at most one per start goal and
  ``BLOCKED_PER_SCENE`` per scene. From the scene's start every S3 / S4 goal of seeds 0-3 is
  reachable in a straight line (measured), so a real search needs such goal-to-goal motions.
* ``hard``: the MotionBenchMaker-style families of :mod:`robonav.bench.hard`.

Obstacles are the scene's true objects (``primitives_from_scene``), inflated by the default margins;
every goal configuration handed to the planners is valid at those margins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from robonav.bench.hard import hard_problems
from robonav.errors import InputError
from robonav.planning.margins import SafetyMargins
from robonav.planning.scene import build_planning_scene
from robonav.planning.validation import check_segment
from robonav.robot.kinematics import Kinematics
from robonav.robot.model import RobotModel
from robonav.world.primitives import Primitive, primitives_from_scene
from robonav.world.scenarios import N_GOALS, generate_scenario

SUITES = ("easy", "blocked", "hard")
#: Scenarios of the ``blocked`` suite.
BLOCKED_SCENARIOS = ("S3", "S4")
#: At most this many blocked queries per (scenario, seed) scene.
BLOCKED_PER_SCENE = 8
#: Default number of scene seeds per suite.
DEFAULT_SEEDS = {"easy": 1, "blocked": 6, "hard": 4}


@dataclass(frozen=True)
class Query:
    """One benchmark problem. ``group``: the scenario (S1..S4) or hard family it belongs to;
    ``index``: the goal index (easy), the start goal index (blocked) or the query index (hard);
    ``scene_key``: queries with the same key share their obstacles (one planning scene)."""

    suite: str
    group: str
    scene_seed: int
    index: int
    primitives: tuple[Primitive, ...]
    start: np.ndarray
    goals: tuple[np.ndarray, ...]
    label: str
    scene_key: tuple
    goal_position: tuple | None = None
    extra: dict = field(default_factory=dict)


def check_suite(name: str) -> str:
    key = str(name).strip().lower()
    if key not in SUITES:
        raise InputError(f"--suite {name!r}: unknown suite (valid: {', '.join(SUITES)})")
    return key


def goal_configs(kin: Kinematics, goal, q0, seed: int, index: int) -> list[np.ndarray]:
    """IK solutions of a scene goal (8 seeds, up to 6), seeded by (seed, index)."""
    rng = np.random.default_rng([int(seed), int(index), 0x1C])
    quat = None if goal.quat_wxyz is None else np.asarray(goal.quat_wxyz, dtype=float)
    return list(kin.ik(np.asarray(goal.position, dtype=float), quat, start=q0, n_seeds=8, max_solutions=6,
                       rng=rng).solutions)


def easy_queries(scenarios: Sequence[str], goals: int, seeds: Sequence[int], robot: RobotModel) -> list[Query]:
    kin = Kinematics(robot)
    out = []
    for scen in scenarios:
        for seed in seeds:
            scene = generate_scenario(scen, seed)
            q0 = scene.start_q(robot)
            prims = tuple(primitives_from_scene(scene))
            for gi in range(min(goals, len(scene.goals))):
                goal = scene.goal(gi)
                configs = goal_configs(kin, goal, q0, seed, gi)
                out.append(Query("easy", scen, seed, gi, prims, np.asarray(q0, dtype=float), tuple(configs),
                                 f"{scen} seed {seed} start -> goal {gi}", (scen, seed),
                                 tuple(float(v) for v in goal.position)))
    return out


def blocked_queries(scenarios: Sequence[str], seeds: Sequence[int], robot: RobotModel,
                    per_scene: int = BLOCKED_PER_SCENE) -> list[Query]:
    """Goal-to-goal queries with a blocked straight segment (see the module doc)."""
    kin = Kinematics(robot)
    out = []
    for scen in scenarios:
        for seed in seeds:
            scene = generate_scenario(scen, seed)
            q0 = scene.start_q(robot)
            prims = tuple(primitives_from_scene(scene))
            ps = build_planning_scene(list(prims), robot, SafetyMargins())
            valid = [[q for q in goal_configs(kin, scene.goal(i), q0, seed, i) if ps.is_valid(q)] for i in range(N_GOALS)]
            found = 0
            for i in range(N_GOALS):
                if found >= per_scene or not valid[i]:
                    continue
                start = valid[i][0]
                for step in range(1, N_GOALS):
                    j = (i + step) % N_GOALS
                    # nearest configurations first: a free one ends the test at once
                    cands = sorted(valid[j], key=lambda q: float(np.linalg.norm(q - start)))
                    if not cands or check_segment(ps, start, cands[0]):
                        continue
                    if any(check_segment(ps, start, g) for g in cands[1:]):
                        continue
                    out.append(Query("blocked", scen, seed, i, prims, start.copy(), tuple(cands),
                                     f"{scen} seed {seed} goal {i} -> goal {j}", (scen, seed),
                                     tuple(float(v) for v in scene.goal(j).position), {"goal_index_to": j}))
                    found += 1
                    break
    return out


def hard_queries(families: Sequence[str], seeds: Sequence[int], robot: RobotModel) -> list[Query]:
    out = []
    for p in hard_problems(families, seeds, robot):
        out.append(Query("hard", p.family, p.seed, p.index, p.primitives, p.start, p.goals,
                         f"{p.name}: {p.start_label} -> {p.goal_label}", (p.family, p.seed),
                         None if p.goal_target is None else tuple(p.goal_target.position),
                         {"attempt": p.attempt}))
    return out
