"""Scene files: valid ones round-trip; every kind of bad input exits 2 naming the field."""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import pytest

from robonav.world.scene import SceneError, parse_scene

VALID = {
    "format": "robonav-scene/1", "name": "t", "start": "home", "goals": [[0.36, 0.64, 0.10]],
    "objects": [
        {"id": "o1", "label": "box", "shape": "box", "position": [0.45, 0.1, 0.0], "size": [0.2, 0.15, 0.3], "yaw": 0.3},
        {"id": "o2", "label": "cup", "shape": "cylinder", "position": [0.32, -0.15, 0.0], "radius": 0.04, "height": 0.1},
        {"id": "o3", "label": "ball", "shape": "sphere", "position": [0.55, 0.3, 0.0], "radius": 0.05,
         "motion": {"velocity": [0.0, 0.15, 0.0], "start_s": 1.0, "stop_s": 4.0}},
    ],
}


def _mutate(fn):
    d = copy.deepcopy(VALID)
    fn(d)
    return json.dumps(d)


BAD = {
    "unknown shape": (_mutate(lambda d: d["objects"][0].update(shape="cone")), "objects[0]"),
    "missing field": (_mutate(lambda d: d["objects"][1].pop("radius")), "objects[1].radius"),
    "wrong type": (_mutate(lambda d: d["objects"][1].update(radius="big")), "objects[1].radius"),
    "string number": (_mutate(lambda d: d["objects"][1].update(height="0.1")), "objects[1].height"),
    "extra field": (_mutate(lambda d: d["objects"][0].update(colour="red")), "objects[0].colour"),
    "nan": (json.dumps(VALID).replace("0.04", "NaN"), "objects[1].radius"),
    "inf": (json.dumps(VALID).replace("[0.2, 0.15, 0.3]", "[0.2, 0.15, Infinity]"), "objects[0].size[2]"),
    "negative size": (_mutate(lambda d: d["objects"][0].update(size=[0.2, -0.1, 0.3])), "objects[0].size[1]"),
    "wrong format": (_mutate(lambda d: d.update(format="robonav-scene/9")), "format"),
    "invalid json": ('{"format": "robonav-scene/1", "name": ', "not valid JSON"),
    "goal length": (_mutate(lambda d: d.update(goals=[[0.1, 0.2]])), "goals[0]"),
    "start length": (_mutate(lambda d: d.update(start=[0.0, 0.1])), "start"),
    "motion order": (_mutate(lambda d: d["objects"][2]["motion"].update(stop_s=0.5)), "objects[2].motion"),
    "duplicate id": (_mutate(lambda d: d["objects"][1].update(id="o1")), "duplicate id"),
}


def test_valid_scene_round_trips():
    s = parse_scene(json.dumps(VALID))
    assert parse_scene(s.to_json()) == s
    assert s.objects[2].position_at(3.0) == pytest.approx([0.55, 0.6, 0.0])
    assert s.objects[2].position_at(10.0) == pytest.approx([0.55, 0.75, 0.0])


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_input_names_the_field(kind):
    text, needle = BAD[kind]
    with pytest.raises(SceneError) as e:
        parse_scene(text)
    assert needle in str(e.value)


@pytest.mark.parametrize("kind", ["unknown shape", "nan", "wrong format", "invalid json", "goal length", "negative size"])
def test_cli_refuses_bad_scene_with_exit_2(tmp_path, kind):
    text, needle = BAD[kind]
    f = tmp_path / "bad.json"
    f.write_text(text)
    p = subprocess.run([sys.executable, "-m", "robonav.cli", "scene-check", str(f)], capture_output=True, text=True)
    assert p.returncode == 2
    assert needle in p.stderr and "Traceback" not in p.stderr


def test_missing_scene_file_is_a_clear_error(tmp_path):
    p = subprocess.run([sys.executable, "-m", "robonav.cli", "scene-check", str(tmp_path / "nope.json")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "cannot read scene file" in p.stderr
