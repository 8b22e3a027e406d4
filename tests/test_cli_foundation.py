"""The foundation CLI commands: model-path, fk, ik, scenario."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from robonav.world.scenarios import generate_scenario
from robonav.world.scene import parse_scene


def robonav(*args):
    return subprocess.run([sys.executable, "-m", "robonav.cli", *args], capture_output=True, text=True, timeout=300)


def test_model_path_prints_the_mjcf():
    p = robonav("model-path")
    assert p.returncode == 0
    path = Path(p.stdout.strip())
    assert path.is_file() and path.suffix == ".xml" and "<mujoco" in path.read_text()


def test_fk_prints_json(kin, robot):
    p = robonav("fk", "--q", *(repr(float(v)) for v in robot.home))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    pos, quat = kin.fk(robot.home)
    assert np.allclose(out["tcp_position"], pos, atol=1e-5) and np.allclose(out["tcp_quat_wxyz"], quat, atol=1e-5)


def test_fk_bad_input_exit_2():
    for args in (["--q", "0", "0"], ["--q"] + ["nan"] * 7, ["--q", "0", "4"] + ["0"] * 5, ["--q", "0", "--q", "0"]):
        p = robonav("fk", *args)
        assert p.returncode == 2 and "--q" in p.stderr and "Traceback" not in p.stderr


def test_scenario_prints_scene_json():
    p = robonav("scenario", "S3", "--seed", "4")
    assert p.returncode == 0
    assert parse_scene(p.stdout) == generate_scenario("S3", 4)
    bad = robonav("scenario", "S9")
    assert bad.returncode == 2 and "S9" in bad.stderr and "S1" in bad.stderr


def test_ik_reports_unreachable_with_exit_1():
    p = robonav("ik", "--goal", "2.0", "-0.5", "0.1", "--seeds", "2")
    assert p.returncode == 1 and json.loads(p.stdout)["reachable"] is False
