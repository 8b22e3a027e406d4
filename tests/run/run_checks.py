"""Invariants every run record must satisfy (shared/interfaces.md s.3)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FIELDS = ("format", "scene", "goal", "seed", "agent", "success", "reached_error_m", "collided", "min_clearance_m",
          "planning_time_s", "execution_time_s", "trajectory_points", "replans", "planner_used", "decisions",
          "executed", "failure")


def load(out: Path) -> dict:
    return json.loads((Path(out) / "result.json").read_text())


def check_record(rec: dict, robot, kin, velocity_limit_scale: float = 1.0) -> None:
    for f in FIELDS:
        assert f in rec, f"result.json lacks {f}"
    assert rec["format"] == "robonav-result/1"
    assert set(rec["agent"]) >= {"backend", "model"}
    assert len(rec["goal"]) == 3 and isinstance(rec["seed"], int)
    assert isinstance(rec["success"], bool) and isinstance(rec["collided"], bool)
    assert rec["replans"] == max(0, len(rec["planner_used"]) - 1)
    assert all(isinstance(p, str) for p in rec["planner_used"])
    t = np.asarray(rec["executed"]["t"], dtype=float)
    q = np.asarray(rec["executed"]["q"], dtype=float).reshape(len(t), -1) if len(t) else np.zeros((0, 7))
    assert q.shape == (len(t), 7)
    if len(t) > 1:
        assert np.all(np.diff(t) > 0)
        assert np.all(q >= robot.q_lower - 1e-3) and np.all(q <= robot.q_upper + 1e-3)
        qd = np.diff(q, axis=0) / np.diff(t)[:, None]
        assert np.all(np.abs(qd) <= robot.v_max * velocity_limit_scale * 1.15 + 1e-3), "joint velocity over the limit"
    if rec["success"]:
        assert not rec["collided"] and rec["failure"] is None and len(t) > 0
        pos, _ = kin.fk(q[-1])
        assert np.linalg.norm(pos - np.asarray(rec["goal"])) < 0.01  # the simulator's word, checked independently
        assert rec["min_clearance_m"] is not None and rec["min_clearance_m"] > 0
        assert rec["decisions"][-1]["tool"] == "done"
    else:
        assert rec["failure"] and rec["failure"]["kind"] and rec["failure"]["message"] is not None
    # the trace
    steps = rec["decisions"]
    assert [d["step"] for d in steps] == list(range(len(steps)))
    assert steps and steps[0]["tool"] == "env"
    for d in steps:
        assert d["tool"] in ("env", "mem", "plan", "observe", "done", "abort")
        assert d["latency_s"] >= 0 and d["decided_by"] in ("rules", "llm", "fallback", "framework")
        if d["decided_by"] == "fallback":
            assert d["fallback_reason"]
        if d["decided_by"] == "framework":
            assert d["tool"] in ("env", "mem", "done", "abort") and not d["attempts"]
        if d["tool"] == "plan":
            assert d["input"]["planner"] in rec["planner_used"]
            assert d["input"]["safety_margin_m"] >= 0.02 and 0.05 <= d["input"]["velocity_scale"] <= 1.0
        if d["tool"] == "observe":  # a viewpoint move: real motion, not a plan attempt
            assert d["decided_by"] != "framework" and d["input"]["planner"] not in ("", None)
            assert d["input"]["safety_margin_m"] >= 0.02 and 0.05 <= d["input"]["velocity_scale"] <= 1.0
            assert d["output"]["viewpoint_move"] is True and isinstance(d["output"]["tries"], list)
        if d["tool"] == "mem":
            for h in d["output"]["hits"]:
                assert 0 < h["similarity"] <= 1
    # every executed sample is accounted for by a plan or an observe step
    assert sum(int(d["output"].get("executed_samples") or 0) for d in steps if d["tool"] in ("plan", "observe")) == len(t)
    assert rec.get("observe_moves", 0) == sum(1 for d in steps if d["tool"] == "observe")
    assert len([d for d in steps if d["tool"] == "plan"]) == len(rec["planner_used"])
    # done only after the simulator confirmed the goal
    for i, d in enumerate(steps):
        if d["tool"] == "done":
            plans = [s for s in steps[:i] if s["tool"] == "plan"]
            assert plans and plans[-1]["output"]["status"] == "reached"
