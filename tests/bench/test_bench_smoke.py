"""A 2-trial smoke run of every scenario through ``robonav bench``: files, columns, plots, and the
summary recomputed here from ``results.jsonl``."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from robonav.cli import app
from robonav.world.scenarios import SCENARIOS

pytestmark = pytest.mark.timeout(1500)

RECORD_FIELDS = ("format", "scene", "goal", "seed", "agent", "success", "reached_error_m", "collided",
                 "min_clearance_m", "planning_time_s", "execution_time_s", "trajectory_points", "replans",
                 "planner_used", "decisions", "executed", "failure", "scenario", "configuration", "trial",
                 "scene_seed", "goal_index")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    r = CliRunner().invoke(app, ["bench", "--scenarios", ",".join(SCENARIOS), "--trials", "2", "--agent", "rules",
                                 "--workers", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    return out


def _records(out):
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines() if line.strip()]


def test_every_trial_is_a_complete_record(smoke):
    recs = _records(smoke)
    assert sorted((r["scenario"], r["trial"]) for r in recs) == [(s, i) for s in SCENARIOS for i in range(2)]
    for r in recs:
        missing = [f for f in RECORD_FIELDS if f not in r]
        assert not missing, (r["scenario"], r["trial"], missing)
        assert r["format"] == "robonav-result/1" and r["configuration"] == "rules"
        assert r["collided"] is False, (r["scenario"], r["trial"], r["failure"])
        if r["success"]:
            assert r["failure"] is None and r["reached_error_m"] <= 0.01
            assert len(r["executed"]["t"]) == len(r["executed"]["q"]) > 1
        else:
            assert r["failure"]["kind"] and r["failure"]["message"]


def test_summary_is_computed_from_results(smoke):
    recs = _records(smoke)
    summary = json.loads((smoke / "summary.json").read_text())
    assert summary["format"] == "robonav-bench-summary/1"
    for scen in SCENARIOS:
        rs = [r for r in recs if r["scenario"] == scen]
        g = summary["groups"][scen]["rules"]
        ok = [r for r in rs if r["success"] and not r["collided"]]
        assert g["trials"] == len(rs) == 2
        assert g["successful"] == len(ok)
        assert g["collisions"] == sum(r["collided"] for r in rs)
        kinds: dict[str, int] = {}
        for r in rs:
            if r["failure"]:
                kinds[r["failure"]["kind"]] = kinds.get(r["failure"]["kind"], 0) + 1
        assert g["failures"] == kinds
        pt = [r["planning_time_s"] for r in rs]
        assert g["metrics"]["planning_time_s"]["median"] == pytest.approx(float(np.median(pt)))
        assert g["metrics"]["planning_time_s"]["p95"] == pytest.approx(float(np.percentile(pt, 95)))
        pts = [r["trajectory_points"] for r in ok]
        if pts:
            assert g["metrics_successful"]["trajectory_points"]["mean"] == pytest.approx(float(np.mean(pts)))
        cl = [r["min_clearance_m"] for r in rs if r["min_clearance_m"] is not None and math.isfinite(r["min_clearance_m"])]
        if cl:
            assert g["metrics"]["min_clearance_m"]["min"] == pytest.approx(min(cl))


def test_tables_and_plots_exist(smoke):
    md = (smoke / "summary.md").read_text()
    assert "## Performance per scenario" in md and "## Collision-free success rate" in md
    header = next(line for line in md.splitlines() if line.startswith("| scenario | configuration | planning time"))
    for col in ("planning time", "execution time", "trajectory points", "replans", "paper"):
        assert col in header, col
    for scen in SCENARIOS:
        assert f"| {scen} | rules |" in md
    for name in ("metrics_vs_paper.png", "planning_time_distribution.png", "clearance_histogram.png"):
        p = smoke / name
        assert p.exists() and p.stat().st_size > 5000, name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the paper's trajectory figure: one per scenario that moved
    moved = {r["scenario"] for r in _records(smoke) if r["executed"]["q"]}
    for scen in moved:
        assert (smoke / f"trajectory_{scen}.png").exists(), scen


def test_rerun_resumes_without_new_trials(smoke):
    before = (smoke / "results.jsonl").read_text()
    r = CliRunner().invoke(app, ["bench", "--scenarios", "S1", "--trials", "2", "--agent", "rules", "--workers", "1",
                                 "--out", str(smoke)])
    assert r.exit_code == 0, r.output
    assert (smoke / "results.jsonl").read_text() == before


@pytest.mark.parametrize("args, needle", [
    (["--scenarios", "S9"], "--scenarios"),
    (["--trials", "0"], "--trials"),
    (["--agent", "gpt-none"], "--agent"),
    (["--workers", "0"], "--workers"),
])
def test_bad_options_exit_2(tmp_path, args, needle):
    r = subprocess.run([sys.executable, "-m", "robonav.cli", "bench", *args, "--out", str(tmp_path / "b")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stdout + r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "b" / "results.jsonl").exists()
