"""The robot's collision model encloses Kinova's and Robotiq's real link meshes.

Every vertex of the visual meshes (posed by MuJoCo's own FK) lies inside the collision primitives
or at most 2 mm outside them, at 120 random configurations within the joint limits, for the model
with and without the bracelet's vision module; shrinking any primitive by 5 mm breaks that.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import shutil
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from robonav.perception.robot_volume import RobotVolume
from robonav.robot.model import (MESH_DIR, MODEL_PATH, NO_VISION_MODEL_PATH, ROBOT_BODIES, VISUAL_GROUP,
                                 load_robot, robot_xml_root)

TOLERANCE_M = 0.002
N_CONFIGS = 120
SHRINK_M = 0.005


@pytest.fixture(scope="module", autouse=True)
def meshes_present():
    if not any(MESH_DIR.glob("*.stl")):
        message = f"robot meshes missing in {MESH_DIR}: run `make meshes`"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message)
        pytest.skip(message)


def mesh_geoms(model: mujoco.MjModel) -> list[int]:
    bodies = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in ROBOT_BODIES}
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies
            and model.geom_group[g] == VISUAL_GROUP and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]


def posed_vertices(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """World coordinates (N, 3) [m] of every robot mesh vertex at ``q``, by MuJoCo's FK."""
    data = mujoco.MjData(model)
    data.qpos[:7] = q
    mujoco.mj_kinematics(model, data)
    out = []
    for g in mesh_geoms(model):
        mid = model.geom_dataid[g]
        verts = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
        out.append(data.geom_xpos[g] + verts.astype(float) @ data.geom_xmat[g].reshape(3, 3).T)
    return np.concatenate(out)


def worst_outside(robot, qs) -> float:
    """Largest distance [m] of a mesh vertex outside the robot's collision model over ``qs``."""
    return max(float(RobotVolume(robot, q).sdf(posed_vertices(robot.model, q)).max()) for q in qs)


@pytest.mark.parametrize("path", [MODEL_PATH, NO_VISION_MODEL_PATH], ids=["vision", "no_vision"])
def test_no_mesh_vertex_more_than_2mm_outside_the_collision_model(path):
    robot = load_robot(path)
    assert len(mesh_geoms(robot.model)) >= 8 + 9  # 8 links + 9 gripper parts: the real meshes are in
    rng = np.random.default_rng(12)
    qs = rng.uniform(robot.q_lower, robot.q_upper, size=(N_CONFIGS, 7))
    assert worst_outside(robot, qs) <= TOLERANCE_M


def test_shrinking_any_primitive_breaks_the_enclosure():
    robot = load_robot()
    q = [robot.home]
    assert worst_outside(robot, q) <= TOLERANCE_M
    for g in robot.collision_geom_ids:
        model = copy.copy(robot.model)
        t = model.geom_type[g]
        dims = 3 if t == mujoco.mjtGeom.mjGEOM_BOX else 1  # box: half extents; capsule, cylinder: radius
        model.geom_size[g][:dims] -= SHRINK_M
        shrunk = dataclasses.replace(robot, model=model)
        assert worst_outside(shrunk, q) > TOLERANCE_M, model.geom(g).name


def test_missing_meshes_name_make_meshes(tmp_path):
    shutil.copy(MODEL_PATH, tmp_path / MODEL_PATH.name)
    with pytest.raises(FileNotFoundError, match="make meshes"):
        robot_xml_root(tmp_path / MODEL_PATH.name)
    # the collision-only model needs no mesh files (planning uses it)
    root = robot_xml_root(tmp_path / MODEL_PATH.name, meshes=False)
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    full = load_robot().model
    assert model.nmesh == 0 and model.ngeom == full.ngeom - len(mesh_geoms(full))
