"""``robonav gui`` refuses bad options with one line and exit code 2, before anything listens."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest


def robonav(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "robonav.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--scene", "x.json", "--scenario", "S4"], "not both"),
    (["--scenario", "S9"], "S9"),
    (["--seed", "-1"], "--seed"),
    (["--port", "70000"], "--port"),
    (["--port", "-5"], "--port"),
    (["--agent", "nosuch"], "nosuch"),
    (["--host", "no-such-host.invalid"], "--host"),
    (["--host", ""], "--host"),
    (["--scene", "/nonexistent/scene.json"], "no such file"),
    (["--open", "/nonexistent/result.json"], "--open /nonexistent/result.json: no such file"),
    (["--max-runs", "0"], "--max-runs"),
    (["--realtime", "0"], "--realtime"),
])
def test_bad_options_exit_2_with_one_line(args, needle):
    p = robonav("gui", *args)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr, p.stderr


def test_bad_scene_file_names_the_field(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "robonav-scene/1", "name": "b", "objects": [{"id": "o1", "shape": "cone", "position": [0.4, 0, 0]}]}')
    p = robonav("gui", "--scene", str(bad))
    assert p.returncode == 2 and "objects[0]" in p.stderr and "cone" in p.stderr, p.stderr


def test_port_in_use_is_refused():
    """viser would move to the next free port silently; the GUI refuses instead."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        p = robonav("gui", "--port", str(port))
    assert p.returncode == 2 and f"--port {port}" in p.stderr and "in use" in p.stderr, p.stderr


@pytest.mark.parametrize("text, needle", [
    ("{not json", "not valid JSON"),
    ('{"format": "robonav-scene/1", "name": "x"}', "format"),
    ('{"format": "robonav-result/1", "goal": [0.4, 0.1], "executed": {"t": [], "q": []}}', "goal"),
    ('{"format": "robonav-result/1", "goal": [0.4, 0.1, 0.2], "executed": {"t": [0, 1], "q": [[0, 1]]}}', "executed"),
    ('{"format": "robonav-result/1", "goal": [0.4, 0.1, 0.2], "executed": {"t": [0], "q": [[0,0,0,0,0,0,0]]}}',
     "names no scenario"),
])
def test_bad_result_file_is_refused_naming_it(tmp_path, text, needle):
    bad = tmp_path / "result.json"
    bad.write_text(text)
    p = robonav("gui", "--open", str(bad))
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and str(bad) in lines[0] and needle in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def _trial_line(i: int, goal=(0.4, 0.1, 0.2)) -> str:
    import json
    return json.dumps({"format": "robonav-result/1", "scenario": "S1", "scene_seed": 0, "seed": 0, "trial": i,
                       "configuration": "rules", "goal": list(goal),
                       "executed": {"t": [0.0, 0.1], "q": [[0.0] * 7, [0.01] * 7]}, "decisions": []})


@pytest.fixture
def results_jsonl(tmp_path):
    f = tmp_path / "results.jsonl"
    # two good trials, a bad one, and a torn last line (skipped, as robonav bench skips it)
    f.write_text(_trial_line(0) + "\n" + _trial_line(1, (0.5, 0.0, 0.3)) + "\n" + _trial_line(2, (0.4, 0.1)) + "\n"
                 + _trial_line(3)[:40])
    return f


def test_open_record_picks_the_bench_trial_by_option_or_hash(results_jsonl):
    from robonav.gui.episode import open_record

    assert open_record(str(results_jsonl), 1)["goal"] == [0.5, 0.0, 0.3]
    assert open_record(f"{results_jsonl}#0")["trial"] == 0
    assert open_record(f"{results_jsonl}#1")["trial"] == 1


@pytest.mark.parametrize("args, needle", [
    (["--trial", "3"], "--trial 3: {f} has 3 trial record(s) (valid: 0..2)"),
    (["--trial", "-1"], "--trial -1"),
    ([], "give --trial N"),
    (["#7"], "--trial 7"),
    (["#x"], "must be an integer"),
    (["--trial", "2"], "{f}#2: goal"),
])
def test_bad_bench_trial_exits_2_naming_it(results_jsonl, args, needle):
    f = str(results_jsonl)
    if args and args[0].startswith("#"):
        cmd = ["--open", f + args[0]]
    else:
        cmd = ["--open", f, *args]
    p = robonav("gui", *cmd)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and needle.format(f=f) in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_trial_without_open_is_refused():
    p = robonav("gui", "--trial", "1")
    assert p.returncode == 2 and "--trial 1" in p.stderr and "--open" in p.stderr, p.stderr
