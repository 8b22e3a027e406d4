"""Benchmark executors: a trial whose worker dies is retried once and then recorded, on the process
pool and on a local Ray; a small campaign runs on a local Ray, replays every executed motion
against the true objects and resumes without running a trial twice."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from robonav.bench.executors import ProcessExecutor, make_executor
from robonav.errors import InputError

HERE = Path(__file__).resolve().parent


@pytest.fixture
def helpers_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    from pool_helpers import crash_first_time

    return crash_first_time


def _run(executor, fn, items, marker_dir):
    out = {item: (res, err) for item, res, err in executor.map(fn, items, (str(marker_dir),))}
    return out, {items[i]: n for i, n in executor.attempts.items()}


def test_process_pool_retries_a_dead_worker_once_then_records_the_failure(helpers_on_path, tmp_path):
    """A crash breaks the whole pool: its neighbours are retried alone and succeed; the trial that
    crashes every time is recorded as failed after two attempts."""
    from pool_helpers import crash_if_always

    ex = ProcessExecutor(2)
    out, attempts = _run(ex, crash_if_always, ["a", "b", "always", "c"], tmp_path)
    assert all(out[k] == (k, None) for k in "abc")
    assert out["always"][0] is None and "died" in out["always"][1]
    assert attempts["always"] == 2 and all(attempts[k] in (1, 2) for k in "abc")


def test_executor_options_are_checked():
    with pytest.raises(InputError, match="--executor 'dask'"):
        make_executor("dask", 2)
    with pytest.raises(InputError, match="--ray-address needs --executor ray"):
        make_executor("process", 2, "auto")
    with pytest.raises(InputError, match="--workers must be >= 1"):
        ProcessExecutor(0)


ray = pytest.importorskip("ray", reason="the ray extra is not installed")


@pytest.fixture(scope="module")
def local_ray():
    from robonav.bench.executors import RayExecutor

    os.environ["PYTHONPATH"] = os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])
    ex = RayExecutor(workers=2)
    yield ex
    ex.close()


def test_ray_retries_a_dead_worker_once_then_records_the_failure(local_ray, tmp_path):
    import sys

    sys.path.insert(0, str(HERE))
    from pool_helpers import crash_first_time

    out, attempts = _run(local_ray, crash_first_time, ["a", "always"], tmp_path)
    assert out["a"] == ("a", None) and attempts["a"] == 2
    assert out["always"][0] is None and "Crashed" in out["always"][1] and attempts["always"] == 2


def test_small_campaign_on_local_ray_replays_every_motion_and_resumes(local_ray, tmp_path):
    from robonav.bench.campaign import CampaignPlan, run_campaign

    plan = CampaignPlan(scenarios=("S1", "S3"), seeds=1, goals=1, detectors=("geometric",))
    summary = run_campaign(plan, tmp_path, local_ray)
    assert summary["trials"] == 4 and summary["executor"]["executor"] == "ray"
    recs = [json.loads(line) for line in (tmp_path / "geometric" / "results.jsonl").read_text().splitlines()]
    assert len(recs) == 4 and {r["configuration"] for r in recs} == {"rules", "baseline"}
    for r in recs:
        assert "executed" not in r
        rep = r["replay"]
        if r["trajectory_points"]:
            # the independent replay saw the motion and agrees with the run's own contact verdict
            assert rep["samples"] > 0 and rep["contact"] == bool(r["collided"])
            assert rep["min_clearance_m"] == pytest.approx(r["min_clearance_m"], abs=0.01)
    assert summary["contacts"] == sum(bool(r["collided"]) for r in recs)
    assert summary["worst"] and all(w["command"] for w in summary["worst"])
    assert (tmp_path / "campaign.md").read_text().count("|") > 10
    again = run_campaign(plan, tmp_path, local_ray)   # resumed: nothing runs twice
    assert again["trials"] == 4
    assert len((tmp_path / "geometric" / "results.jsonl").read_text().splitlines()) == 4
