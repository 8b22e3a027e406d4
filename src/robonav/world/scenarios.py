"""Seeded generators for the paper's workspaces (Section III) and our moving-obstacle scenario.

* ``S1`` empty workspace.
* ``S2`` obstacles only outside the reachable workspace (3-5 objects, 0.90-1.20 m from the base).
* ``S3`` sparse clutter: 1-2 objects outside, 4-6 inside, footprints at least 0.12 m apart.
* ``S4`` dense clutter: 1-3 outside, 8-11 inside, packed into the front of the workspace with
  footprints only 0.03-0.06 m apart.
* ``S5`` S4 plus 1-2 obstacles that slide through the workspace during execution (constant
  velocity 0.05-0.12 m/s, starting 0.3-1.5 s after execution begins).

Density is measured by :func:`clutter_density` (inside objects per square metre of the
workspace sector, and their mean nearest-neighbour footprint gap): S4 is denser than S3 on both.

Objects get everyday labels and sizes; they are placed where the fixed camera sees them (their
centroid projects inside the image), none overlaps another, and none comes within 0.05 m of the
robot at the start configuration. Each scenario carries ``N_GOALS`` = 30 goals in the goal
region, each with an IK solution (default grasp orientation, within limits, no self or floor
contact) that keeps at least ``GOAL_CLEARANCE_M`` = 3 cm from every object, including every
position a moving obstacle passes through; the paper's representative goal (0.36, 0.64, 0.10)
is the first goal whenever it qualifies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robonav.errors import InputError
from robonav.robot.model import load_robot
from robonav.world import workspace as ws
from robonav.world.families import FAMILIES
from robonav.world.scene import Motion, Scene
from robonav.world.scene_tools import ClearanceChecker, in_camera_view, make_object, sample_goals, swept_copies
from robonav.world.scene_tools import spec_footprint_radius as _footprint_radius
from robonav.world.scene_tools import spec_height as _height

SCENARIOS = ("S1", "S2", "S3", "S4", "S5")
N_GOALS = 30
GOAL_CLEARANCE_M = 0.03
START_CLEARANCE_M = 0.05
#: Generator version: bump when the same seed would give a different scene.
GENERATOR_VERSION = 1

# label, shape, (size ranges): box (sx, sy, sz); cylinder (r, h); sphere (r,)
CATALOGUE = (
    ("cardboard box", "box", ((0.10, 0.22), (0.10, 0.20), (0.08, 0.25))),
    ("book", "box", ((0.15, 0.24), (0.10, 0.17), (0.03, 0.06))),
    ("cereal box", "box", ((0.18, 0.20), (0.06, 0.08), (0.25, 0.30))),
    ("tissue box", "box", ((0.20, 0.24), (0.11, 0.13), (0.08, 0.11))),
    ("cup", "cylinder", ((0.035, 0.045), (0.08, 0.11))),
    ("mug", "cylinder", ((0.040, 0.050), (0.09, 0.11))),
    ("bottle", "cylinder", ((0.030, 0.040), (0.18, 0.28))),
    ("can", "cylinder", ((0.032, 0.034), (0.11, 0.13))),
    ("jar", "cylinder", ((0.045, 0.060), (0.10, 0.16))),
    ("ball", "sphere", ((0.035, 0.070),)),
)
MOVING_CATALOGUE = (
    ("cardboard box", "box", ((0.10, 0.14), (0.10, 0.14), (0.08, 0.14))),
    ("ball", "sphere", ((0.05, 0.07),)),
    ("tote", "box", ((0.16, 0.20), (0.12, 0.16), (0.08, 0.12))),
)


@dataclass(frozen=True)
class _Layout:
    n_inside: tuple[int, int]
    n_outside: tuple[int, int]
    gap: tuple[float, float]          # footprint gap range between neighbours [m]
    inside_r: tuple[float, float]     # support-point radius range for inside objects [m]
    inside_az_deg: float              # |azimuth| bound for inside objects
    n_moving: tuple[int, int] = (0, 0)


LAYOUTS = {
    "S1": _Layout((0, 0), (0, 0), (0.0, 0.0), (0.3, 0.78), 80.0),
    "S2": _Layout((0, 0), (3, 5), (0.10, 0.5), (0.3, 0.78), 80.0),
    "S3": _Layout((4, 6), (1, 2), (0.12, 0.5), (0.30, 0.78), 80.0),
    "S4": _Layout((8, 11), (1, 3), (0.03, 0.06), (0.32, 0.72), 70.0),
    "S5": _Layout((8, 11), (1, 3), (0.03, 0.06), (0.32, 0.72), 70.0, n_moving=(1, 2)),
}
OUTSIDE_R = (0.90, 1.20)
OUTSIDE_AZ_DEG = 50.0


def _sample_object(rng: np.random.Generator, oid: str, catalogue=CATALOGUE):
    label, shape, ranges = catalogue[rng.integers(len(catalogue))]
    dims = [round(float(rng.uniform(*r)), 3) for r in ranges]
    if shape == "box":
        return dict(id=oid, label=label, shape="box", size=tuple(dims), yaw=round(float(rng.uniform(-math.pi / 2, math.pi / 2)), 3))
    if shape == "cylinder":
        return dict(id=oid, label=label, shape="cylinder", radius=dims[0], height=dims[1])
    return dict(id=oid, label=label, shape="sphere", radius=dims[0])


def clutter_density(scene: Scene) -> tuple[float, float]:
    """(inside objects per m^2 of workspace sector, mean nearest-neighbour footprint gap [m])."""
    inside = [o for o in scene.objects if not o.moving and ws.footprint_in_workspace(o.position, o.footprint_radius)]
    area = (ws.AZIMUTH_MAX_RAD) * (ws.R_MAX_M**2 - ws.R_MIN_M**2)  # sector of 2*az_max
    gaps = []
    for a in inside:
        d = [math.dist(a.position[:2], b.position[:2]) - a.footprint_radius - b.footprint_radius for b in inside if b is not a]
        if d:
            gaps.append(min(d))
    return len(inside) / area, float(np.mean(gaps)) if gaps else float("inf")


def _place(rng, specs_placed: list, spec: dict, r_range, az_deg, gap_range, start_check, tries=400):
    fr = _footprint_radius(spec)
    for _ in range(tries):
        r = math.sqrt(rng.uniform(r_range[0] ** 2, r_range[1] ** 2))
        az = math.radians(rng.uniform(-az_deg, az_deg))
        xy = np.array([r * math.cos(az), r * math.sin(az)])
        if not in_camera_view((xy[0], xy[1], _height(spec) / 2)):
            continue
        gaps = [math.dist(xy, p) - fr - pf for p, pf in specs_placed]
        if gaps and min(gaps) < gap_range[0]:
            continue
        # dense layouts pack objects: a new one must sit near an existing one
        if gaps and gap_range[1] < 0.2 and min(gaps) > gap_range[1] + 0.10:
            continue
        obj = make_object(spec, xy)
        if start_check(obj) < START_CLEARANCE_M:
            continue
        return obj
    return None


def scenario_names() -> tuple[str, ...]:
    """Every scenario name: the built-in S1-S5, then the registered families (robonav.world.families)."""
    return SCENARIOS + tuple(n for n in FAMILIES if n not in SCENARIOS)


def generate_scenario(name: str, seed: int = 0, n_goals: int = N_GOALS) -> Scene:
    """The scenario ``name`` (S1..S5 or a registered family) for ``seed``: same seed, same scene."""
    key = str(name).upper()
    if key not in LAYOUTS and key not in FAMILIES:
        raise InputError(f"unknown scenario '{name}' (valid: {', '.join(scenario_names())})")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    if key in FAMILIES:
        return FAMILIES[key].generate(seed, n_goals)
    layout = LAYOUTS[key]
    rng = np.random.default_rng([GENERATOR_VERSION, SCENARIOS.index(key), seed])
    robot = load_robot()
    home = robot.home
    objects: list = []
    placed: list[tuple[np.ndarray, float]] = []

    def start_clearance(obj) -> float:
        return ClearanceChecker([obj], "probe").clearance(home)

    # moving obstacles first: they slide along y across the front of the workspace
    corridors: list = []
    for k in range(int(rng.integers(layout.n_moving[0], layout.n_moving[1] + 1))):
        spec = _sample_object(rng, f"m{k + 1}", MOVING_CATALOGUE)
        for _ in range(100):
            x = float(rng.uniform(0.35, 0.60))
            side = 1.0 if rng.random() < 0.5 else -1.0
            y0 = side * float(rng.uniform(0.80, 0.95))
            speed = float(rng.uniform(0.05, 0.12))
            travel = float(rng.uniform(0.8, 1.4))
            start_s = round(float(rng.uniform(0.3, 1.5)), 2)
            motion = Motion(velocity=(0.0, round(-side * speed, 3), 0.0), start_s=start_s,
                            stop_s=round(start_s + travel / speed, 2))
            obj = make_object(spec, (x, y0), motion)
            if start_clearance(obj) >= START_CLEARANCE_M and all(abs(x - c.position[0]) > 0.2 for c in corridors):
                corridors.append(obj)
                break
    corridor_copies = [c for m in corridors for c in swept_copies(m)]
    for c in corridor_copies:
        placed.append((np.array(c.position[:2]), c.footprint_radius + 0.03))

    n_out = int(rng.integers(layout.n_outside[0], layout.n_outside[1] + 1))
    n_in = int(rng.integers(layout.n_inside[0], layout.n_inside[1] + 1))
    for k in range(n_in):
        spec = _sample_object(rng, f"o{len(objects) + 1}")
        obj = _place(rng, placed, spec, layout.inside_r, layout.inside_az_deg, layout.gap, start_clearance)
        if obj is not None and ws.footprint_in_workspace(obj.position, obj.footprint_radius):
            objects.append(obj)
            placed.append((np.array(obj.position[:2]), obj.footprint_radius))
    for k in range(n_out):
        spec = _sample_object(rng, f"o{len(objects) + 1}")
        for _ in range(50):
            obj = _place(rng, placed, spec, OUTSIDE_R, OUTSIDE_AZ_DEG, (0.10, 0.5), start_clearance)
            if obj is None or not ws.footprint_in_workspace(obj.position, obj.footprint_radius):
                break
        if obj is not None and not ws.footprint_in_workspace(obj.position, obj.footprint_radius):
            objects.append(obj)
            placed.append((np.array(obj.position[:2]), obj.footprint_radius))
    objects.extend(corridors)

    checker = ClearanceChecker([o for o in objects if not o.moving] + corridor_copies, f"{key}_goals")
    goals = sample_goals(rng, checker, robot, n_goals, GOAL_CLEARANCE_M, f"{key} seed {seed}")
    return Scene(format="robonav-scene/1", name=f"{key.lower()}_seed{seed}", start="home", goals=goals, objects=objects)
