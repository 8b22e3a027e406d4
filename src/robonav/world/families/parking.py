"""``PARK``: movers that come to rest in the workspace and stay a while -- some for good, some
going on again after the tracker has had time to call them still (issue #14).

Written after the tracker's settled-object release was tuned on S5 (a track at rest ``SETTLED_S``
after its quiet model wins rejoins the static scene at the next view), to judge it on motions it
was not made on: long rests near the goals, and restarts from rest after the release.

Each scene has the sparse static clutter of ``MOVERS`` and two movers of two different kinds:

* ``park``: slides in from one side of the front of the workspace at 6-12 cm/s and stops there
  for good;
* ``pause``: slides in, rests 4-8 s, and goes on across at the same speed, out of the workspace;
* ``nudge``: slides in, rests 4-7 s, moves 6-12 cm further at 3-6 cm/s, and rests there for good;
* ``back``: comes straight toward the arm's base from the edge of the workspace, rests 4-8 s at
  0.5-0.6 m from it, and backs off the way it came.

The rules are ``MOVERS``': every mover's whole path keeps 5 cm from the arm at home; the two movers
keep 10 cm from each other; static objects keep 3 cm from every mover's path; goals keep
``GOAL_CLEARANCE_M`` (3 cm) from every position a mover passes through, so every goal is free
whether a mover has stopped, stays or has gone.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.robot.model import load_robot
from robonav.world.families.movers import GOAL_CLEARANCE_M, MOVING, _movers, _r, _spec, scene_with_movers
from robonav.world.scene import Leg, Motion, Scene
from robonav.world.scene_tools import make_object

NAME = "PARK"
KINDS = ("park", "pause", "nudge", "back")
#: generator version: bump when the same seed would give a different scene
VERSION = 1

__all__ = ["NAME", "DESCRIPTION", "GOAL_CLEARANCE_M", "generate"]


def _mover(rng, kind: str, oid: str):
    """One mover of ``kind`` (see the module docstring)."""
    spec = _spec(rng, oid, MOVING)
    speed = rng.uniform(0.06, 0.12)
    side = 1.0 if rng.random() < 0.5 else -1.0
    start = _r(rng.uniform(0.2, 1.5))
    if kind == "back":
        az = side * math.radians(rng.uniform(20.0, 55.0))
        r0, r1 = rng.uniform(0.85, 0.95), rng.uniform(0.50, 0.60)
        u = np.array([math.cos(az), math.sin(az)])
        t_in = (r0 - r1) / speed
        v = -speed * u
        motion = Motion(velocity=(_r(v[0]), _r(v[1]), 0.0), start_s=start, stop_s=_r(start + t_in),
                        legs=(Leg(velocity=(0.0, 0.0, 0.0), duration_s=_r(rng.uniform(4.0, 8.0))),
                              Leg(velocity=(_r(-v[0]), _r(-v[1]), 0.0), duration_s=_r(t_in))))
        return make_object(spec, tuple(r0 * u), motion)
    x, y0 = rng.uniform(0.38, 0.62), side * rng.uniform(0.75, 0.9)
    y_stop = side * rng.uniform(-0.25, 0.35)                 # where it comes to rest, in front of the arm
    t_in = abs(y0 - y_stop) / speed
    vy = _r(-side * speed)
    legs: tuple = ()
    if kind == "pause":
        t_out = abs(y_stop + side * 0.85) / speed          # on across, out of the workspace
        legs = (Leg(velocity=(0.0, 0.0, 0.0), duration_s=_r(rng.uniform(4.0, 8.0))),
                Leg(velocity=(0.0, vy, 0.0), duration_s=_r(t_out)))
    elif kind == "nudge":
        slow = rng.uniform(0.03, 0.06)
        legs = (Leg(velocity=(0.0, 0.0, 0.0), duration_s=_r(rng.uniform(4.0, 7.0))),
                Leg(velocity=(0.0, _r(-side * slow), 0.0), duration_s=_r(rng.uniform(0.06, 0.12) / slow)))
    motion = Motion(velocity=(0.0, vy, 0.0), start_s=start, stop_s=_r(start + t_in), legs=legs or None)
    return make_object(spec, (x, y0), motion)


def generate(seed: int, n_goals: int) -> Scene:
    """The PARK scene for ``seed`` (same seed, same scene) with ``n_goals`` goals."""
    rng = np.random.default_rng([VERSION, 141, int(seed)])
    robot = load_robot()
    for _ in range(20):
        kinds = [str(k) for k in rng.choice(KINDS, size=2, replace=False)]
        movers, paths = _movers(rng, kinds, robot.home, make=_mover)
        if movers:
            break
    else:
        raise RuntimeError(f"{NAME} seed {seed}: no two compatible mover paths")
    return scene_with_movers(rng, robot, movers, paths, n_goals, NAME, f"park_seed{seed}")


DESCRIPTION = "two movers that come to rest in the workspace: stay, go on after 4-8 s, creep on, or back off"
