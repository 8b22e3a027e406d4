"""``robonav bench planners``: a tiny run through the CLI (files, columns, the summary recomputed
here from ``planners.jsonl``) and bad options refused with exit code 2."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from robonav.bench.planners import MARKDOWN_FILE, ROWS_FILE, SUMMARY_FILE, SUMMARY_FORMAT, TABLE_COLUMNS
from robonav.cli import app
from robonav.errors import InputError

pytestmark = pytest.mark.timeout(300)

ROW_FIELDS = ("scenario", "scene_seed", "goal_index", "planner", "status", "ok", "planning_time_s", "timings",
              "n_checked_states", "check_time_s", "checked_states_per_s", "path_length_rad", "duration_s",
              "time_optimal_s", "lower_bound_s", "optimality_ratio", "bound_ratio", "dense_min_clearance_m",
              "endpoints_ok", "invalid_accepted")
PLANNERS = ("RRTConnect", "BiTRRT")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("planners")
    r = CliRunner().invoke(app, ["bench", "planners", "--scenarios", "S3", "--goals", "2", "--planners", ",".join(PLANNERS),
                                 "--time-budget", "2.0", "--seed", "1", "--out", str(out)])
    assert r.exit_code == 0, (r.output, r.exception)
    rows = [json.loads(line) for line in (out / ROWS_FILE).read_text().splitlines() if line.strip()]
    return out, rows, r.output


def test_files_and_columns(run):
    out, rows, output = run
    assert sorted((r["goal_index"], r["planner"]) for r in rows) == sorted((g, p) for g in range(2) for p in PLANNERS)
    for r in rows:
        missing = [f for f in ROW_FIELDS if f not in r]
        assert not missing, missing
        assert r["scenario"] == "S3" and r["scene_seed"] == 1
        assert set(r["timings"]) == {"direct", "solve", "simplify", "validate"}
        if r["ok"]:
            assert r["status"] == "exact" and r["path_length_rad"] > 0
            assert r["duration_s"] >= r["time_optimal_s"] * (1 - 1e-6) > 0
            assert r["duration_s"] >= r["lower_bound_s"] * (1 - 1e-6)
            assert r["timings"]["direct"] == 0.0          # the planner itself is measured
    md = (out / MARKDOWN_FILE).read_text()
    assert "| " + " | ".join(TABLE_COLUMNS) + " |" in md
    assert all(f"| S3 | {p} |" in md for p in PLANNERS)
    assert "planners.jsonl" in output


def test_summary_recomputed_from_rows(run):
    out, rows, _ = run
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert summary["format"] == SUMMARY_FORMAT and summary["meta"]["planners"] == list(PLANNERS)
    for p in PLANNERS:
        rs = [r for r in rows if r["planner"] == p]
        ok = [r for r in rs if r["ok"]]
        s = summary["groups"]["S3"][p]
        assert s["trials"] == len(rs) == 2 and s["solved"] == len(ok)
        assert math.isclose(s["success_rate"], len(ok) / len(rs))
        assert s["checked_states"] == sum(r["n_checked_states"] for r in rs)
        assert math.isclose(s["checked_states_per_s"], sum(r["n_checked_states"] for r in rs) / sum(r["check_time_s"] for r in rs))
        if ok:
            t = [r["planning_time_s"] for r in ok]
            assert math.isclose(s["planning_time_s"]["median"], float(np.median(t)))
            assert math.isclose(s["planning_time_s"]["p95"], float(np.percentile(t, 95)))
            assert math.isclose(s["path_length_rad"]["median"], float(np.median([r["path_length_rad"] for r in ok])))
            assert math.isclose(s["optimality_ratio"]["max"], max(r["optimality_ratio"] for r in ok))
            assert math.isclose(s["min_dense_clearance_m"], min(r["dense_min_clearance_m"] for r in ok))
        # an accepted path keeps its inflation everywhere (checked independently, densely)
        assert s["invalid_accepted"] == sum(r["invalid_accepted"] for r in ok) == 0
        assert all(r["dense_min_clearance_m"] >= 0.0 and r["endpoints_ok"] for r in ok)


@pytest.mark.parametrize("args, needle", [
    (["--planners", "RRTConnect,NoSuchPlanner"], "--planners"),
    (["--goals", "0"], "--goals"),
    (["--scenarios", "S9"], "--scenarios"),
    (["--time-budget", "0"], "--time-budget"),
])
def test_bad_options_are_input_errors(tmp_path, args, needle):
    r = CliRunner().invoke(app, ["bench", "planners", *args, "--out", str(tmp_path / "p")])
    assert r.exit_code != 0
    assert r.exit_code == 2 or isinstance(r.exception, InputError), (r.exit_code, r.exception)
    assert needle in (r.output + str(r.exception))
    assert not (tmp_path / "p" / ROWS_FILE).exists()


def test_bad_option_exit_2_through_the_cli(tmp_path):
    p = subprocess.run([sys.executable, "-m", "robonav.cli", "bench", "planners", "--planners", "Nope",
                        "--out", str(tmp_path / "p")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--planners" in p.stderr and "Traceback" not in p.stderr


def test_a_path_that_does_not_start_at_the_start_is_invalid():
    from robonav.bench.planners import endpoints_ok

    start, goal = np.zeros(7), np.full(7, 0.5)
    assert endpoints_ok([start, goal], start, [goal])
    assert not endpoints_ok([goal, goal], start, [goal])          # what OMPL's AORRTC returned here
    assert not endpoints_ok([start, goal + 1e-3], start, [goal])
    assert not endpoints_ok([], start, [goal])
