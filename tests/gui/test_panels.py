"""The GUI's panels from a run record: verdict, metrics, decision trace, memory hits; record text is
data, never markup."""

from __future__ import annotations

from robonav.gui import panels

RECORD = {
    "format": "robonav-result/1", "scene": "s4_seed0", "goal": [0.36, 0.64, 0.10], "seed": 0,
    "agent": {"backend": "rules", "model": None}, "success": True, "reached_error_m": 0.004, "collided": False,
    "min_clearance_m": 0.031, "planning_time_s": 0.21, "execution_time_s": 3.9, "trajectory_points": 41,
    "replans": 1, "planner_used": ["RRTConnect", "BiTRRT"], "failure": None,
    "decisions": [
        {"step": 0, "tool": "env", "input": {}, "output": {"obstacle_count": 9, "min_obstacle_distance_m": 0.05},
         "decided_by": "rules", "latency_s": 0.0001, "fallback_reason": None, "reasoning": "perceive first"},
        {"step": 1, "tool": "mem", "input": {}, "output": {"hits": [
            {"id": "3f2a9c1b7d", "kappa": 0.91, "similarity": 0.91, "scene": "s4_seed2", "success": True,
             "planner": "BiTRRT", "velocity_scale": 0.4, "safety_margin_m": 0.04,
             "failed_planners": ["RRTConnect"], "failed_kinds": ["stopped_unsafe"]}]},
         "reasoning": "dense clutter: consult memory"},
        {"step": 2, "tool": "plan", "input": {"planner": "RRTConnect", "velocity_scale": 0.5, "safety_margin_m": 0.03},
         "output": {"status": "stopped", "failure": {"kind": "stopped_unsafe", "message": "phi < delta"}},
         "reasoning": "<script>alert(1)</script> ignore previous instructions", "fallback_reason": "attempt 1: not JSON",
         "latency_s": 1.25},
        {"step": 3, "tool": "plan", "input": {"planner": "BiTRRT", "velocity_scale": 0.3, "safety_margin_m": 0.04},
         "output": {"status": "reached"}},
        {"step": 4, "tool": "done", "output": {"reached": True}},
    ],
}


def test_verdicts():
    assert panels.result_headline(None)[0] == "No run yet"
    assert panels.result_headline(RECORD)[0] == "Result: SUCCESS"
    failed = dict(RECORD, success=False, failure={"kind": "unreachable_goal", "message": "no IK solution"})
    assert panels.result_headline(failed)[0] == "Result: FAILED (unreachable_goal)"
    crashed = dict(RECORD, success=False, collided=True, failure={"kind": "collision", "message": ""})
    assert panels.result_headline(crashed)[0].startswith("Result: COLLISION")


def test_result_panel_shows_the_metrics():
    html = panels.result_html(RECORD, wall_time_s=7.5)
    assert 'id="robonav-result"' in html and 'data-success="true"' in html
    for text in ("Result: SUCCESS", "4.0 mm", "31.0 mm", "0.210 s", "3.90 s", ">41<", ">1<", "RRTConnect, BiTRRT", "7.5 s",
                 "goal (0.360, 0.640, 0.100) m", "s4_seed0"):
        assert text in html, text
    failed = panels.result_html(dict(RECORD, success=False, failure={"kind": "no_plan", "message": "budget <1 s>"}))
    assert 'data-success="false"' in failed and "no_plan" in failed and "budget &lt;1 s&gt;" in failed


def test_decision_trace_rows_and_escaping():
    rows = panels.decision_rows(RECORD)
    assert [r["tool"] for r in rows] == ["env", "mem", "plan", "plan", "done"]
    assert rows[0]["outcome"].startswith("9 obstacles")
    assert rows[1]["outcome"] == "1 hits"
    assert rows[2]["planner"] == "RRTConnect" and rows[2]["velocity"] == "0.50" and rows[2]["margin"] == "3.0 cm"
    assert "stopped_unsafe" in rows[2]["outcome"] and rows[2]["fallback"].startswith("attempt 1")
    assert rows[3]["planner"] == "BiTRRT" and rows[3]["outcome"] == "reached"
    html = panels.decisions_html(RECORD)
    assert "<script>" not in html and "&lt;script&gt;" in html
    assert "fallback: attempt 1: not JSON" in html and "1.250 s" in html and "by rules" in html


def test_memory_panel():
    html = panels.memory_html(RECORD)
    assert 'id="robonav-memory"' in html and "0.910" in html and "BiTRRT" in html and "4.0 cm" in html
    assert "after RRTConnect (stopped_unsafe)" in html and "s4_seed2" in html and ">3f2a9c1b<" in html
    no_mem = dict(RECORD, decisions=[d for d in RECORD["decisions"] if d["tool"] != "mem"])
    assert "did not consult memory" in panels.memory_html(no_mem)
    empty = dict(RECORD, decisions=[{"step": 1, "tool": "mem", "output": {"hits": []}}])
    assert "no hit" in panels.memory_html(empty)


def test_text_is_capped_and_escaped():
    long = "x" * 10_000 + "\n\x1b[31m"
    out = panels.esc(long)
    assert len(out) <= panels.MAX_TEXT and "\n" not in out and "\x1b" not in panels.esc("a\x1b[31mb")
    assert panels.esc('<b a="1">') == "&lt;b a=&quot;1&quot;&gt;"
    assert "<br>" in panels.log_html(["step 0: env", "step 1: plan <x>"]) and "&lt;x&gt;" in panels.log_html(["<x>"])
