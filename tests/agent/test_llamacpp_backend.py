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

    for style in ("full", "compact"):
        for allowed in [("env",), ("mem",), ("plan",), ("env", "abort"), ("plan", "abort"), ("done",), ("mem", "plan")]:
            llama_cpp.LlamaGrammar.from_string(decision_grammar(allowed, PLANNERS, style=style), verbose=False)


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


def test_compact_prompt_is_short_in_the_models_tokens(backend):
    """The compact prompt of a dense scene with failures and memory fits in a few hundred tokens
    (the full one is about 1,100): prompt evaluation is most of a small model's latency."""
    from robonav.agent.backends.llamacpp_backend import gemma_prompt, load_model
    from robonav.agent.prompts import compact_decision_messages
    from robonav.memory.entry import Attempt

    st = state_with(make_report(11, 0.03))
    for k, p in enumerate(("RRTConnect", "BiTRRT", "PRM")):
        st.attempts.append(Attempt(planner=p, velocity_scale=0.4, safety_margin_m=0.03 + 0.01 * k, status="refused",
                                   kind="no_plan"))
    llm = load_model(backend.path, backend.n_ctx, backend.n_threads)
    n = len(llm.tokenize(gemma_prompt(compact_decision_messages(st, ("plan", "abort"), True)).encode()))
    assert n <= 300, n


def test_field_by_field_decoding_gives_a_checked_decision(backend):
    assert backend.prompt_style == "compact"
    st = state_with(make_report(6, 0.08))
    st.mem_since_env = True
    ctx = ctx_for(st)
    dec = Decider(backend, PLANNERS, timeout_s=120)
    rec = StepRecord(step=0, tool="?")
    d = dec.decide(st, ctx, rec)
    obj = parse_json_object(rec.raw[0])                  # the assembled reply is one JSON object
    assert set(obj) == {"action", "planner", "velocity", "safety_margin_m", "reasoning"} or set(obj) == {"action", "reasoning"}
    assert obj["action"] in allowed_actions(ctx) and rec.decided_by in ("llm", "fallback")
    if obj["action"] == "plan":
        assert obj["planner"] in PLANNERS and 0.05 <= obj["velocity"] <= 1.0 and 0.02 <= obj["safety_margin_m"] <= 0.10
    assert d.action in allowed_actions(ctx)


def test_field_by_field_decoding_never_offers_a_plan_that_already_failed(backend):
    """With every plan of the space failed but one, the model can only say that one (the guardrails
    would refuse the others and cost a retry)."""
    from robonav.agent.backends import DecisionSpace
    from robonav.agent.backends.grammar import margin_literals, velocity_literals
    from robonav.agent.prompts import compact_decision_messages

    st = state_with(make_report(5, 0.05))
    st.mem_since_env = True
    vels, margins = velocity_literals(), margin_literals()
    keep = (PLANNERS[-1], vels[len(vels) // 2], margins[-1])
    failed = frozenset((p, round(float(v), 4), round(float(m), 4)) for p in PLANNERS for v in vels for m in margins
                       if (p, v, m) != keep)
    space = DecisionSpace(("plan",), tuple(PLANNERS), failed=failed)
    c = backend.complete(compact_decision_messages(st, ("plan",), True), space=space, timeout_s=60)
    obj = parse_json_object(c.text)
    assert (obj["planner"], float(obj["velocity"]), float(obj["safety_margin_m"])) == (
        keep[0], float(keep[1]), float(keep[2]))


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
