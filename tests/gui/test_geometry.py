"""The viewer's geometry: meshes of primitives and exact envelopes, the robot's visual bodies, the
camera frustum and the kinematic replay (TCP, moving obstacles, true clearance)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from robonav.gui import geometry as geo
from robonav.world.scenarios import generate_scenario
from robonav.world.simulator import SimWorld


def mesh_volume(v: np.ndarray, f: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh (positive when the triangles face outwards)."""
    a, b, c = (v[f[:, k]].astype(float) for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def is_closed(f: np.ndarray) -> bool:
    """Every edge is shared by exactly two triangles, in opposite directions."""
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    directed = {tuple(e) for e in edges.tolist()}
    return len(directed) == len(edges) and all((b, a) in directed for a, b in directed)


@pytest.mark.parametrize("sigma", [0.0, 0.01, 0.04])
def test_box_envelope_is_the_minkowski_sum(sigma):
    a, b, c = 0.20, 0.12, 0.30
    v, f = geo.obstacle_mesh("box", (a, b, c), inflation_m=sigma)
    assert is_closed(f)
    exact = a * b * c + 2 * sigma * (a * b + b * c + c * a) + math.pi * sigma ** 2 * (a + b + c) + 4 / 3 * math.pi * sigma ** 3
    vol = mesh_volume(v, f)
    assert vol > 0                                   # outward-facing
    assert 0.97 * exact <= vol <= exact * (1 + 1e-6)  # inscribed in the true envelope, within 3 %
    # every vertex lies on the envelope: distance to the box = sigma (inside the box for sigma 0)
    half = np.array([a / 2, b / 2, c / 2])
    local = v.astype(float) - [0, 0, c / 2]
    d = np.linalg.norm(np.maximum(np.abs(local) - half, 0.0), axis=1)
    assert np.allclose(d, sigma, atol=1e-5)
    assert v[:, 2].min() == pytest.approx(-sigma, abs=1e-6)   # support point at the origin, z up


def test_cylinder_and_sphere_envelopes():
    r, h, s = 0.04, 0.10, 0.03
    v, f = geo.obstacle_mesh("cylinder", (r, h), inflation_m=s)
    assert is_closed(f) and mesh_volume(v, f) > 0
    rho = np.hypot(v[:, 0], v[:, 1]).astype(float)
    z = v[:, 2].astype(float)
    d = np.hypot(np.maximum(rho - r, 0.0), np.maximum(np.maximum(-z, z - h), 0.0))
    # hull vertices lie in the envelope and no deeper inside it than the sampling's chord error
    assert d.max() <= s + 1e-6 and d.min() >= 0.97 * s
    exact = math.pi * r * r * h + 2 * s * math.pi * r * r + 2 * math.pi * r * s * h + math.pi * s * s * h \
        + math.pi * math.pi * r * s * s + 4 / 3 * math.pi * s ** 3
    assert 0.95 * exact <= mesh_volume(v, f) <= exact
    v, f = geo.obstacle_mesh("sphere", (0.05,), inflation_m=0.02)
    centre = np.array([0, 0, 0.05])
    assert np.allclose(np.linalg.norm(v - centre, axis=1), 0.07, atol=1e-6)


def test_primitive_meshes_follow_mujoco_conventions():
    # capsule and cylinder along local z, centred; sizes as MuJoCo's (radius, half length)
    v, _ = geo.mujoco_geom_mesh(mujoco.mjtGeom.mjGEOM_CAPSULE, np.array([0.05, 0.2, 0]))
    assert v[:, 2].max() == pytest.approx(0.25, abs=1e-6) and np.hypot(v[:, 0], v[:, 1]).max() <= 0.05 + 1e-6
    v, _ = geo.mujoco_geom_mesh(mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([0.05, 0.2, 0]))
    assert v[:, 2].min() == pytest.approx(-0.2, abs=1e-6)
    v, _ = geo.mujoco_geom_mesh(mujoco.mjtGeom.mjGEOM_BOX, np.array([0.1, 0.2, 0.3]))
    assert np.allclose(v.max(axis=0), [0.1, 0.2, 0.3])


def test_robot_visuals_and_replay_match_kinematics(robot, kin):
    bodies = geo.robot_visuals(robot.model)
    names = [b.name for b in bodies]
    assert names[0] == "base_link" and "gripper" in names
    assert all(b.meshes for b in bodies if b.name != "end_effector_link")
    world = SimWorld(generate_scenario("S4", 0))
    rep = geo.Replay(world)
    rng = np.random.default_rng(0)
    qs = [robot.home] + [rng.uniform(robot.q_lower, robot.q_upper) for _ in range(5)]
    tcp = rep.tcp_positions(np.array(qs))
    for q, p in zip(qs, tcp):
        assert np.allclose(p, kin.fk(q)[0], atol=1e-9)
    # body poses are the world model's (the viewer draws each body's meshes at them)
    poses = rep.body_poses(robot.home)
    world.reset(robot.home)
    for name, (pos, quat) in poses.items():
        bid = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_BODY, name)
        assert np.allclose(pos, world.data.xpos[bid]) and np.allclose(quat, world.data.xquat[bid])


def test_true_clearance_matches_the_simulator(robot, kin):
    """Near contact, where clearance matters, the replay's exact distance (``mj_geomDistance``)
    agrees with the simulator's collision pass. (Farther out MuJoCo's margin-based box-box
    distances are approximate, which is why the viewer uses the exact one.)"""
    scene = generate_scenario("S4", 1)
    world = SimWorld(scene)
    rep = geo.Replay(world)
    rng = np.random.default_rng(3)
    compared = 0
    for _ in range(300):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        world.reset(q)
        sim = world.true_clearance()
        mine = rep.true_clearance(q, 0.0)
        if sim < 0.03:
            assert mine == pytest.approx(sim, abs=5e-4)
            compared += 1
    assert compared >= 20


def test_replay_moves_moving_obstacles():
    scene = generate_scenario("S5", 0)
    moving = scene.moving_objects
    assert moving
    world = SimWorld(scene)
    rep = geo.Replay(world)
    obj = moving[0]
    t = 0.5 * (obj.motion.start_s + obj.motion.stop_s)
    from robonav.robot.model import load_robot

    rep.body_poses(load_robot().home, t)
    mocap = world.object_mocap[obj.id]
    assert np.allclose(rep.data.mocap_pos[mocap], obj.position_at(t))
    assert not np.allclose(obj.position_at(t), obj.position)


def test_camera_frustum_looks_along_the_camera_axis():
    from robonav.sensing.camera import CAMERA_PITCH_RAD, CameraIntrinsics

    f = geo.camera_frustum()
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, f.wxyz)
    R = R.reshape(3, 3)
    forward = np.array([math.cos(CAMERA_PITCH_RAD), 0, -math.sin(CAMERA_PITCH_RAD)])
    assert np.allclose(R[:, 2], forward, atol=1e-9)      # optical z forward
    assert np.allclose(R[:, 0], [0, -1, 0], atol=1e-9)   # optical x = image right = -y base
    assert f.fov_rad == pytest.approx(math.radians(CameraIntrinsics().fovy_deg))
    assert f.aspect == pytest.approx(640 / 480)


def test_densify_and_subsample():
    path = np.array([np.zeros(7), np.full(7, 0.1), np.full(7, -0.1)])
    d = geo.densify_joint_path(path, 0.02)
    assert np.all(np.max(np.abs(np.diff(d, axis=0)), axis=1) <= 0.02 + 1e-12)
    assert np.allclose(d[0], path[0]) and np.allclose(d[-1], path[-1])
    idx = geo.subsample_indices(1000, 37)
    assert idx[0] == 0 and idx[-1] == 999 and len(idx) <= 37


def test_link_meshes_are_simplified_for_the_viewer_within_one_cell():
    """The viewer's robot link meshes: far fewer triangles, every kept vertex within one cell
    diagonal of the original mesh's vertices, the bounding box kept to one cell."""
    import mujoco
    from scipy.spatial import cKDTree

    from robonav.gui.geometry import VIEW_MESH_CELL_M, cluster_decimate
    from robonav.world.simulator import SimWorld

    m = SimWorld(None).model
    meshes = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_group[g] == 2]
    assert meshes
    before = after = 0
    for g in meshes:
        mid = m.geom_dataid[g]
        v = m.mesh_vert[m.mesh_vertadr[mid]:m.mesh_vertadr[mid] + m.mesh_vertnum[mid]].astype(float)
        f = m.mesh_face[m.mesh_faceadr[mid]:m.mesh_faceadr[mid] + m.mesh_facenum[mid]]
        dv, df = cluster_decimate(v, f)
        before, after = before + len(f), after + len(df)
        assert len(df) > 0 and df.max() < len(dv)
        assert cKDTree(v).query(dv)[0].max() <= VIEW_MESH_CELL_M * np.sqrt(3)
        assert np.all(np.abs(dv.min(0) - v.min(0)) <= VIEW_MESH_CELL_M)
        assert np.all(np.abs(dv.max(0) - v.max(0)) <= VIEW_MESH_CELL_M)
    assert after < 0.3 * before


# ------------------------------------------------------------------------ surface picking

def test_ray_hits_a_box_top_from_above_with_an_upward_normal():
    mesh = geo.object_world_mesh("box", (0.2, 0.1, 0.3), (0.5, 0.0, 0.0), yaw=0.4)
    hit = geo.pick_surface((0.5, 0.01, 1.0), (0.0, 0.0, -2.0), {"b": mesh})
    assert hit is not None and hit.target == "b"
    np.testing.assert_allclose(hit.point, (0.5, 0.01, 0.3), atol=1e-6)
    np.testing.assert_allclose(hit.normal, (0, 0, 1), atol=1e-6)
    assert hit.distance_m == pytest.approx(0.7, abs=1e-6)
    np.testing.assert_allclose(hit.goal(0.03), (0.5, 0.01, 0.33), atol=1e-6)


def test_ray_hits_a_box_side_with_the_side_normal_and_the_nearest_object_wins():
    near = geo.object_world_mesh("box", (0.2, 0.2, 0.2), (0.5, 0.0, 0.0))
    far = geo.object_world_mesh("box", (0.2, 0.2, 0.2), (0.9, 0.0, 0.0))
    hit = geo.pick_surface((0.0, 0.0, 0.1), (1.0, 0.0, 0.0), {"far": far, "near": near})
    assert hit.target == "near"
    np.testing.assert_allclose(hit.point, (0.4, 0.0, 0.1), atol=1e-6)
    np.testing.assert_allclose(hit.normal, (-1, 0, 0), atol=1e-6)


def test_ray_hits_sphere_and_cylinder_surfaces_within_chord_error():
    s = geo.object_world_mesh("sphere", (0.05,), (0.4, 0.2, 0.0))
    hit = geo.pick_surface((0.4, 0.2, 1.0), (0, 0, -1), {"s": s}, floor_z=None)
    assert hit.point[2] == pytest.approx(0.10, abs=1e-3) and hit.normal[2] > 0.99
    c = geo.object_world_mesh("cylinder", (0.04, 0.2), (0.4, -0.2, 0.0))
    hit = geo.pick_surface((0.0, -0.2, 0.1), (1, 0, 0), {"c": c})
    assert hit.point[0] == pytest.approx(0.36, abs=1e-3) and hit.normal[0] < -0.99
    # the goal stands off the surface: outside the object by the standoff
    assert geo.point_obstacle_distance(hit.goal(0.03), "cylinder", (0.04, 0.2), (0.4, -0.2, 0.0)) == pytest.approx(0.03, abs=1e-3)


def test_ray_falls_through_to_the_floor_or_meets_nothing():
    box = geo.object_world_mesh("box", (0.1, 0.1, 0.1), (0.5, 0.0, 0.0))
    hit = geo.pick_surface((0.2, 0.3, 0.5), (0.1, 0.1, -0.5), {"b": box})
    assert hit.target == "floor"
    np.testing.assert_allclose(hit.point, (0.3, 0.4, 0.0), atol=1e-9)
    np.testing.assert_allclose(hit.normal, (0, 0, 1))
    assert geo.pick_surface((0.2, 0.3, 0.5), (0.0, 0.0, 1.0), {"b": box}) is None        # up into the sky
    assert geo.pick_surface((0.5, 0.0, 0.5), (0.0, 0.0, -1.0), {}, floor_z=None) is None
    assert geo.pick_surface((0.5, 0.0, -0.5), (0.0, 0.0, -1.0), {}) is None               # below the floor
    with pytest.raises(ValueError):
        geo.pick_surface((0, 0, 1), (0, 0, 0), {"b": box})


def test_ray_from_inside_hits_the_far_wall_facing_the_viewer():
    box = geo.object_world_mesh("box", (0.2, 0.2, 0.2), (0.0, 0.0, 0.0))
    s, n = geo.ray_mesh((0, 0, 0.1), (1, 0, 0), box)
    assert s == pytest.approx(0.1) and n[0] == pytest.approx(-1.0)


@pytest.mark.parametrize("point, expected", [
    ((0.5, 0.0, 0.5), 0.2),          # above the top face
    ((0.5, 0.0, 0.15), -0.05),       # inside: the nearest face is a long side, 5 cm away
    ((0.8, 0.0, 0.1), 0.2),          # beside it
    ((0.7, 0.1, 0.4), math.hypot(0.1, 0.05, 0.1)),   # off a corner
])
def test_point_box_signed_distance(point, expected):
    assert geo.point_obstacle_distance(point, "box", (0.2, 0.1, 0.3), (0.5, 0.0, 0.0)) == pytest.approx(expected)


def test_point_distance_turns_with_the_box_yaw_and_covers_sphere_and_cylinder():
    # a 0.4 x 0.1 box turned 90 deg: its long side along y
    assert geo.point_obstacle_distance((0.0, 0.3, 0.05), "box", (0.4, 0.1, 0.1), (0, 0, 0), yaw=math.pi / 2) == pytest.approx(0.1)
    assert geo.point_obstacle_distance((0.0, 0.0, 0.3), "sphere", (0.1,), (0, 0, 0)) == pytest.approx(0.1)
    assert geo.point_obstacle_distance((0.0, 0.0, 0.1), "sphere", (0.1,), (0, 0, 0)) == pytest.approx(-0.1)
    assert geo.point_obstacle_distance((0.3, 0.0, 0.1), "cylinder", (0.1, 0.2), (0, 0, 0)) == pytest.approx(0.2)
    with pytest.raises(ValueError):
        geo.point_obstacle_distance((0, 0, 0), "cone", (1,), (0, 0, 0))


def test_mesh_objects_are_drawn_pickable_and_measured():
    """S6's everyday mesh objects: drawn from their placed visual mesh (support point at the bottom
    centre), and the goal check's distance is the mesh's own signed distance."""
    from robonav.gui.goalcheck import goal_clearance

    scene = generate_scenario("S6", 0)
    meshes = [o for o in scene.objects if o.shape == "mesh"]
    assert meshes
    for obj in meshes:
        drawn = geo.scene_object_shape(obj)
        v, f = drawn.world_mesh
        assert f.shape[1] == 3 and f.max() < len(v)
        assert v[:, 2].min() == pytest.approx(obj.position[2], abs=1e-5)               # support point convention
        assert np.allclose((v[:, :2].min(axis=0) + v[:, :2].max(axis=0)) / 2, obj.position[:2], atol=1e-5)
        top = v[np.argmax(v[:, 2])]
        above = geo.scene_object_distance(top + [0.0, 0.0, 0.05], obj)
        assert 0.0 < above <= 0.05 + 1e-6
        if obj.label in ("stacked books", "bottle"):       # solids: their vertex centroid is inside
            assert geo.scene_object_distance(v.mean(axis=0), obj) < -0.005
    d, nearest = goal_clearance(scene, meshes[0].position + np.array([0.0, 0.0, meshes[0].position[2] + 2.0]))
    assert d is not None and d > 1.0 and nearest is not None


def test_point_mesh_distance_matches_the_exact_box():
    v, f = geo.obstacle_mesh("box", (0.2, 0.1, 0.3))
    for pt in ([0.0, 0.0, 0.5], [0.3, 0.2, 0.1], [0.05, 0.0, 0.1], [0.0, 0.0, 0.15], [-0.4, 0.0, -0.2]):
        exact = geo.point_obstacle_distance(pt, "box", (0.2, 0.1, 0.3), (0.0, 0.0, 0.0))
        assert geo.point_mesh_distance(pt, (v, f)) == pytest.approx(exact, abs=1e-6)
