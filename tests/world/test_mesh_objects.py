"""Mesh objects in scenes (issue 12, item 2) and the S6 everyday-objects family (item 3).

Bad mesh files are refused naming the field (``objects[2].file``) by ``load_scene`` and by the
CLI (exit 2, nothing run); a mesh scene is simulated with the truth on its convex pieces (a
configuration inside the mesh is a contact, one beside it is not); the shipped convex pieces
cover every S6 mesh, so nothing runs CoACD at test or bench time.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hostile_inputs import BASE, assert_refused, cli

from robonav.robot.kinematics import Kinematics
from robonav.world import convex
from robonav.world.everyday import KINDS, VARIANTS, all_refs
from robonav.world.mesh_file import load_mesh, resolve_mesh_path
from robonav.world.scenarios import generate_scenario, scenario_names
from robonav.world.scene import MeshObject, SceneError, load_scene
from robonav.world.simulator import PIECE_GROUP, SimWorld

CUBE_OBJ = """v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8
"""


def write_scene(tmp_path: Path, mesh_obj: dict, mesh_text: str | bytes | None = CUBE_OBJ, name="m.obj") -> Path:
    if mesh_text is not None:
        (tmp_path / name).write_bytes(mesh_text.encode() if isinstance(mesh_text, str) else mesh_text)
    d = copy.deepcopy(BASE)
    d["objects"].append({"id": "m1", "label": "thing", "shape": "mesh", "position": [0.5, 0.3, 0.0], **mesh_obj})
    f = tmp_path / "scene.json"
    f.write_text(json.dumps(d))
    return f


def test_a_mesh_scene_loads_relative_to_its_file_and_places_the_bottom_centre(tmp_path):
    f = write_scene(tmp_path, {"file": "m.obj", "scale": [0.1, 0.2, 0.05], "yaw": 0.0})
    obj = load_scene(f).objects[2]
    assert isinstance(obj, MeshObject) and Path(obj.file) == (tmp_path / "m.obj").resolve()
    assert obj.height == pytest.approx(0.05)
    v = obj.placement.local_vertices
    assert v.min(axis=0) == pytest.approx([-0.05, -0.1, 0.0]) and v.max(axis=0) == pytest.approx([0.05, 0.1, 0.05])
    # a scene written back out (absolute file) loads again from anywhere
    again = load_scene(tmp_path / "scene.json")
    assert again.objects[2].placement.local_vertices == pytest.approx(v)


BAD_MESHES = {
    "missing file": ({"file": "nowhere.obj"}, None, ("objects[2].file", "cannot read mesh file")),
    "empty file": ({"file": "m.obj"}, "", ("objects[2].file", "empty")),
    "no triangles": ({"file": "m.obj"}, "v 0 0 0\nv 1 0 0\nv 0 1 0\n", ("objects[2].file",)),
    "open mesh": ({"file": "m.obj"}, CUBE_OBJ.rsplit("f ", 2)[0], ("objects[2].file", "not closed")),
    "garbage": ({"file": "m.stl"}, b"\x00\x01solid nonsense" * 7, ("objects[2].file",)),
    "wrong ending": ({"file": "m.txt"}, CUBE_OBJ, ("objects[2].file", "not a mesh file name")),
    "absurd size": ({"file": "m.obj", "scale": 50.0}, CUBE_OBJ, ("objects[2]", "SceneLimits.max_extent_m")),
    "absurdly thin": ({"file": "m.obj", "scale": [0.1, 0.1, 1e-5]}, CUBE_OBJ, ("objects[2]", "min_mesh_extent_m")),
    "zero scale": ({"file": "m.obj", "scale": 0.0}, CUBE_OBJ, ("objects[2].scale",)),
    "yaw and quaternion": ({"file": "m.obj", "yaw": 0.1, "quat_wxyz": [1, 0, 0, 0]}, CUBE_OBJ,
                           ("objects[2]", "not both")),
    "escape from the package": ({"file": "robonav:../../../etc/passwd.obj"}, None, ("objects[2].file", "inside")),
}


@pytest.mark.parametrize("name", sorted(BAD_MESHES))
def test_a_bad_mesh_is_refused_naming_the_field(tmp_path, name):
    obj, text, words = BAD_MESHES[name]
    f = write_scene(tmp_path, obj, text, name=obj["file"] if text is not None else "unused.obj")
    with pytest.raises(SceneError) as e:
        load_scene(f)
    assert all(w in str(e.value) for w in words), str(e.value)


@pytest.mark.parametrize("name", ["missing file", "open mesh", "absurd size"])
def test_the_cli_refuses_a_bad_mesh_with_exit_2(tmp_path, name):
    obj, text, words = BAD_MESHES[name]
    f = write_scene(tmp_path, obj, text)
    out = tmp_path / "out"
    code, stdout, stderr = cli("scene-check", f)
    assert_refused(code, stdout, stderr, *words)
    code, stdout, stderr = cli("run", "--scene", f, "--out", out)
    assert_refused(code, stdout, stderr, *words)
    assert not (out / "result.json").exists()


def test_stl_and_ply_load_like_obj(tmp_path):
    import trimesh

    cube = trimesh.creation.box((0.1, 0.2, 0.3))
    for ext in ("stl", "ply"):
        p = tmp_path / f"c.{ext}"
        cube.export(p)
        m = load_mesh(p)
        assert m.extents == pytest.approx([0.1, 0.2, 0.3])


def _mesh_scene(tmp_path):
    return load_scene(write_scene(tmp_path, {"file": str(resolve_mesh_path("robonav:meshes/mug_0.obj")),
                                             "scale": 1.0, "yaw": 0.7}))


def test_the_simulator_renders_the_mesh_and_collides_its_convex_pieces(tmp_path, robot):
    scene = _mesh_scene(tmp_path)
    world = SimWorld(scene)
    m = world.model
    vis = world.object_geom["m1"]
    pieces = world.object_collision_geoms["m1"]
    assert m.geom_contype[vis] == 0 and m.geom_group[vis] == 0 and len(pieces) > 1
    assert all(m.geom_group[g] == PIECE_GROUP and m.geom_contype[g] for g in pieces)
    world.reset(robot.home)
    # every piece lies within the mesh's bounding box (same frame, same placement)
    obj = scene.objects[2]
    lo = np.asarray(obj.position) + obj.placement.local_vertices.min(axis=0)
    hi = np.asarray(obj.position) + obj.placement.local_vertices.max(axis=0)
    for g in pieces:
        a, n = m.mesh_vertadr[m.geom_dataid[g]], m.mesh_vertnum[m.geom_dataid[g]]
        v = m.mesh_vert[a:a + n] @ world.data.geom_xmat[g].reshape(3, 3).T + world.data.geom_xpos[g]
        assert np.all(v >= lo - 1e-4) and np.all(v <= hi + 1e-4)


def test_truth_on_the_pieces_a_touching_arm_is_a_contact_a_nearby_one_is_not(tmp_path, robot):
    scene = _mesh_scene(tmp_path)
    world = SimWorld(scene)
    kin = Kinematics(robot)
    obj = scene.objects[2]
    top = np.asarray(obj.position) + [0.0, 0.0, obj.height]
    results = {}
    for name, dz in (("inside", -0.03), ("above", 0.12)):
        res = kin.ik(top + [0, 0, dz], start=robot.home, n_seeds=8, max_solutions=1, rng=np.random.default_rng(0))
        assert res.solutions, name
        world.data.qpos[world.qadr] = res.solutions[0]
        mujoco.mj_forward(world.model, world.data)
        results[name] = world.true_clearance()
    assert results["inside"] < 0.0
    assert results["above"] > 0.0


def test_shipped_pieces_cover_the_s6_set_so_nothing_runs_coacd():
    refs = all_refs()
    assert len(refs) == len(KINDS) * VARIANTS
    for ref in refs:
        mesh = load_mesh(resolve_mesh_path(ref))
        pieces, where = convex.cached_pieces(mesh)
        assert where == "shipped", f"{ref}: its convex pieces are not shipped (run scripts/gen_s6_meshes.py)"
        assert pieces and all(p.shape[1] == 3 and len(p) >= 4 for p in pieces)


def test_s6_is_registered_dense_and_reproducible():
    assert "S6" in scenario_names()
    a, b = generate_scenario("S6", 3), generate_scenario("S6", 3)
    assert a.to_json() == b.to_json()
    inside = [o for o in a.objects if np.hypot(*o.position[:2]) < 0.8]
    assert len(inside) >= 8 and all(isinstance(o, MeshObject) for o in a.objects)
    assert len(a.goals) == 30
    labels = {o.label for s in range(4) for o in generate_scenario("S6", s).objects}
    assert len(labels) >= 6
