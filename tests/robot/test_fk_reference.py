"""FK of the MJCF's tcp site matches the reference URDF chain (+0.12 m along the flange z axis)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial.transform import Rotation


def reference_chain(urdf_path):
    """(origin 4x4, is_revolute) per URDF joint, in chain order, read independently of the model."""
    root = ET.parse(urdf_path).getroot()
    chain = []
    for j in root.findall("joint"):
        o = j.find("origin")
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in o.get("rpy").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in o.get("xyz").split()]
        chain.append((T, j.get("type") in ("revolute", "continuous")))
    return chain


def reference_tcp(chain, q):
    T = np.eye(4)
    k = 0
    for origin, revolute in chain:
        T = T @ origin
        if revolute:
            Rz = np.eye(4)
            c, s = np.cos(q[k]), np.sin(q[k])
            Rz[:2, :2] = [[c, -s], [s, c]]
            T = T @ Rz
            k += 1
    tcp = T @ np.array([0, 0, 0.12, 1.0])
    return tcp[:3], T[:3, :3]


def test_tcp_matches_reference_chain(shared_dir, kin, robot):
    chain = reference_chain(shared_dir / "reference" / "kinova_gen3_7dof.urdf")
    rng = np.random.default_rng(1234)
    for _ in range(60):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        pos, quat = kin.fk(q)
        ref_pos, ref_R = reference_tcp(chain, q)
        assert np.linalg.norm(pos - ref_pos) < 1e-3
        R = Rotation.from_quat([quat[1], quat[2], quat[3], quat[0]]).as_matrix()
        assert np.degrees(np.arccos(np.clip((np.trace(R.T @ ref_R) - 1) / 2, -1, 1))) < 0.1


def test_zero_configuration_points_straight_up(kin):
    pos, _ = kin.fk(np.zeros(7))
    # reference: flange at about (0, -0.025, 1.187) m; tcp 0.12 m further up
    assert np.allclose(pos, [0.0, -0.0249, 1.187 + 0.12], atol=2e-3)
