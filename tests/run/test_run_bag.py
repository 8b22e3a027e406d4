"""``robonav run --bag``: perception from a recorded bag, execution in the simulator (with or without
a scene as truth), and the executed motion written as a JointTrajectory and read back equal."""

from __future__ import annotations

import json

import numpy as np
import pytest
from run_checks import load
from run_cli import robonav

from robonav.record.trajectory import read_trajectory
from robonav.robot.model import ARM_JOINTS


@pytest.fixture(scope="module")
def s3_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp("bags") / "s1"
    p = robonav("record", "--scenario", "S3", "--seed", "2", "--out", bag)
    assert p.returncode == 0, p.stderr
    return bag


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_run_from_a_bag_with_the_scenario_as_truth_writes_the_executed_trajectory(tmp_path, s3_bag, storage):
    out, traj = tmp_path / "r", tmp_path / "traj"
    p = robonav("run", "--bag", s3_bag, "--scenario", "S3", "--seed", "2", "--out", out, "--trajectory-out", traj,
                "--trajectory-storage", storage)
    assert p.returncode in (0, 1), p.stderr
    rec = load(out)
    assert rec["frames_source"] == f"bag {s3_bag}" and rec["truth"] == "simulator scene"
    assert rec["observe_moves"] == 0 and not rec["collided"]
    assert p.returncode == (0 if rec["success"] else 1)
    env = [d for d in rec["decisions"] if d["tool"] == "env"]
    assert env and env[0]["output"]["obstacle_count"] >= 1
    # the trajectory read back is the executed motion (result.json rounds to 1e-6)
    tr = read_trajectory(traj)
    t, q = np.asarray(rec["executed"]["t"]), np.asarray(rec["executed"]["q"])
    assert tr["joint_names"] == list(ARM_JOINTS)
    assert len(tr["t"]) == len(t) and (len(t) > 0) == bool(rec["trajectory_points"])
    if len(t):
        assert np.allclose(tr["t"], t - t[0], atol=2e-6) and tr["t"][0] == 0.0
        assert np.all(np.diff(tr["t"]) > 0)
        assert np.allclose(tr["q"], q, atol=1.5e-6)
        assert np.allclose(tr["qd"], np.gradient(tr["q"], tr["t"], axis=0), atol=1e-3)
        assert np.allclose(tr["q"][0], json.loads((out / "result.json").read_text())["executed"]["q"][0], atol=1.5e-6)


def test_run_from_a_bag_alone_has_no_truth(tmp_path, s3_bag):
    """Without --scene/--scenario the motion runs in a world without objects, and the record says so."""
    out = tmp_path / "r"
    from robonav.sensing.bag import read_bag

    q0 = read_bag(s3_bag).frames[0].q
    p = robonav("run", "--bag", s3_bag, "--goal", "0.45", "0.2", "0.3", "--out", out)
    assert p.returncode in (0, 1), p.stderr
    rec = load(out)
    assert rec["truth"] == "none" and rec["frames_source"].startswith("bag ")
    assert rec["scene"].endswith("(no truth)")
    if rec["executed"]["q"]:
        assert np.allclose(rec["executed"]["q"][0], q0, atol=0.02)   # the arm started where the recording had it
    if p.returncode == 0:
        assert "no truth" in p.stdout
