"""Did the run's views show the goal free? The denominator of a family's success.

Every generated goal has an IK solution keeping ``GOAL_CLEARANCE_M`` (2 cm) from the true objects
(``robonav.world.scene_tools.sample_goals``). With one fixed camera, some of those goals lie
where the run's views never looked: behind a tall box, under a board, in a shelf. A run that
refuses such a goal (``goal_in_collision`` against unknown space) is safe, not wrong; a run that
refuses a goal the views did show free is a shortfall. This module tells them apart, after the run, from the
truth and the run's final belief:

    goal_observability(scene, goal, unknown_boxes, seed) -> {"label": ..., ...}

``label``:

* ``observable``: some IK solution keeps ``GOAL_CLEARANCE_M`` from every true object and from
  every unknown-space box of the final belief (the boxes inflated by the margin floor, as
  planning inflates them): a correct belief of what was seen leaves the goal free;
* ``hidden``: IK solutions with 2 cm true clearance exist, and every one of them enters space the
  views never saw (no safe run with these views reaches it; other views may show it);
* ``no_clear_solution``: the search found no IK solution with 2 cm true clearance (the search is
  randomised: the generator's own solution may be missed; counted apart, never as observable).

The search: the default grasp from ``IK_SEEDS`` seeds (up to ``IK_SOLUTIONS`` solutions), then
the grasp turned about the vertical by each of ``robonav.planning.goals.ALTERNATE_GRASP_TURNS_RAD``
(as the agent's TPEM tries them).

Scenes with moving objects are judged once the movers have passed (the moving-obstacle issue's
denominator: "goals that are free once the movers have passed"): every moving object stands where
its motion ends (``Motion.end_s``; motions end by validation), the static ones where they are.
The final belief's unknown space is used as it is, so a goal shadowed by a mover in the run's last
view counts as hidden: a run that waited for the mover and looked again could have seen it.
"""

from __future__ import annotations

import numpy as np

from robonav.limits import DEFAULT_LIMITS
from robonav.planning.goals import ALTERNATE_GRASP_TURNS_RAD, turned_about_vertical
from robonav.planning.margins import SafetyMargins
from robonav.planning.scene import build_planning_scene
from robonav.robot.kinematics import DEFAULT_TOOL_QUAT_WXYZ, Kinematics
from robonav.robot.model import load_robot
from robonav.world.scene_tools import ClearanceChecker

#: The clearance every generated goal has a solution for [m] (the issue's "2 cm clearance").
GOAL_CLEARANCE_M = 0.02
IK_SEEDS = 24
IK_SOLUTIONS = 16


def goal_observability(scene, goal_xyz, unknown_boxes, seed: int = 0, robot=None) -> dict:
    """``{"label", "clear_solutions", "observable_solutions"}`` (see the module docstring);
    ``unknown_boxes``: the unknown-space primitives of the run's final belief."""
    robot = robot or load_robot()
    kin = Kinematics(robot)
    rng = np.random.default_rng([int(seed), 0x0B5])
    truth = ClearanceChecker(objects_after_motion(scene.objects), f"{scene.name}-truth")
    hidden = build_planning_scene(list(unknown_boxes), robot, SafetyMargins().with_d_safe(DEFAULT_LIMITS.margin_floor_m))
    start = scene.start_q(robot)
    goal = np.asarray(goal_xyz, dtype=float)
    clear = seen = 0
    for turn in (None, *ALTERNATE_GRASP_TURNS_RAD):
        quat = None if turn is None else turned_about_vertical(DEFAULT_TOOL_QUAT_WXYZ, turn)
        res = kin.ik(goal, quat, start=start, n_seeds=IK_SEEDS if turn is None else IK_SEEDS // 4,
                     max_solutions=IK_SOLUTIONS if turn is None else IK_SOLUTIONS // 4, rng=rng)
        for q in res.solutions:
            if truth.clearance(q) < GOAL_CLEARANCE_M:
                continue
            clear += 1
            if hidden.is_valid(q):
                seen += 1
        if seen:
            break
    label = "observable" if seen else ("hidden" if clear else "no_clear_solution")
    out = {"label": label, "clear_solutions": clear, "observable_solutions": seen}
    if any(o.motion is not None for o in scene.objects):
        out["movers"] = "where their motion ends"
    return out


def objects_after_motion(objects) -> list:
    """The scene's objects once every motion has ended: each moving one at rest where it stops."""
    return [o if o.motion is None else o.model_copy(update={"position": tuple(float(v) for v in o.position_at(o.motion.end_s)),
                                                            "motion": None})
            for o in objects]
