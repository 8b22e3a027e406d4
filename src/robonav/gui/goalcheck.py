"""What the operator sees of a goal before running: is it reachable, and how far is it from the
shown objects. No viser here.

* reachability: IK solutions for the TCP at the goal (``robonav.planning.goals.select_goal_configs``,
  the planner's own goal selection, with the goal's orientation or the default grasp), and how many
  of them the planning scene of the **true** objects (each inflated by its sigma_i) accepts;
* clearance: the signed distance [m] from the goal point to each true object's surface
  (``geometry.scene_object_distance``: primitives and mesh objects, at execution time 0 for moving
  ones), the nearest named.

Base frame, metres. The planning scene is built once per scene (:class:`GoalChecker`); not
thread-safe: call it from one thread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robonav.gui import geometry as geo
from robonav.planning.goals import select_goal_configs
from robonav.planning.scene import build_planning_scene
from robonav.robot.kinematics import Kinematics
from robonav.world.primitives import primitives_from_scene
from robonav.world.scene import GoalPose, Scene


@dataclass(frozen=True)
class GoalCheck:
    """``solutions``: IK solutions found; ``valid``: those clear of the inflated true objects;
    ``violation``: what the nearest solution violates when none is valid; ``clearance_m``: goal
    point to the nearest true object's surface (None: no objects), ``nearest``: that object's id."""

    solutions: int
    valid: int
    violation: str
    clearance_m: float | None
    nearest: str | None

    @property
    def reachable(self) -> bool:
        return self.solutions > 0


def goal_clearance(scene: Scene, point) -> tuple[float | None, str | None]:
    """(signed distance [m], object id) from ``point`` to the nearest true object of ``scene``."""
    best: tuple[float | None, str | None] = (None, None)
    for obj in scene.objects:
        d = geo.scene_object_distance(point, obj)
        if best[0] is None or d < best[0]:
            best = (d, obj.id)
    return best


class GoalChecker:
    """Checks goals of one scene from its start configuration ``start_q`` (7,) [rad]."""

    def __init__(self, scene: Scene, start_q, seed: int = 0):
        self.scene, self.start_q, self.seed = scene, np.asarray(start_q, dtype=float), int(seed)
        self.kin = Kinematics()
        self.planning = build_planning_scene(primitives_from_scene(scene))

    def check(self, goal: GoalPose) -> GoalCheck:
        pos = np.asarray(goal.position, dtype=float)
        quat = None if goal.quat_wxyz is None else np.asarray(goal.quat_wxyz, dtype=float)
        sel = select_goal_configs(self.kin, self.planning, pos, quat, self.start_q, self.seed, thorough=False)
        d, nearest = goal_clearance(self.scene, pos)
        return GoalCheck(len(sel.solutions), len(sel.valid), sel.nearest_violation, d, nearest)


def check_text(c: GoalCheck) -> str:
    """One line for the page."""
    if not c.reachable:
        reach = "not reachable: no IK solution for the TCP there"
    elif c.valid:
        reach = f"reachable: {c.valid} of {c.solutions} IK solutions clear of the inflated objects"
    else:
        reach = f"IK solutions exist ({c.solutions}) but none is clear of the inflated objects ({c.violation})"
    if c.clearance_m is None:
        return reach + "; no objects in the scene."
    where = "inside" if c.clearance_m < 0 else "from"
    return f"{reach}; {abs(c.clearance_m) * 1000:.0f} mm {where} the nearest object ({c.nearest})."
