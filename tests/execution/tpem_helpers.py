"""Shared constructions for the TPEM tests: scenes, a fresh world + TPEM, truth checks.

TPEM is handed the scene's *true* objects as primitives (``primitives_from_scene``, the oracle
path), taken at the world's current execution time, as a perfect perception would report them.
"""

from __future__ import annotations

import numpy as np
from planning_helpers import IndependentClearance, kinematics, robot

from robonav.tpem import TPEM, PlanRequest
from robonav.world.primitives import primitives_from_scene
from robonav.world.scene import BoxObject, Motion, Scene
from robonav.world.simulator import SimWorld

FORMAT = "robonav-scene/1"
#: the paper's representative goal; from home the direct motion sweeps the TCP through
#: (0.69, 0.29, 0.39) m, where the intruder below comes to rest.
GOAL_LEFT = (0.36, 0.64, 0.10)
GOAL_RIGHT = (0.5, -0.3, 0.2)
INTRUDER_FINAL = (0.72, 0.33, 0.0)
INTRUDER_SIZE = (0.14, 0.14, 0.40)


def make_scene(name: str, objects=(), goals=()) -> Scene:
    return Scene(format=FORMAT, name=name, goals=list(goals), objects=list(objects))


def intruder_scene(travel_m: float = 0.15, speed: float = 0.5, start_s: float = 0.5) -> Scene:
    """A cardboard box beside the path (x = 0.72 + travel) that slides in -x, starting ``start_s``
    after execution begins, and comes to rest at ``INTRUDER_FINAL``, across the direct path from
    home to ``GOAL_LEFT``."""
    x0 = INTRUDER_FINAL[0] + travel_m
    box = BoxObject(id="intruder", label="cardboard box", shape="box", position=(round(x0, 4), INTRUDER_FINAL[1], 0.0),
                    size=INTRUDER_SIZE,
                    motion=Motion(velocity=(-speed, 0.0, 0.0), start_s=start_s,
                                  stop_s=round(start_s + travel_m / speed, 4)))
    return make_scene("intruder", [box], [GOAL_LEFT])


def wall_scene(height: float = 0.8) -> Scene:
    """A 2 cm wall, floor to ``height``, along y = -0.16 from x = 0.25 to 0.90 m: between the home
    pose and ``WALL_GOAL``; most IK solutions of the goal cannot be reached by the direct motion."""
    wall = BoxObject(id="wall", label="wall", shape="box", position=(0.575, -0.16, 0.0), size=(0.65, 0.02, height))
    return make_scene("wall", [wall], [WALL_GOAL])


#: 0.65 m out (0.50 before the real 2F-85 mounting: with the default grasp turned about the tool
#: axis, the direct motion then reached some of that goal's IK solutions around the wall's end)
WALL_GOAL = (0.65, -0.4, 0.15)


def fresh(scene: Scene, q0=None, tracker: str = "perception"):
    """(world at rest at ``q0`` (home), a TPEM on it with the moving-obstacle ``tracker``)."""
    w = SimWorld(scene)
    w.reset(robot().home if q0 is None else q0)
    return w, TPEM(w, robot(), tracker=tracker)


def truth_prims(scene: Scene, world) -> list:
    return primitives_from_scene(scene, world.t_exec)


def request(planner: str = "RRTConnect", velocity: float = 0.5, margin: float = 0.02, **kw) -> PlanRequest:
    return PlanRequest(planner=planner, velocity_scale=velocity, safety_margin_m=margin, **kw)


def tcp(q) -> np.ndarray:
    return kinematics().fk(np.asarray(q, dtype=float))[0]


def independent_min_clearance(scene: Scene, t, Q, every: int = 10) -> float:
    """Smallest robot-object distance [m] over the executed samples (every ``every``-th and the
    last), computed by the test in its own world with the moving objects placed at each sample's
    execution time (objects only; the floor is checked by ``min_floor_distance``)."""
    ic = IndependentClearance(scene)
    idx = list(range(0, len(Q), every)) + [len(Q) - 1]
    best = np.inf
    for i in idx:
        ic.world.move_obstacles(float(t[i]))
        d = ic.at(Q[i])
        best = min(best, min((v for k, v in d.items() if k != "floor"), default=np.inf))
    return float(best)


def max_velocity_ratio(outcome, scale: float | None = None) -> np.ndarray:
    """Per joint, max |finite-difference velocity| of executed_q over the scaled Gen3 limit."""
    Q, t = np.asarray(outcome.executed_q), np.asarray(outcome.executed_t)
    qd = np.diff(Q, axis=0) / np.diff(t)[:, None]
    s = outcome.request["velocity_scale"] if scale is None else scale
    return np.max(np.abs(qd), axis=0) / (s * robot().v_max)
