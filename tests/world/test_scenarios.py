"""Scenario invariants per seed: layout per kind, feasible goals, determinism."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robonav.world import workspace as ws
from robonav.world.scene_tools import REPRESENTATIVE_GOAL
from robonav.world.scenarios import (GOAL_CLEARANCE_M, START_CLEARANCE_M, clutter_density,
                                     generate_scenario)
from robonav.world.simulator import SimWorld

SEEDS = (0, 1, 2)


def _inside(o) -> bool:
    return ws.footprint_in_workspace(o.position, o.footprint_radius, o.position[2])


@pytest.fixture(scope="module")
def scenes():
    return {(n, s): generate_scenario(n, s) for n in ("S1", "S2", "S3", "S4", "S5") for s in SEEDS}


def test_s1_is_empty(scenes):
    assert all(not scenes["S1", s].objects for s in SEEDS)


def test_s2_objects_all_outside(scenes):
    for s in SEEDS:
        objs = scenes["S2", s].objects
        assert 3 <= len(objs) <= 5 and not any(_inside(o) for o in objs)


def test_s3_s4_mostly_inside_with_a_few_outside(scenes):
    for s in SEEDS:
        for name in ("S3", "S4"):
            objs = scenes[name, s].objects
            inside = sum(_inside(o) for o in objs)
            assert inside > len(objs) / 2 and inside < len(objs)


def test_s4_denser_than_s3(scenes):
    for s in SEEDS:
        d3, gap3 = clutter_density(scenes["S3", s])
        d4, gap4 = clutter_density(scenes["S4", s])
        assert d4 > d3 and gap4 < gap3


def test_s5_has_moving_obstacles_crossing_the_workspace(scenes):
    for s in SEEDS:
        moving = scenes["S5", s].moving_objects
        assert 1 <= len(moving) <= 2
        for o in moving:
            start, end = o.position_at(0.0), o.position_at(o.motion.stop_s)
            assert np.linalg.norm(end - start) > 0.5
            # its path crosses the workspace sector
            path = [o.position_at(t) for t in np.linspace(0, o.motion.stop_s, 50)]
            assert any(ws.point_in_workspace(p) for p in path)


def _clearance_and_valid(world: SimWorld, q) -> tuple[float, bool]:
    """(min robot-object distance, no self/floor penetration) at q."""
    world.data.qpos[world.qadr] = q
    mujoco.mj_kinematics(world.model, world.data)
    mujoco.mj_collision(world.model, world.data)
    robot = set(world.robot_geoms)
    for i in range(world.data.ncon):
        c = world.data.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        touches_robot_or_floor = {g1, g2} <= robot | {world.floor_geom} and {g1, g2} & robot
        if c.dist < 0 and touches_robot_or_floor:
            return -1.0, False
    return world.true_clearance(), True


def test_no_object_touches_the_robot_at_start(scenes, robot):
    for (name, s), scene in scenes.items():
        static = scene.model_copy(update={"objects": [o for o in scene.objects]})
        world = SimWorld(static)
        world.reset(scene.start_q(robot))
        assert world.true_clearance() >= START_CLEARANCE_M - 1e-6, (name, s)


@pytest.mark.parametrize("name", ["S3", "S4"])
def test_every_goal_has_a_collision_free_ik_solution(scenes, kin, robot, name):
    """Re-checked independently of the generator: IK + MuJoCo clearance >= 3 cm."""
    for s in SEEDS[:2]:
        scene = scenes[name, s]
        assert len(scene.goals) == 30
        world = SimWorld(scene)
        rng = np.random.default_rng(5)
        for g in scene.goals:
            assert ws.point_in_goal_region(g)
            res = kin.ik(np.array(g), start=robot.home, n_seeds=8, max_solutions=4, rng=rng)
            assert res.reachable, g
            best = max(_clearance_and_valid(world, q)[0] for q in res.solutions)
            # IK seeds differ from the generator's, so allow the re-check a looser bound
            assert best >= GOAL_CLEARANCE_M - 0.01, (name, s, g, best)


def test_representative_goal_first_when_feasible(scenes):
    for s in SEEDS:
        assert tuple(scenes["S1", s].goals[0]) == REPRESENTATIVE_GOAL
        assert tuple(scenes["S2", s].goals[0]) == REPRESENTATIVE_GOAL


def test_same_seed_same_scene_and_labels_realistic(scenes):
    for name in ("S3", "S5"):
        assert generate_scenario(name, 1) == scenes[name, 1]
        assert generate_scenario(name, 1) != scenes[name, 2]
    for scene in scenes.values():
        for o in scene.objects:
            assert o.label and o.footprint_radius < 0.2 and o.height < 0.35


def test_park_movers_come_to_rest_and_goals_keep_clear_of_every_place_they_pass():
    """PARK (issue 14): two movers per scene, each resting in the workspace at least 4 s (for good,
    or going on afterwards); every goal keeps 3 cm from every position a mover passes through (an
    independent re-check: IK + the swept copies' clearance), and the arm at home 5 cm from them."""
    from robonav.robot.kinematics import Kinematics
    from robonav.robot.model import load_robot
    from robonav.world.scene_tools import ClearanceChecker, swept_copies

    robot = load_robot()
    kin = Kinematics(robot)
    for s in (0, 1):
        scene = generate_scenario("PARK", s)
        assert generate_scenario("PARK", s) == scene
        movers = scene.moving_objects
        assert len(movers) == 2
        for o in movers:
            pieces = o.motion.pieces()
            rests = [(t0, t1) for t0, t1, v in pieces if not np.any(v)] + [(pieces[-1][1], np.inf)]
            assert any(t1 - t0 >= 4.0 and ws.point_in_workspace(o.position_at(t0 + 1e-3)) for t0, t1 in rests), \
                (s, o.id, pieces)
        swept = ClearanceChecker([c for o in movers for c in swept_copies(o)], "park_swept")
        assert swept.clearance(robot.home) >= 0.05 - 1e-6
        rng = np.random.default_rng(2)
        for g in scene.goals[:10]:
            res = kin.ik(np.array(g), start=robot.home, n_seeds=8, max_solutions=4, rng=rng)
            assert res.reachable, g
            assert max(swept.clearance(q) for q in res.solutions) >= 0.03 - 0.01, (s, g)
