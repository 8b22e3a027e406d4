"""A full ``robonav run`` against a hostile server (ScriptedChatServer: scripted replies for fault
injection, not a model): a 20 MB reply, control sequences in replies and errors, a server echoing
the key where the length limits cut. The run ends normally without contact; result.json stays
small; no piece of the key and no control sequence reaches result.json, stdout or stderr."""

from __future__ import annotations

import json

from run_checks import check_record, load
from run_cli import robonav
from scripted_server import ScriptedChatServer, reply, status

KEY = "sk-0123456789abcd"
EVIL = "\x1b[2J\x1b]0;owned\x07\x1b[31m"


def test_a_hostile_server_cannot_flood_leak_or_write_to_the_terminal(scene_files, tmp_path, robot, kin):
    plan = {"action": "plan", "planner": "BiTRRT", "velocity": 0.5, "safety_margin_m": 0.04}
    script = [
        reply(json.dumps({"action": "env", "reasoning": "z" * 20_000_000})),                      # 20 MB
        status(401, json.dumps({"error": {"message": "e" * 175 + " Bearer " + KEY + EVIL}})),     # key at the 200 cut
        reply(json.dumps(dict(plan, reasoning="r" * 490 + KEY + EVIL))),                          # key at the 500 cut
    ]
    with ScriptedChatServer(script, default=reply(json.dumps(dict(plan, reasoning=EVIL + "ok")))) as srv:
        out = tmp_path / "o"
        p = robonav("run", "--scene", scene_files["S3"], "--agent", "openai", "--llm-base-url", srv.base_url,
                    "--llm-model", "scripted", "--llm-timeout", "5", "--out", out, env={"OPENAI_API_KEY": KEY})
    rec = load(out)
    check_record(rec, robot, kin)
    assert p.returncode == (0 if rec["success"] else 1) and not rec["collided"], p.stderr
    assert (out / "result.json").stat().st_size < 2_000_000        # a 20 MB reply made a 77 MB file
    text = (out / "result.json").read_text() + p.stdout + p.stderr
    assert not [KEY[i:i + 6] for i in range(len(KEY) - 5) if KEY[i:i + 6] in text]
    assert "\x1b" not in p.stdout + p.stderr and "\x07" not in p.stdout + p.stderr
    assert "Traceback" not in p.stderr
