"""The simulated world: physics sanity, moving obstacles, exact clearance, camera geometry."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from robonav.sensing.camera import CameraIntrinsics, T_base_optical, backproject
from robonav.sensing.render import CameraRenderer
from robonav.world.scenarios import generate_scenario
from robonav.world.scene import parse_scene
from robonav.world.simulator import SimWorld

BOX_SCENE = {
    "format": "robonav-scene/1", "name": "one_box",
    "objects": [{"id": "b", "label": "box", "shape": "box", "position": [0.55, 0.25, 0.0], "size": [0.12, 0.10, 0.20], "yaw": 0.4}],
}


def test_world_holds_home_and_moves_obstacles_on_the_execution_clock(robot):
    scene = generate_scenario("S5", 0)
    world = SimWorld(scene)
    world.reset(robot.home)
    for _ in range(1000):  # 2 s
        world.step(robot.home, np.zeros(7))
    assert all(w.number == 0 for w in world.data.warning)
    assert np.abs(world.q - robot.home).max() < 1e-3
    for obj in scene.moving_objects:
        assert world.object_position(obj.id) == pytest.approx(obj.position_at(world.t_exec), abs=1e-9)


def test_true_clearance_equals_mujoco_signed_distance(robot):
    world = SimWorld(parse_scene(json.dumps(BOX_SCENE)))
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(200):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        world.data.qpos[world.qadr] = q
        mujoco.mj_forward(world.model, world.data)
        gid = world.object_geom["b"]
        fromto = np.zeros(6)
        d = min(mujoco.mj_geomDistance(world.model, world.data, g, gid, 0.1, fromto) for g in world.robot_geoms)
        if d < 0.1:
            assert world.true_clearance() == pytest.approx(d, abs=1e-4)
            checked += 1
    assert checked > 5


def test_true_clearance_sees_the_turned_gripper_boxes(robot, kin):
    """A box 2 cm from an inner finger's fitted (turned) box: MuJoCo's box-box collider reports no
    margin contact for that pair, the true clearance still measures it (it once read 5.2 cm)."""
    box = {"id": "o3", "label": "box", "shape": "box", "position": [0.5658, 0.0589, 0.0],
           "size": [0.199, 0.159, 0.127], "yaw": 0.0}
    world = SimWorld(parse_scene(json.dumps({**BOX_SCENE, "objects": [box]})))
    q = kin.ik(np.array([0.532, 0.196, 0.179]), start=robot.home, n_seeds=8, max_solutions=1,
               rng=np.random.default_rng(0)).solutions[0]
    world.data.qpos[world.qadr] = q
    mujoco.mj_forward(world.model, world.data)
    d = {world.model.geom(g).name: mujoco.mj_geomDistance(world.model, world.data, g, world.object_geom["o3"], 0.1,
                                                          np.zeros(6)) for g in world.robot_geoms}
    nearest = min(d, key=d.get)
    assert nearest.startswith("gripper_finger_") and d[nearest] < 0.03
    assert world.true_clearance() == pytest.approx(d[nearest], abs=1e-6)


def test_camera_pose_and_depth_recover_box_geometry():
    world = SimWorld(parse_scene(json.dumps(BOX_SCENE)))
    world.reset(np.array([0, -0.35, np.pi, -2.54, 0, -0.87, np.pi / 2]))  # retract: out of the way
    frame = CameraRenderer(world.model).render(world.data)
    assert np.allclose(frame.T_base_cam, T_base_optical(), atol=1e-6)
    assert frame.intrinsics == CameraIntrinsics()
    mask = frame.segmentation == world.object_geom["b"]
    pts = backproject(frame.depth_m, frame.intrinsics, frame.T_base_cam, mask)
    assert len(pts) > 500
    # every back-projected point lies on the box (in its yawed frame)
    c, s = np.cos(0.4), np.sin(0.4)
    local = (pts[:, :2] - [0.55, 0.25]) @ np.array([[c, -s], [s, c]])
    assert np.all(np.abs(local[:, 0]) <= 0.06 + 2e-3) and np.all(np.abs(local[:, 1]) <= 0.05 + 2e-3)
    assert pts[:, 2].min() >= -2e-3 and pts[:, 2].max() <= 0.20 + 2e-3
    floor = backproject(frame.depth_m, frame.intrinsics, frame.T_base_cam, frame.segmentation == world.floor_geom)
    assert np.abs(floor[:, 2]).max() < 2e-3
