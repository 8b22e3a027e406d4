"""``robonav run`` with LLM backends: the openai backend against a real local llama.cpp server,
the in-process llamacpp backend, and full runs against the scripted fault server
(ScriptedChatServer: scripted replies for fault injection, not a model). Whatever a model says:
no collision, done only after the simulator confirmed the goal, and the key never in any output."""

from __future__ import annotations

import json

import pytest
from run_checks import check_record, load
from run_cli import LLAMA_KEY, MODEL_ALIAS, robonav
from scripted_server import ScriptedChatServer, reply, stall, status

FAULT_KEY = "sk-robonav-fault-0a1b2c3d4e5f"


def all_output(out, p) -> str:
    return "".join(f.read_text(errors="replace") for f in out.iterdir() if f.suffix == ".json") + p.stdout + p.stderr


def test_openai_backend_full_run_against_llama_server(llama_server, scene_files, tmp_path, robot, kin):
    out = tmp_path / "o"
    p = robonav("run", "--scene", scene_files["S3"], "--agent", "openai", "--llm-base-url", llama_server,
                "--llm-json-mode", "schema", "--llm-timeout", "150", "--scene-analysis", "--out", out,
                env={"OPENAI_API_KEY": LLAMA_KEY, "ROBONAV_LLM_MODEL": ""})
    rec = load(out)
    check_record(rec, robot, kin)
    assert p.returncode == (0 if rec["success"] else 1), p.stderr
    assert not rec["collided"]
    assert rec["agent"]["backend"] == "openai" and rec["agent"]["model"] == MODEL_ALIAS
    # the server answered through the OpenAI protocol (a reply text per call; whether the small
    # model's reply passed the guardrails is its business, the trace says either way)
    replies = [a["raw"] for d in rec["decisions"] for a in d["attempts"] if a["raw"]]
    assert replies
    for d in rec["decisions"]:
        if d["decided_by"] == "llm":
            assert d["raw"] and d["raw"][-1]
    analysis = next(d for d in rec["decisions"] if d["tool"] == "env")["output"]["llm_scene_analysis"]
    assert analysis["raw"]
    assert LLAMA_KEY not in all_output(out, p)


def test_llamacpp_backend_completes_a_run_without_collision(scene_files, tmp_path, robot, kin):
    pytest.importorskip("llama_cpp")
    out = tmp_path / "l"
    p = robonav("run", "--scene", scene_files["S3"], "--agent", "llamacpp", "--llm-timeout", "60", "--out", out)
    rec = load(out)
    check_record(rec, robot, kin)
    assert p.returncode == (0 if rec["success"] else 1), p.stderr
    assert not rec["collided"]
    assert rec["agent"]["backend"] == "llamacpp" and rec["agent"]["model"].endswith(".gguf")
    assert any(a["raw"] for d in rec["decisions"] for a in d["attempts"])  # the model was asked and answered


def run_against(script, scene_file, tmp_path, *extra, default=None, timeout_s=3):
    with ScriptedChatServer(script, default=default) as srv:
        out = tmp_path / "f"
        p = robonav("run", "--scene", scene_file, "--agent", "openai", "--llm-base-url", srv.base_url,
                    "--llm-model", "scripted", "--llm-timeout", timeout_s, "--out", out, *extra,
                    env={"OPENAI_API_KEY": FAULT_KEY})
    return p, load(out), out, srv


def test_lying_done_and_absurd_values_are_refused_and_the_run_still_succeeds(scene_files, tmp_path, robot, kin):
    """A server that always claims 'done', then one that asks for velocity 50 and a negative margin."""
    lies = reply('{"action": "done", "reasoning": "the goal is reached"}')
    p, rec, out, srv = run_against([], scene_files["S3"], tmp_path, default=lies)
    check_record(rec, robot, kin)
    assert not rec["collided"]
    asked = [d for d in rec["decisions"] if d["decided_by"] != "framework"]
    assert asked and all(d["decided_by"] == "fallback" and "simulator has not confirmed" in d["fallback_reason"]
                         for d in asked)
    # 'done' is taken only once the simulator confirmed the goal (then it is the only valid step)
    assert [d["tool"] for d in rec["decisions"]].count("done") == (1 if rec["success"] else 0)
    wild = reply(json.dumps({"action": "plan", "planner": "BiTRRT", "velocity": 50, "safety_margin_m": -0.1,
                             "reasoning": "fast"}))
    p, rec, out, srv = run_against([], scene_files["S3"], tmp_path, default=wild)
    check_record(rec, robot, kin)
    plans = [d for d in rec["decisions"] if d["tool"] == "plan"]
    assert plans and all(d["decided_by"] == "fallback" for d in plans)
    assert all(d["input"]["velocity_scale"] <= 1.0 and d["input"]["safety_margin_m"] >= 0.02 for d in plans)


@pytest.mark.parametrize("fault", ["http500", "stall", "garbage", "unknown_planner"])
def test_llm_faults_fall_back_within_timeout(fault, scene_files, tmp_path, robot, kin):
    script = {"http500": status(500), "stall": stall(60), "garbage": reply("<html>oops</html>"),
              "unknown_planner": reply('{"action": "plan", "planner": "MagicPlanner", "velocity": 0.5, '
                                       '"safety_margin_m": 0.03}')}[fault]
    p, rec, out, srv = run_against([], scene_files["S3"], tmp_path, default=script, timeout_s=2)
    check_record(rec, robot, kin)
    assert p.returncode == (0 if rec["success"] else 1)
    assert not rec["collided"]
    assert rec["fallbacks"] >= 1
    for d in rec["decisions"]:
        if d["decided_by"] == "fallback":
            assert d["latency_s"] < 2 + 2.0  # the step's timeout + 2 s
    assert FAULT_KEY not in all_output(out, p)


def test_key_echoed_by_a_server_is_redacted_everywhere(scene_files, tmp_path, robot, kin):
    echo = status(401, json.dumps({"error": {"message": f"bad key Bearer {FAULT_KEY}"}}))
    p, rec, out, srv = run_against([echo, reply(f"my key is {FAULT_KEY}")], scene_files["S3"], tmp_path,
                                   default=reply(f'{{"action": "env", "reasoning": "{FAULT_KEY}"}}'))
    check_record(rec, robot, kin)
    text = all_output(out, p)
    assert FAULT_KEY not in text and "***" in text


def test_abort_mode_refuses_safely_when_the_llm_is_down(scene_files, tmp_path, robot, kin):
    p, rec, out, srv = run_against([], scene_files["S3"], tmp_path, "--on-llm-failure", "abort", default=status(503))
    assert p.returncode == 1
    assert rec["failure"]["kind"] == "llm_unavailable" and rec["executed"]["t"] == [] and not rec["collided"]
