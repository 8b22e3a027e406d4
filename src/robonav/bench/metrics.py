"""Metric definitions on run records (``robonav-result/1``), as the paper uses them plus ours.

Per trial (one run record):

* ``planning_time_s``: from receiving the goal to the validated trajectory, perception,
  decisions and replans included (the record's ``planning_time_s``; execution excluded).
* ``execution_time_s``: simulated duration of the executed motion.
* ``trajectory_points``: waypoints of the executed trajectory as MoveIt would count them: the
  points of the time-parameterised trajectories sent to the controller (record's
  ``trajectory_points``), not the 500 Hz control samples.
* ``replans``: times a new planner or strategy was chosen after the first plan (record's
  ``replans``).
* ``success``: collision-free success: the TCP ended within tolerance of the goal and no contact
  happened (record's ``success`` and not ``collided``).
* ours: ``collided``, ``min_clearance_m`` (true, against the real objects), ``reached_error_m``,
  ``llm_latency_share`` (time spent waiting for the decision backend / planning time),
  ``fallbacks`` (decision steps taken by the rules policy after an invalid LLM reply).

Aggregates per group: n, mean, std (population, ddof=0 as a description of the trials), median,
p95, and for success the rate successes / trials.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

TRIAL_METRICS = ("planning_time_s", "execution_time_s", "trajectory_points", "replans",
                 "min_clearance_m", "reached_error_m", "llm_latency_share", "fallbacks")


def llm_latency_s(record: dict) -> float:
    """Total decision-backend latency of a trial [s] (sum over decision steps)."""
    return float(sum((d.get("latency_s") or 0.0) for d in record.get("decisions", [])))


def fallbacks(record: dict) -> int:
    return sum(1 for d in record.get("decisions", []) if d.get("fallback_reason"))


def trial_values(record: dict) -> dict[str, float]:
    """The per-trial metrics of one run record (None when the record lacks a value)."""
    planning = record.get("planning_time_s")
    share = None
    if planning:
        share = min(1.0, llm_latency_s(record) / planning)
    return {
        "planning_time_s": planning,
        "execution_time_s": record.get("execution_time_s"),
        "trajectory_points": record.get("trajectory_points"),
        "replans": record.get("replans"),
        "min_clearance_m": record.get("min_clearance_m"),
        "reached_error_m": record.get("reached_error_m"),
        "llm_latency_share": share,
        "fallbacks": fallbacks(record),
    }


def collision_free_success(record: dict) -> bool:
    return bool(record.get("success")) and not bool(record.get("collided"))


def describe(values: Iterable[float | None]) -> dict[str, float | int | None]:
    """n, mean, std (ddof 0), median, p95, min, max of the finite values."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"n": 0, "mean": None, "std": None, "median": None, "p95": None, "min": None, "max": None}
    return {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std()), "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)), "min": float(v.min()), "max": float(v.max())}


def summarize(records: list[dict]) -> dict:
    """Aggregate a group of run records (one scenario x agent)."""
    n = len(records)
    succ = sum(collision_free_success(r) for r in records)
    collided = sum(bool(r.get("collided")) for r in records)
    values = [trial_values(r) for r in records]
    out = {
        "trials": n,
        "successful": succ,
        "success_rate": succ / n if n else None,
        "collisions": collided,
        "collision_rate": collided / n if n else None,
        "failures": _failure_kinds(records),
        "metrics": {m: describe(v[m] for v in values) for m in TRIAL_METRICS},
    }
    # goals the views showed free (robonav.bench.observability): the success a belief can be held to
    labels = [(r.get("goal_observability") or {}).get("label") for r in records]
    if any(lab is not None for lab in labels):
        seen = [r for r, lab in zip(records, labels) if lab == "observable"]
        out["goal_observability"] = {lab: labels.count(lab) for lab in sorted(set(labels) - {None})}
        out["successful_observable"] = sum(collision_free_success(r) for r in seen)
        out["success_rate_observable"] = out["successful_observable"] / len(seen) if seen else None
    # the successful trials alone, as the paper's performance table reports them
    ok = [trial_values(r) for r in records if collision_free_success(r)]
    out["metrics_successful"] = {m: describe(v[m] for v in ok) for m in TRIAL_METRICS}
    return out


def _failure_kinds(records: list[dict]) -> dict[str, int]:
    kinds: dict[str, int] = {}
    for r in records:
        f = r.get("failure")
        if f:
            kinds[f.get("kind", "unknown")] = kinds.get(f.get("kind", "unknown"), 0) + 1
    return kinds


def group_key(record: dict) -> tuple[str, str]:
    """(scenario, configuration) of a record: the agent backend, or 'baseline'."""
    config = record.get("configuration") or (record.get("agent") or {}).get("backend", "?")
    return record.get("scenario", "?"), config


def summarize_all(records: list[dict]) -> dict:
    """Summary per scenario and configuration: ``{scenario: {config: summarize(...)}}``."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        groups.setdefault(group_key(r), []).append(r)
    out: dict[str, dict] = {}
    for (scen, config), recs in sorted(groups.items()):
        out.setdefault(scen, {})[config] = summarize(recs)
    return out
