"""Goal configurations: the clearance ascent (step 4 of ``robonav.planning.goals``) keeps the TCP
at the goal, keeps the grasp a turn of the default one about the vertical, and leaves a shallow
violation by the arm's free motions (the elbow's swivel, the grasp's turn)."""

from __future__ import annotations

import mujoco
import numpy as np
from planning_helpers import kinematics, robot

from robonav.planning.goals import refine_goal_config
from robonav.planning.margins import SafetyMargins
from robonav.planning.scene import build_planning_scene
from robonav.robot.kinematics import DEFAULT_TOOL_QUAT_WXYZ, IK_POSITION_TOL_M
from robonav.world.primitives import Primitive


def _sphere(centre, radius: float) -> Primitive:
    c = np.asarray(centre, dtype=float)
    return Primitive(id="ball", label="ball", shape="sphere", position=np.array([c[0], c[1], c[2] - radius]),
                     dims=(float(radius),), zone="inside")


def test_the_clearance_ascent_swivels_the_elbow_out_of_a_shallow_violation_keeping_the_tcp_and_the_grasp():
    kin, r = kinematics(), robot()
    goal = np.array([0.5, 0.1, 0.15])
    q0 = kin.ik(goal, start=r.home, n_seeds=4, max_solutions=1, rng=np.random.default_rng(0)).solutions[0]
    kin.fk(q0)
    m, d = kin.model, kin.data
    xpos = lambda name: d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)].copy()   # noqa: E731
    shoulder, elbow, wrist = xpos("shoulder_link"), xpos("forearm_link"), xpos("spherical_wrist_2_link")
    axis = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    out = elbow - shoulder - axis * float((elbow - shoulder) @ axis)
    centre = elbow + 0.15 * out / np.linalg.norm(out)          # a ball beside the elbow, outward
    margins = SafetyMargins().with_d_safe(0.02)
    probe = build_planning_scene([_sphere(centre, 0.05)], r, margins)
    gap = probe.distances(q0)["ball"]
    radius = 0.05 + gap - (margins.base_m - 0.005)             # the arm 5 mm inside its inflation
    scene = build_planning_scene([_sphere(centre, radius)], r, margins)
    [(what, slack)] = scene.violations(q0)
    assert what == "ball" and abs(slack + 0.005) < 0.002, (what, slack)

    q = refine_goal_config(kin, scene, q0, goal)
    assert q is not None
    assert scene.is_valid(q) and not scene.violations(q)
    pos, quat = kin.fk(q)
    assert np.linalg.norm(pos - goal) < IK_POSITION_TOL_M
    # the grasp is the default one turned about the vertical: the tool axis keeps its tilt
    R, R0 = np.zeros(9), np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    mujoco.mju_quat2Mat(R0, DEFAULT_TOOL_QUAT_WXYZ)
    assert abs(R.reshape(3, 3)[2, 2] - R0.reshape(3, 3)[2, 2]) < 5e-3
    M = R.reshape(3, 3) @ R0.reshape(3, 3).T
    assert abs(M[2, 2] - 1.0) < 1e-4          # a rotation about z alone
    assert np.max(np.abs(q - q0)) > 0.01
