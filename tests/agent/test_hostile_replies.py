"""Hostile LLM replies and server errors (issue 15, items 5-6), through the openai backend against
the scripted fault server (ScriptedChatServer: scripted replies for fault injection, not a model):
no piece of the API key is ever recorded, even where a length limit cuts through it; what a
reply puts in the record is capped; control sequences never survive into recorded or printed text."""

from __future__ import annotations

import json

import pytest
from agent_helpers import PLANNERS, ctx_for
from scripted_server import ScriptedChatServer, reply, status

from robonav.agent.backends.openai_backend import OpenAIBackend
from robonav.agent.decision import RAW_MAX_CHARS, REASONING_MAX_CHARS, REPLY_MAX_CHARS
from robonav.agent.loop import Decider
from robonav.agent.state import StepRecord
from robonav.text import MIN_SECRET_FRAGMENT, redact

KEY = "sk-0123456789abcd"          # 17 characters, as in the report (16 of them had leaked)
TIMEOUT_S = 3.0


def plan(reasoning: str) -> str:
    return json.dumps({"action": "plan", "planner": "BiTRRT", "velocity": 0.4, "safety_margin_m": 0.04,
                       "reasoning": reasoning})


def decide(script, sparse_state):
    with ScriptedChatServer(script) as srv:
        be = OpenAIBackend(base_url=srv.base_url, api_key=KEY, model="scripted", timeout_s=TIMEOUT_S)
        dec = Decider(be, PLANNERS, timeout_s=TIMEOUT_S)
        rec = StepRecord(step=0, tool="?")
        d = dec.decide(sparse_state, ctx_for(sparse_state), rec)
    return d, rec, json.dumps(rec.to_json()) + d.reasoning


def key_fragments(text: str, key: str = KEY) -> list[str]:
    """Pieces of the key of ``MIN_SECRET_FRAGMENT`` characters that appear in ``text``."""
    n = MIN_SECRET_FRAGMENT
    return [key[i:i + n] for i in range(len(key) - n + 1) if key[i:i + n] in text]


@pytest.mark.parametrize("shift", [1, 6, 12, 16])
def test_a_key_cut_by_the_reasoning_limit_is_redacted(sparse_state, shift):
    """The reasoning was cut to 500 characters before the key was redacted: a key ending past
    the cut survived as a prefix."""
    text = "r" * (REASONING_MAX_CHARS - len(KEY) + shift) + KEY + " and more"
    d, rec, dumped = decide([reply(plan(text))], sparse_state)
    assert rec.decided_by == "llm" and d.planner == "BiTRRT"
    assert len(d.reasoning) <= REASONING_MAX_CHARS
    assert key_fragments(dumped) == [], dumped[-800:]


@pytest.mark.parametrize("pad", range(150, 200, 6))
def test_a_key_cut_by_the_error_limit_is_redacted(sparse_state, pad):
    """Errors were cut to 200 characters before redaction: a server echoing the key near the cut leaked it."""
    body = json.dumps({"error": {"message": "e" * pad + " Bearer " + KEY}})
    d, rec, dumped = decide([status(401, body)] * 2, sparse_state)
    assert rec.decided_by == "fallback" and rec.fallback_reason
    assert key_fragments(dumped) == [], dumped


def test_redact_removes_prefixes_and_suffixes_of_the_key():
    assert redact("x " + KEY[:9], [KEY]) == "x ***"
    assert redact(KEY[-7:] + " y", [KEY]) == "*** y"
    assert redact({"a": [KEY, "sk-0"]}, [KEY]) == {"a": ["***", "sk-0"]}   # below the fragment length: kept


def test_a_20_mb_reply_is_refused_unread_and_not_stored(sparse_state):
    huge = plan("z" * 20_000_000)
    d, rec, dumped = decide([reply(huge)] * 2, sparse_state)
    assert rec.decided_by == "fallback" and "refused unread" in rec.fallback_reason
    assert all(len(a["raw"]) < RAW_MAX_CHARS + 100 for a in rec.attempts)
    assert "more characters cut" in rec.attempts[0]["raw"]
    assert len(dumped) < 20_000                 # it made a 77 MB result.json


def test_a_long_reply_within_the_limit_is_read_but_stored_capped(sparse_state):
    text = plan("w" * (REPLY_MAX_CHARS // 2))
    d, rec, _ = decide([reply(text)], sparse_state)
    assert rec.decided_by == "llm" and len(d.reasoning) == REASONING_MAX_CHARS
    assert len(rec.raw[0]) < RAW_MAX_CHARS + 100


def test_terminal_control_sequences_never_reach_the_record(sparse_state):
    evil = "\x1b[2J\x1b[31mred\x07 bell \x1b]0;owned\x07 \x9b1m end"
    d, rec, _ = decide([reply(plan(evil))], sparse_state)
    assert rec.decided_by == "llm"
    s = d.reasoning
    assert s.isprintable() and "[31m" not in s and "owned" not in s and "red" in s and "end" in s
    d, rec, _ = decide([status(500, json.dumps({"error": {"message": evil}}))] * 2, sparse_state)
    assert rec.fallback_reason.isprintable() and "\x1b" not in json.dumps(rec.attempts)
