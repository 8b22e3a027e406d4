"""The llamacpp backend: the shipped Gemma 3 270M GGUF, in process, grammar-constrained."""

from __future__ import annotations

import pytest
from agent_helpers import FLOOR, PLANNERS, ctx_for, make_report, state_with

pytest.importorskip("llama_cpp", reason="the llm extra (llama-cpp-python) is not installed")

from robonav.agent.backends.grammar import decision_grammar  # noqa: E402
from robonav.agent.decision import allowed_actions, check_decision, parse_json_object  # noqa: E402
from robonav.agent.loop import Decider  # noqa: E402
from robonav.agent.state import StepRecord  # noqa: E402


@pytest.fixture(scope="module")
def backend():
    from robonav.agent.backends.llamacpp_backend import LlamaCppBackend

    return LlamaCppBackend(timeout_s=60)


def test_grammar_compiles_for_every_action_set():
    import llama_cpp

    for allowed in [("env",), ("mem",), ("plan",), ("env", "abort"), ("plan", "abort"), ("done",), ("mem", "plan")]:
        llama_cpp.LlamaGrammar.from_string(decision_grammar(allowed, PLANNERS), verbose=False)


def test_decider_with_the_small_model_yields_a_checked_decision(backend):
    st = state_with(make_report(9, 0.03))
    st.mem_since_env = True
    dec = Decider(backend, PLANNERS, timeout_s=60)
    rec = StepRecord(step=0, tool="?")
    d = dec.decide(st, ctx_for(st), rec)
    # whatever the model says, what comes out is valid here (the model's, or the rules' on fallback)
    check_decision({"action": d.action, "planner": d.planner, "velocity": d.velocity_scale,
                    "safety_margin_m": d.safety_margin_m}, ctx_for(st))
    assert rec.decided_by in ("llm", "fallback") and rec.raw and rec.raw[0]
    assert d.action == "plan" and d.safety_margin_m >= FLOOR
    # the grammar held: the raw reply is one JSON object with an allowed action and a registered planner
    obj = parse_json_object(rec.raw[0])
    assert obj["action"] in allowed_actions(ctx_for(st))
    if obj["action"] == "plan":
        assert obj["planner"] in PLANNERS and 0.05 <= float(obj["velocity"]) <= 1.0


TEARDOWN = r"""
import robonav.agent.runner  # the modules a run loads
from robonav.agent.backends import make_backend
b = make_backend("llamacpp")
c = b.complete([{"role": "user", "content": "Reply with {}"}], space=None, timeout_s=300, grammar_text='root ::= "{}"')
print(repr(c.text))
b.close()
"""


def test_a_process_that_used_the_model_exits_quietly():
    """Every ``--agent llamacpp`` run used to end with "Exception ignored in Llama.__del__ ... TypeError"
    (the model left to its destructor at interpreter exit); the models are freed explicitly now."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-c", TEARDOWN], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "'{}'" in p.stdout, p.stderr
    assert "Exception ignored" not in p.stderr and "Traceback" not in p.stderr, p.stderr
