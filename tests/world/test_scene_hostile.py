"""Hostile and careless scene files (issue 15, item 1-2): each is refused naming the problem, by
``load_scene`` and by every command that takes ``--scene`` (exit 2, one line, nothing run), or,
when it is usable (a huge yaw, a byte-order mark, an unnormalised quaternion), normalised and
run to a normal result without contact."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from hostile_inputs import HOSTILE_SCENES, LIM, SAFE_SCENES, assert_refused, cli, scene_bytes

from robonav.world.scene import SceneError, load_scene, parse_scene
from robonav.world.simulator import build_world_xml


def write(tmp_path: Path, name: str, data: bytes) -> Path:
    f = tmp_path / ("".join(c if c.isalnum() else "_" for c in name) + ".json")
    f.write_bytes(data)
    return f


@pytest.mark.parametrize("name", sorted(HOSTILE_SCENES))
def test_hostile_scene_is_refused_naming_the_problem(tmp_path, name):
    data, words = HOSTILE_SCENES[name]
    f = write(tmp_path, name, data)
    t0 = time.process_time()
    with pytest.raises(SceneError) as e:
        load_scene(f)
    msg = str(e.value)
    assert all(w in msg for w in words), msg
    assert str(f) in msg and all(ch.isprintable() for ch in msg), repr(msg)
    assert time.process_time() - t0 < 5.0   # refused before the whole file is worked through (the 2,500 objects too)


@pytest.mark.parametrize("name", ["NUL in an object id", "not UTF-8", "100,000-deep nesting", "duplicate key",
                                  "entirely below the floor", "2,500 objects", "1e6 m/s obstacle"])
@pytest.mark.parametrize("command", ["scene-check", "run", "perceive", "gui"])
def test_every_command_refuses_a_hostile_scene_with_exit_2(tmp_path, name, command):
    data, words = HOSTILE_SCENES[name]
    f = write(tmp_path, name, data)
    out = tmp_path / "out"
    args = {"scene-check": [f], "run": ["--scene", f, "--out", out], "perceive": ["--scene", f, "--out", out],
            "gui": ["--scene", f, "--port", "0"]}[command]
    code, stdout, stderr = cli(command, *args)
    assert_refused(code, stdout, stderr, *words)
    assert not (out / "result.json").exists() and not (out / "scene_report.json").exists()


def test_scene_check_prints_file_text_as_text_not_markup(tmp_path):
    """rich markup in a label is shown as it is (it used to be interpreted; "[/]" raised MarkupError)."""
    f = write(tmp_path, "markup", scene_bytes(lambda d: d["objects"][0].update(label="[/]x[b]y")))
    code, out, err = cli("scene-check", f)
    assert code == 0, err
    assert "[/]x[b]y" in out and "\x1b" not in out


def test_a_scene_at_the_object_cap_builds_a_world(tmp_path):
    """The cap is far below what breaks MuJoCo (its broad phase ran out of arena at ~2,000 objects)."""
    n = LIM.max_objects
    ring = [(1.0 + 0.25 * (i // 32), 2 * math.pi * (i % 32) / 32) for i in range(n)]   # outside the workspace
    objs = [{"id": f"o{i}", "shape": "box", "position": [r * math.cos(a), r * math.sin(a), 0.0],
             "size": [0.05, 0.05, 0.1]} for i, (r, a) in enumerate(ring)]
    scene = parse_scene(scene_bytes(lambda d: d.update(objects=objs)).decode())
    import mujoco

    model = mujoco.MjModel.from_xml_string(build_world_xml(scene))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert model.nbody >= n
    with pytest.raises(SceneError, match="max_objects"):
        parse_scene(scene_bytes(lambda d: d.update(objects=objs + [dict(objs[0], id="extra")])).decode())


def test_careless_but_usable_inputs_are_normalised():
    s = parse_scene(SAFE_SCENES["yaw 1e308"].decode())
    yaw = s.objects[0].yaw
    assert -math.pi <= yaw <= math.pi and yaw == pytest.approx(math.remainder(1e308, 2 * math.pi))
    assert parse_scene(s.to_json()) == s                       # normalising is idempotent
    assert parse_scene(SAFE_SCENES["escapes in a label"].decode()).objects[1].label == "cup"
    q = parse_scene(SAFE_SCENES["unnormalised quaternion"].decode()).goals[0].quat_wxyz
    assert np.linalg.norm(q) == pytest.approx(1.0) and q[1] == pytest.approx(math.cos(math.radians(10)), abs=1e-4)


def test_a_huge_yaw_with_a_byte_order_mark_runs_without_contact(tmp_path):
    """``yaw: 1e308`` used to pass validation and end the run in a traceback (the motion picture)."""
    data = b"\xef\xbb\xbf" + SAFE_SCENES["yaw 1e308"]
    f = write(tmp_path, "yaw", data)
    out = tmp_path / "run"
    code, stdout, stderr = cli("run", "--scene", f, "--out", out, "--quiet")
    assert code in (0, 1) and "Traceback" not in stderr, stderr
    rec = json.loads((out / "result.json").read_text())
    assert rec["collided"] is False and (out / "motion.png").stat().st_size > 0
    assert code == (0 if rec["success"] else 1)
