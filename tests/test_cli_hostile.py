"""CLI abuse (issue 15, items 3 and 8): the documented forms work everywhere, negative numbers
included; every bad option exits 2 with one line naming it, no traceback, before anything runs
(``run --out`` too, which used to be checked only after the whole motion)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hostile_inputs import assert_refused, cli, scene_bytes

HOME = ["0", "0.2618", "3.1416", "-2.2689", "0", "0.9599", "1.5708"]


def test_fk_takes_seven_angles_after_one_option_negatives_included(kin):
    q = ["-0.3", "0.2618", "-3.0", "-2.2689", "-0.5", "0.9599", "-1.5708"]
    code, out, err = cli("fk", "--q", *q)
    assert code == 0, err
    pos, _ = kin.fk(np.array([float(v) for v in q]))
    assert np.allclose(json.loads(out)["tcp_position"], pos, atol=1e-5)


def test_ik_takes_x_y_z_after_one_option_negatives_included(kin):
    code, out, err = cli("ik", "--goal", "0.3", "-0.55", "0.08", "--quat", "0", "0.9848", "0", "0.1736", "--seeds", "2")
    assert code in (0, 1), err
    res = json.loads(out)
    for q in res["solutions"]:
        assert np.linalg.norm(kin.fk(np.array(q))[0] - [0.3, -0.55, 0.08]) < 0.005


@pytest.mark.parametrize("args, words", [
    (["fk", "--q", "0", "0.1"], ["--q", "7 arguments"]),
    (["fk", "--q", *HOME[:6], "nan"], ["--q", "finite"]),
    (["fk", "--q", *HOME[:6], "1e309"], ["--q", "finite"]),
    (["fk", "--q", *HOME[:6], "seven"], ["--q"]),
    (["fk", "--q", "0", "4", *HOME[2:]], ["--q", "joint limits", "q2"]),
    (["ik", "--goal", "0.3", "-0.55"], ["--goal"]),
    (["ik", "--goal", "0.3", "-0.55", "inf"], ["--goal", "finite"]),
    (["ik", "--goal", "0.3", "0", "0.2", "--quat", "0", "0", "0", "0"], ["--quat", "nonzero"]),
    (["ik", "--goal", "0.3", "0", "0.2", "--quat", "inf", "0", "0", "0"], ["--quat", "finite"]),
    (["run", "--scenario", "S9", "--out", "{tmp}/o"], ["S9"]),
    (["run", "--scenario", "S1", "--goal", "nan", "0", "0.1", "--out", "{tmp}/o"], ["--goal", "finite"]),
    (["run", "--scenario", "S1", "--goal-index", "99", "--out", "{tmp}/o"], ["--goal-index 99"]),
    (["run", "--scenario", "S1", "--goal", "0.3", "-0.5", "0.1", "--goal-index", "1", "--out", "{tmp}/o"], ["not both"]),
    (["run", "--scenario", "S1", "--seed", "-1", "--out", "{tmp}/o"], ["--seed"]),
    (["run", "--scenario", "S1", "--velocity", "5", "--out", "{tmp}/o"], ["--velocity"]),
    (["run", "--scenario", "S1", "--agent", "gpt\x1b[31m", "--out", "{tmp}/o"], ["--agent"]),
    (["run", "--scenario", "S1", "--memory", "http://", "--out", "{tmp}/o"], ["--memory"]),
    (["run", "--scenario", "S1", "--llm-timeout", "0", "--out", "{tmp}/o"], ["--llm-timeout"]),
    (["run", "--scenario", "S1", "--max-steps", "0", "--out", "{tmp}/o"], ["--max-steps"]),
    (["run", "--scenario", "S1", "--kappa-threshold", "7", "--out", "{tmp}/o"], ["--kappa-threshold"]),
    (["run", "--scene", "{tmp}", "--out", "{tmp}/o"], ["cannot read scene file"]),
    (["run", "--scene", "{tmp}/missing.json", "--out", "{tmp}/o"], ["cannot read scene file"]),
    (["perceive", "--scenario", "S1", "--detector", "yolo", "--out", "{tmp}/o"], ["--detector"]),
    (["perceive-eval", "--scenarios", "S1,S8", "--scenes", "1"], ["S8"]),
    (["scene-check", "{tmp}/missing.json"], ["cannot read scene file"]),
    (["gui", "--port", "99999"], ["--port"]),
    (["gui", "--host", " "], ["--host"]),
    (["gui", "--velocity-scale", "5"], ["--velocity-scale"]),
    (["bench", "--scenarios", "S1", "--trials", "0", "--out", "{tmp}/b"], ["--trials"]),
    (["bench", "--scenarios", "S1", "--workers", "0", "--out", "{tmp}/b"], ["--workers"]),
    (["bench", "--scenarios", "S1", "--detector", "yolo", "--out", "{tmp}/b"], ["--detector"]),
    (["bench", "--scenarios", "S1", "--agent", "hal9000", "--out", "{tmp}/b"], ["--agent"]),
    (["bench", "--scenarios", "S1", "--llm-timeout", "-1", "--out", "{tmp}/b"], ["--llm-timeout"]),
    (["memory", "clear", "--memory", "{tmp}/m"], ["--yes"]),
])
def test_bad_options_exit_2_naming_them(tmp_path, args, words):
    code, out, err = cli(*[a.replace("{tmp}", str(tmp_path)) for a in args])
    assert_refused(code, out, err, *words)
    assert not (tmp_path / "o" / "result.json").exists() and not (tmp_path / "b" / "results.jsonl").exists()


@pytest.mark.parametrize("command", ["run", "perceive", "bench", "demo"])
def test_out_is_checked_before_anything_runs(tmp_path, command):
    """``run --out FILE`` used to run the whole motion, then fail with FileExistsError."""
    f = tmp_path / "taken"
    f.write_text("keep me")
    extra = {"run": ["--scenario", "S1"], "perceive": ["--scenario", "S1"], "bench": ["--scenarios", "S1", "--trials", "1"],
             "demo": ["--goals", "1"]}[command]
    code, out, err = cli(command, *extra, "--out", f)
    assert_refused(code, out, err, "--out", "not a directory")
    assert f.read_text() == "keep me"


def test_run_refuses_an_output_file_that_is_a_directory(tmp_path):
    (tmp_path / "o" / "result.json").mkdir(parents=True)
    code, out, err = cli("run", "--scenario", "S1", "--out", tmp_path / "o")
    assert_refused(code, out, err, "result.json", "is a directory")


def test_perceive_and_memory_search_take_a_negative_goal(tmp_path):
    """``--goal X Y Z`` is one option with three values there too (it was repeated once per value)."""
    taken = tmp_path / "taken"
    taken.write_text("")
    code, out, err = cli("perceive", "--scenario", "S1", "--goal", "0.3", "-0.55", "0.08", "--out", taken)
    assert_refused(code, out, err, "--out")                 # the goal parsed; the next check refused
    code, out, err = cli("memory", "search", "--scenario", "S1", "--goal", "0.3", "-0.55", "0.08",
                         "--memory", tmp_path / "none")
    assert code == 1 and "no memory store" in err and "Traceback" not in err


def test_the_refusals_are_the_same_through_the_installed_entry_point(tmp_path):
    """One real process per form: exit code 2 and one line, as in process."""
    for args in (["fk", "--q", "0", "-0.55"], ["run", "--scenario", "S1", "--out", str(tmp_path / "x.json")]):
        if args[0] == "run":
            (tmp_path / "x.json").write_text("")
        p = subprocess.run([sys.executable, "-m", "robonav.cli", *args], capture_output=True, text=True, timeout=300)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    bad = tmp_path / "bad.json"
    bad.write_bytes(scene_bytes(lambda d: d.update(name="a\x00b")))
    p = subprocess.run([sys.executable, "-m", "robonav.cli", "scene-check", str(bad)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "U+0000" in p.stderr
