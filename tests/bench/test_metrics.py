"""Metric definitions on constructed run records."""

from __future__ import annotations

import math

import pytest

from robonav.bench.metrics import collision_free_success, describe, summarize, summarize_all, trial_values
from robonav.bench.report import summary_markdown


def rec(scenario="S4", success=True, collided=False, planning=0.2, execution=3.0, points=40, replans=0,
        clearance=0.03, decisions=None, failure=None, backend="rules", configuration=None):
    r = {"format": "robonav-result/1", "scenario": scenario, "agent": {"backend": backend, "model": None},
         "success": success, "collided": collided, "planning_time_s": planning, "execution_time_s": execution,
         "trajectory_points": points, "replans": replans, "min_clearance_m": clearance, "reached_error_m": 0.002,
         "decisions": decisions or [], "failure": failure}
    if configuration:
        r["configuration"] = configuration
    return r


def test_collision_free_success_needs_both():
    assert collision_free_success(rec())
    assert not collision_free_success(rec(collided=True))
    assert not collision_free_success(rec(success=False))


def test_llm_latency_share_and_fallbacks():
    d = [{"tool": "env", "latency_s": 0.0}, {"tool": "plan", "latency_s": 0.05, "fallback_reason": "invalid JSON"},
         {"tool": "plan", "latency_s": 0.05}]
    v = trial_values(rec(planning=0.4, decisions=d))
    assert v["llm_latency_share"] == pytest.approx(0.25)
    assert v["fallbacks"] == 1


def test_describe_ignores_missing_and_uses_population_std():
    d = describe([1.0, 2.0, 3.0, None, math.inf])
    assert d["n"] == 3 and d["mean"] == 2.0 and d["std"] == pytest.approx(math.sqrt(2 / 3)) and d["median"] == 2.0


def test_summary_counts_and_success_only_metrics():
    records = [rec(planning=0.1), rec(planning=0.3), rec(success=False, planning=5.0, failure={"kind": "no_plan", "message": ""}),
               rec(collided=True, planning=0.2)]
    s = summarize(records)
    assert s["trials"] == 4 and s["successful"] == 2 and s["success_rate"] == 0.5
    assert s["collisions"] == 1 and s["failures"] == {"no_plan": 1}
    assert s["metrics_successful"]["planning_time_s"]["mean"] == pytest.approx(0.2)
    assert s["metrics"]["planning_time_s"]["n"] == 4


def test_grouping_by_scenario_and_configuration_and_markdown_tables():
    records = [rec("S1"), rec("S4"), rec("S4", configuration="baseline", collided=True)]
    g = summarize_all(records)
    assert set(g) == {"S1", "S4"} and set(g["S4"]) == {"rules", "baseline"}
    md = summary_markdown({"groups": g, "meta": {}})
    assert "| S4 | baseline |" in md and "59.6 +- 30.4" in md and "83.3 %" in md
