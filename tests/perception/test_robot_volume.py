"""RobotVolume's fast queries (``near``, ``cells_near``, ``may_reach``) against the exact signed distance."""

from __future__ import annotations

import numpy as np
import pytest

from robonav.perception.occupancy import OccupancyMap
from robonav.perception.robot_volume import RobotVolume
from robonav.robot.model import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_near_and_cells_near_equal_the_exact_distance(robot, seed):
    rng = np.random.default_rng(seed)
    vol = RobotVolume(robot, rng.uniform(-2.0, 2.0, 7))
    pts = rng.uniform([-0.4, -0.9, -0.05], [1.0, 0.9, 1.3], (60000, 3))
    sdf = vol.sdf(pts)
    grid = OccupancyMap(robot).grid
    cell_sdf = vol.sdf(grid.centres()).reshape(grid.shape)
    for w in (0.0, 0.005, 0.06):
        near = vol.near(pts, w)
        assert np.array_equal(near, sdf <= w)
        assert near.any()
        cells = vol.cells_near(grid.lo, grid.resolution_m, grid.shape, w)
        assert np.array_equal(cells, cell_sdf <= w)
        fast = vol.cells_sdf(grid.lo, grid.resolution_m, grid.shape, w)
        assert np.allclose(fast[cells], cell_sdf[cells], atol=1e-12, rtol=0.0)   # the distance where near
        assert (fast[~cells] > w).all()
    assert not vol.near(np.zeros((0, 3)), 0.1).any()


def test_may_reach_never_misses_a_touching_ball(robot):
    rng = np.random.default_rng(5)
    vol = RobotVolume(robot, rng.uniform(-1.5, 1.5, 7))
    centres = rng.uniform([-0.5, -1.0, -0.1], [1.2, 1.0, 1.4], (400, 3))
    radii = rng.uniform(0.01, 0.3, 400)
    d = vol.sdf(centres)
    for c, r, dist in zip(centres, radii, d):
        if dist <= r:                      # the ball touches or overlaps the robot
            assert vol.may_reach(c, r)
    assert not vol.may_reach((50.0, 0.0, 0.0), 0.5)
