"""``MOVERS``: moving obstacles that do more than slide through at constant velocity (issue #14).

Each scene has sparse static clutter (3-6 everyday objects inside the workspace, 0-2 outside) and
two movers, each of a different kind:

* ``midstart``: already moving when execution starts (``start_s`` = 0), from inside the view;
* ``reverse``: slides in from one side, turns back part-way and leaves the way it came;
* ``stop``: slides across the front of the workspace, stops in the way for 1.5-3 s, goes on;
* ``approach``: comes straight toward the arm's base from the edge of the workspace, pauses at
  0.5-0.6 m from it, and backs off;
* ``person``: a tall person-like obstacle (a 1.7 m cylinder, 0.18-0.22 m radius) walking across
  the far side of the workspace at 0.3-0.5 m/s.

Every mover's whole path keeps 5 cm from the arm at its start configuration (the arm at rest
cannot be run into); the two movers never come within 10 cm of each other; static objects keep 3 cm from every mover's
path. Goals (``GOAL_CLEARANCE_M`` = 3 cm, as S1-S5) keep clear of every position a mover passes
through, so every goal is free once the movers have passed.
"""

from __future__ import annotations

import math

import numpy as np

from robonav.robot.model import load_robot
from robonav.world import workspace as ws
from robonav.world.scene import Leg, Motion, Scene
from robonav.world.scene_tools import ClearanceChecker, in_camera_view, make_object, sample_goals, swept_copies

NAME = "MOVERS"
GOAL_CLEARANCE_M = 0.03
START_CLEARANCE_M = 0.05
KINDS = ("midstart", "reverse", "stop", "approach", "person")
#: generator version: bump when the same seed would give a different scene
VERSION = 1

STATIC = (
    ("cardboard box", "box", ((0.10, 0.20), (0.10, 0.18), (0.08, 0.22))),
    ("book", "box", ((0.15, 0.24), (0.10, 0.17), (0.03, 0.06))),
    ("mug", "cylinder", ((0.040, 0.050), (0.09, 0.11))),
    ("bottle", "cylinder", ((0.030, 0.040), (0.18, 0.28))),
    ("jar", "cylinder", ((0.045, 0.060), (0.10, 0.16))),
)
MOVING = (
    ("cardboard box", "box", ((0.10, 0.14), (0.10, 0.14), (0.08, 0.14))),
    ("tote", "box", ((0.16, 0.20), (0.12, 0.16), (0.08, 0.12))),
    ("ball", "sphere", ((0.05, 0.07),)),
)


def _spec(rng, oid: str, catalogue) -> dict:
    label, shape, ranges = catalogue[rng.integers(len(catalogue))]
    d = [round(float(rng.uniform(*r)), 3) for r in ranges]
    if shape == "box":
        return dict(id=oid, label=label, shape="box", size=tuple(d), yaw=round(float(rng.uniform(-1.5, 1.5)), 3))
    if shape == "cylinder":
        return dict(id=oid, label=label, shape="cylinder", radius=d[0], height=d[1])
    return dict(id=oid, label=label, shape="sphere", radius=d[0])


def _r(x: float) -> float:
    return round(float(x), 3)


def _mover(rng, kind: str, oid: str):
    """One mover of ``kind``: (its object, or None when this draw is out of view)."""
    if kind == "person":
        spec = dict(id=oid, label="person", shape="cylinder", radius=_r(rng.uniform(0.18, 0.22)), height=1.7)
        side = 1.0 if rng.random() < 0.5 else -1.0
        x, y0, speed = rng.uniform(0.88, 1.0), side * rng.uniform(0.95, 1.1), rng.uniform(0.3, 0.5)
        start = _r(rng.uniform(0.3, 2.0))
        travel = 2 * abs(y0)
        motion = Motion(velocity=(0.0, _r(-side * speed), 0.0), start_s=start, stop_s=_r(start + travel / speed))
        return make_object(spec, (x, y0), motion)
    spec = _spec(rng, oid, MOVING)
    speed = rng.uniform(0.06, 0.15)
    side = 1.0 if rng.random() < 0.5 else -1.0
    if kind == "midstart":
        x, y0 = rng.uniform(0.40, 0.62), side * rng.uniform(0.35, 0.55)
        travel = rng.uniform(0.5, 0.9)
        motion = Motion(velocity=(0.0, _r(-side * speed), 0.0), start_s=0.0, stop_s=_r(travel / speed))
        xy = (x, y0)
    elif kind == "reverse":
        x, y0 = rng.uniform(0.38, 0.62), side * rng.uniform(0.75, 0.9)
        t_in = rng.uniform(0.5, 0.7) / speed
        start = _r(rng.uniform(0.2, 1.2))
        motion = Motion(velocity=(0.0, _r(-side * speed), 0.0), start_s=start, stop_s=_r(start + t_in),
                        legs=(Leg(velocity=(0.0, _r(side * speed), 0.0), duration_s=_r(t_in)),))
        xy = (x, y0)
    elif kind == "stop":
        x, y0 = rng.uniform(0.38, 0.62), side * rng.uniform(0.75, 0.9)
        t_in = abs(y0) / speed * rng.uniform(0.8, 1.0)
        start = _r(rng.uniform(0.2, 1.2))
        motion = Motion(velocity=(0.0, _r(-side * speed), 0.0), start_s=start, stop_s=_r(start + t_in),
                        legs=(Leg(velocity=(0.0, 0.0, 0.0), duration_s=_r(rng.uniform(1.5, 3.0))),
                              Leg(velocity=(0.0, _r(-side * speed), 0.0), duration_s=_r(t_in))))
        xy = (x, y0)
    else:   # approach: radially toward the base, pause, back off
        az = side * math.radians(rng.uniform(25.0, 55.0))
        r0, r1 = rng.uniform(0.85, 0.95), rng.uniform(0.50, 0.60)
        u = np.array([math.cos(az), math.sin(az)])
        t_in = (r0 - r1) / speed
        start = _r(rng.uniform(0.2, 1.2))
        v = -speed * u
        motion = Motion(velocity=(_r(v[0]), _r(v[1]), 0.0), start_s=start, stop_s=_r(start + t_in),
                        legs=(Leg(velocity=(0.0, 0.0, 0.0), duration_s=_r(rng.uniform(1.0, 2.0))),
                              Leg(velocity=(_r(-v[0]), _r(-v[1]), 0.0), duration_s=_r(t_in))))
        xy = tuple(r0 * u)
    return make_object(spec, xy, motion)


def _closest_approach(a, b, step_s: float = 0.1) -> float:
    """Smallest horizontal distance [m] between two movers' support points at the same time."""
    end = max(a.motion.end_s, b.motion.end_s)
    ts = np.arange(0.0, end + step_s, step_s)
    return min(math.dist(a.position_at(t)[:2], b.position_at(t)[:2]) for t in ts)


def _footprint(obj) -> float:
    return float(obj.footprint_radius)


def _movers(rng, kinds: list[str], home: np.ndarray, tries: int = 40, make=None):
    """Movers of ``kinds`` (``make(rng, kind, oid)``, default this module's) and their swept copies
    meeting the module's rules; ([], []) if none found."""
    make = make or _mover
    movers, paths = [], []
    for k, kind in enumerate(kinds):
        for _ in range(tries):
            obj = make(rng, kind, f"m{k + 1}")
            if any(_closest_approach(obj, m) < _footprint(obj) + _footprint(m) + 0.10 for m in movers):
                continue
            copies = swept_copies(obj)
            if ClearanceChecker(copies, "movers_probe").clearance(home) < START_CLEARANCE_M:
                continue
            movers.append(obj)
            paths.append(copies)
            break
        else:
            return [], []
    return movers, paths


def generate(seed: int, n_goals: int) -> Scene:
    """The MOVERS scene for ``seed`` (same seed, same scene) with ``n_goals`` goals."""
    rng = np.random.default_rng([VERSION, 14, int(seed)])
    robot = load_robot()
    home = robot.home
    for _ in range(20):
        kinds = [str(k) for k in rng.choice(KINDS, size=2, replace=False)]
        movers, paths = _movers(rng, kinds, home)
        if movers:
            break
    else:
        raise RuntimeError(f"{NAME} seed {seed}: no two compatible mover paths")
    return scene_with_movers(rng, robot, movers, paths, n_goals, NAME, f"movers_seed{seed}")


def scene_with_movers(rng, robot, movers: list, paths: list, n_goals: int, family: str, name: str) -> Scene:
    """The scene around ``movers`` (their swept copies ``paths``): sparse static clutter (3-6
    objects inside the workspace, 0-2 outside) keeping 3 cm from every mover's path and 5 cm from
    the arm at home, and ``n_goals`` goals keeping ``GOAL_CLEARANCE_M`` from every static object
    and every position a mover passes through."""
    home = robot.home
    swept = [c for p in paths for c in p]
    placed = [(np.array(c.position[:2]), _footprint(c) + GOAL_CLEARANCE_M) for c in swept]
    objects = []
    n_in, n_out = int(rng.integers(3, 7)), int(rng.integers(0, 3))
    for k in range(n_in + n_out):
        inside = k < n_in
        spec = _spec(rng, f"o{len(objects) + 1}", STATIC)
        for _ in range(300):
            r = rng.uniform(0.32, 0.75) if inside else rng.uniform(0.95, 1.2)
            az = math.radians(rng.uniform(-75.0, 75.0) if inside else rng.uniform(-50.0, 50.0))
            xy = np.array([r * math.cos(az), r * math.sin(az)])
            obj = make_object(spec, xy)
            fr = _footprint(obj)
            if not in_camera_view((xy[0], xy[1], 0.05)):
                continue
            if any(math.dist(xy, p) < fr + pr + 0.04 for p, pr in placed):
                continue
            if ws.footprint_in_workspace(obj.position, fr) != inside:
                continue
            if ClearanceChecker([obj], "movers_probe").clearance(home) < START_CLEARANCE_M:
                continue
            objects.append(obj)
            placed.append((xy, fr))
            break
    objects.extend(movers)
    checker = ClearanceChecker([o for o in objects if not o.moving] + swept, f"{family}_goals")
    goals = sample_goals(rng, checker, robot, n_goals, GOAL_CLEARANCE_M, f"{family} {name}")
    return Scene(format="robonav-scene/1", name=name, start="home", goals=goals, objects=objects)


DESCRIPTION = "two movers that start mid-motion, reverse, stop in the way, approach the arm, or walk through as a tall person"
