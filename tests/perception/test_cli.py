"""``robonav perceive`` writes the report and pictures; bad input exits 2 naming the option."""

from __future__ import annotations

import json
import subprocess
import sys

from PIL import Image

from robonav.perception import parse_report


def robonav(*args):
    return subprocess.run([sys.executable, "-m", "robonav.cli", *args], capture_output=True, text=True, timeout=300)


def test_perceive_writes_report_and_pictures(tmp_path):
    out = tmp_path / "p"
    r = robonav("perceive", "--scenario", "S3", "--seed", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    rep = parse_report((out / "scene_report.json").read_text())
    assert rep.obstacle_count >= 1 and rep.detector == "geometric" and rep.noise
    for name in ("rgb", "depth", "masks", "overlay"):
        img = Image.open(out / f"{name}.png")
        assert img.size[0] >= 640
    assert Image.open(out / "rgb.png").size == (640, 480)


def test_perceive_scene_file_oracle_no_noise(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps({"format": "robonav-scene/1", "name": "one", "goals": [[0.36, 0.64, 0.1]],
                                 "objects": [{"id": "a", "label": "mug\u0007\n", "shape": "cylinder",
                                              "position": [0.4, -0.3, 0.0], "radius": 0.045, "height": 0.1}]}))
    out = tmp_path / "o"
    r = robonav("perceive", "--scene", str(scene), "--detector", "oracle", "--no-noise", "--out", str(out))
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "scene_report.json").read_text())
    assert rep["detector"] == "oracle" and rep["noise"] is False
    assert rep["objects"][0]["label"] == "mug" and rep["objects"][0]["shape"] == "cylinder"


def test_bad_input_exits_2_naming_the_option(tmp_path):
    cases = [
        (["perceive", "--scenario", "S4", "--detector", "yolo", "--out", str(tmp_path / "x")], "--detector"),
        (["perceive", "--out", str(tmp_path / "x")], "--scene"),
        (["perceive", "--scenario", "S9", "--out", str(tmp_path / "x")], "S9"),
        (["perceive", "--scenario", "S3", "--seed", "-1", "--out", str(tmp_path / "x")], "--seed"),
        (["perceive-eval", "--scenarios", "S3,S8", "--scenes", "1"], "--scenarios"),
        (["perceive-eval", "--scenarios", "S3", "--scenes", "0"], "--scenes"),
    ]
    for args, needle in cases:
        r = robonav(*args)
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_perceive_eval_small_run(tmp_path):
    r = robonav("perceive-eval", "--scenarios", "S3", "--scenes", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    ev = json.loads((tmp_path / "eval.json").read_text())
    s = ev["summary"]["S3"]
    assert s["frames"] == 1 and 0 <= s["precision"] <= 1 and s["recall_visible30"] is not None
    assert ev["summary"]["targets"]["on"] == "S3"
    rows = [json.loads(line) for line in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert any(r["kind"] == "frame" for r in rows) and any(r["kind"] == "truth" for r in rows)
