"""The report's robot-obstacle distances (one probe world, slots moved per obstacle) against a
world compiled with the obstacles in it, as the world builder places them."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robonav.perception.robot_distance import DISTANCE_RANGE_M, robot_obstacle_distances, scene_object
from robonav.world.scene import Scene
from robonav.world.simulator import OBJECT_PREFIX, SimWorld


def compiled_distances(q, obstacles) -> np.ndarray:
    """The reference: every obstacle compiled into one world, ``mj_geomDistance`` to each."""
    scene = Scene(format="robonav-scene/1", name="reference",
                  objects=[scene_object(i, *o) for i, o in enumerate(obstacles)])
    world = SimWorld(scene)
    world.reset(np.asarray(q, dtype=float))
    out = np.full(len(obstacles), DISTANCE_RANGE_M)
    for i in range(len(obstacles)):
        g = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, f"{OBJECT_PREFIX}p{i}")
        for rg in world.robot_geoms:
            out[i] = min(out[i], mujoco.mj_geomDistance(world.model, world.data, rg, g, DISTANCE_RANGE_M, None))
    return out


def random_obstacles(rng, n):
    out = []
    for _ in range(n):
        shape = rng.choice(["box", "cylinder", "sphere"])
        pos = rng.uniform([-0.2, -0.7, 0.0], [0.9, 0.7, 0.5])
        if shape == "box":
            dims = tuple(rng.uniform(0.02, 0.4, 3))
        elif shape == "cylinder":
            dims = (float(rng.uniform(0.01, 0.15)), float(rng.uniform(0.02, 0.5)))
        else:
            dims = (float(rng.uniform(0.01, 0.2)),)
        out.append((str(shape), pos, dims, float(rng.uniform(-np.pi, np.pi))))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_probe_distances_equal_a_compiled_world(seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.5, 1.5, 7)
    obstacles = random_obstacles(rng, 40)
    got = robot_obstacle_distances(q, obstacles)
    ref = compiled_distances(q, obstacles)
    assert np.allclose(got, ref, atol=1e-9, rtol=0.0)
    assert (ref < 0).any() and (ref > 0.05).any()      # touching and clear obstacles both tried
    # the probe keeps no state between calls: the same answer again, and for one obstacle alone
    assert np.array_equal(robot_obstacle_distances(q, obstacles), got)
    assert np.allclose(robot_obstacle_distances(q, obstacles[3:4]), ref[3:4], atol=1e-9, rtol=0.0)


def test_no_obstacles_no_distances():
    assert robot_obstacle_distances(np.zeros(7), []).shape == (0,)


def test_threads_each_get_the_right_distances():
    """Queries from several threads at once (the GUI's tabs) do not disturb each other."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(11)
    cases = [(rng.uniform(-1.5, 1.5, 7), random_obstacles(rng, 12)) for _ in range(4)]
    refs = [compiled_distances(q, ob) for q, ob in cases]

    def work(k):
        q, ob = cases[k % 4]
        return k % 4, [robot_obstacle_distances(q, ob) for _ in range(20)]

    with ThreadPoolExecutor(4) as pool:
        for k, outs in pool.map(work, range(8)):
            for out in outs:
                assert np.allclose(out, refs[k], atol=1e-9, rtol=0.0)
