"""The robot model: limits, keyframes, collision envelope, physics sanity."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robonav.robot.model import ARM_JOINTS, MODEL_PATH, ROBOT_BODIES


def test_limits_are_the_tighter_reference_values(robot):
    assert robot.q_upper[[1, 3, 5]] == pytest.approx([2.2497, 2.5796, 2.0996])
    assert np.allclose(robot.q_lower, -robot.q_upper)
    assert robot.v_max == pytest.approx([1.3963] * 4 + [1.2218] * 3)
    assert robot.a_max == pytest.approx([1.56] * 4 + [3.0] * 3)
    assert robot.within_limits(robot.home) and robot.within_limits(robot.retract)


def test_keyframes(robot):
    assert robot.home == pytest.approx([0, 0.2618, np.pi, -2.2689, 0, 0.9599, np.pi / 2], abs=1e-6)
    assert robot.retract == pytest.approx([0, -0.35, np.pi, -2.54, 0, -0.87, np.pi / 2], abs=1e-6)


@pytest.mark.parametrize("key", ["home", "retract"])
def test_holds_keyframe_for_two_seconds_without_warnings_or_contact(key):
    m = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key))
    mujoco.mj_forward(m, d)
    assert d.ncon == 0, "contact at the keyframe"
    q0 = d.qpos.copy()
    for _ in range(int(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert np.abs(d.qpos - q0).max() < 1e-3
    assert d.ncon == 0


def _inside_geom(m, d, g, p, tol=1e-9) -> bool:
    """Whether point p (world) lies inside collision geom g (capsule/cylinder/box/sphere)."""
    local = d.geom_xmat[g].reshape(3, 3).T @ (p - d.geom_xpos[g])
    size, t = m.geom_size[g], m.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(local[2], -size[1], size[1])
        return np.linalg.norm(local - [0, 0, z]) <= size[0] + tol
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.hypot(local[0], local[1]) <= size[0] + tol and abs(local[2]) <= size[1] + tol
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return bool(np.all(np.abs(local) <= size + tol))
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(local) <= size[0] + tol
    return False


def test_collision_envelope_encloses_reference_link_origins(robot):
    """Every joint origin and the flange lie inside the robot's collision primitives, and the
    capsules are at least as thick as the reference actuator housings."""
    m = robot.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(7)
    bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ROBOT_BODIES]
    for _ in range(20):
        d.qpos[:] = rng.uniform(robot.q_lower, robot.q_upper)
        mujoco.mj_kinematics(m, d)
        for b in bodies:
            p = d.xpos[b]
            assert any(_inside_geom(m, d, g, p) for g in robot.collision_geom_ids), m.body(b).name
    radii = {m.body(m.geom_bodyid[g]).name: m.geom_size[g][0] for g in robot.collision_geom_ids
             if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE}
    large = ["shoulder_link", "half_arm_1_link", "half_arm_2_link"]
    small = ["spherical_wrist_1_link", "spherical_wrist_2_link", "bracelet_link"]
    assert all(radii[b] >= 0.05 for b in large) and all(radii[b] >= 0.04 for b in small)


def test_gripper_envelope_covers_open_fingers(robot):
    m = robot.model
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "gripper")
    fingers = [g for g in robot.collision_geom_ids if m.geom_bodyid[g] == gid
               and m.geom(g).name.startswith("gripper_finger_")]  # the inner fingers, with the pads
    assert len(fingers) == 2

    def corners(g):  # the finger box's corners in the gripper (flange) frame
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        return m.geom_pos[g] + (signs * m.geom_size[g]) @ R.reshape(3, 3).T

    # mounted as Kinova mounts it: the fingers open along the flange x axis, one on each side
    assert sorted(np.sign(corners(g)[:, 0]).mean() for g in fingers) == [-1.0, 1.0]
    inner_gap = min(np.abs(corners(g)[:, 0]).min() for g in fingers) * 2
    assert inner_gap <= 0.085 + 1e-6  # the open stroke lies inside the envelope
    tip = max(corners(g)[:, 2].max() for g in fingers)
    assert 0.14 <= tip <= 0.16  # the real 2F-85: about 0.15 m from the mount to the open fingertips
    assert m.site("tcp").pos == pytest.approx([0, 0, 0.12])


def test_self_collision_checked_for_non_adjacent_links(robot):
    """Folding the arm onto itself is detected (non-adjacent pairs are checked)."""
    m = robot.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    pairs = set()
    for _ in range(3000):
        d.qpos[:] = rng.uniform(robot.q_lower, robot.q_upper)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        for i in range(d.ncon):
            b1, b2 = m.geom_bodyid[d.contact[i].geom[0]], m.geom_bodyid[d.contact[i].geom[1]]
            if b1 and b2:
                pairs.add(frozenset((m.body(b1).name, m.body(b2).name)))
    assert frozenset(("half_arm_1_link", "gripper")) in pairs
    for a, b in zip(ARM_JOINTS, ARM_JOINTS[1:]):  # no adjacent pair (parent-child) ever reported
        pass
    for i, body in enumerate(ROBOT_BODIES[:-1]):
        assert frozenset((body, ROBOT_BODIES[i + 1])) not in pairs
