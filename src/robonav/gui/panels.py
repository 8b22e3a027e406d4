"""Text of the GUI's panels from a run record (``robonav-result/1``, shared/interfaces.md s.3):
result metrics, the agent's decision trace and the memory hits, as HTML / markdown strings.

Pure functions of the record (no viser), so they are tested without a browser. Everything that
comes from the record is escaped: labels and LLM text are data, never markup.
"""

from __future__ import annotations

import html
import math
from typing import Any

MAX_TEXT = 220
#: The LLM raw reply shown per decision is cut to this many characters (the record keeps more).
RAW_CHARS = 400


def esc(value: Any, limit: int = MAX_TEXT) -> str:
    """HTML-escaped, single-line, length-capped text of ``value``."""
    s = "" if value is None else str(value)
    s = " ".join("".join(ch if ch.isprintable() else " " for ch in s).split())
    if len(s) > limit:
        s = s[: limit - 1] + "\u2026"
    return html.escape(s, quote=True)


def fmt_num(value: Any, unit: str = "", scale: float = 1.0, digits: int = 3) -> str:
    if value is None or isinstance(value, bool):
        return "\u2013" if value is None else str(value)
    try:
        v = float(value) * scale
    except (TypeError, ValueError):
        return esc(value)
    if not math.isfinite(v):
        return "\u2013"
    return f"{v:.{digits}f}{(' ' + unit) if unit else ''}"


def yes_no(value: Any) -> str:
    return "\u2013" if value is None else ("yes" if value else "no")


def _get(d: Any, *keys: str, default=None):
    """First present key of a dict (``None`` if ``d`` is not a dict)."""
    if not isinstance(d, dict):
        return default
    for k in keys:
        if k in d and d[k] is not None:
            return d[k]
    return default


_TABLE_STYLE = ("width:100%;border-collapse:collapse;font-size:0.78em;line-height:1.25;")
_CELL = "padding:2px 4px;border-bottom:1px solid rgba(128,128,128,0.25);vertical-align:top;text-align:left;"


def html_table(header: list[str], rows: list[list[str]], element_id: str | None = None) -> str:
    """A compact HTML table; cells must already be escaped."""
    ident = f' id="{element_id}"' if element_id else ""
    head = "".join(f'<th style="{_CELL}">{h}</th>' for h in header)
    body = "".join("<tr>" + "".join(f'<td style="{_CELL}">{c}</td>' for c in r) + "</tr>" for r in rows)
    return f'<table{ident} style="{_TABLE_STYLE}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


# ----------------------------------------------------------------------------------- result


def result_headline(record: dict | None) -> tuple[str, str]:
    """(text, colour) of the one-line verdict: ``Result: SUCCESS`` / ``Result: FAILED (kind)``."""
    if record is None:
        return "No run yet", "#666666"
    if record.get("success"):
        return "Result: SUCCESS", "#1a7f37"
    failure = record.get("failure") or {}
    kind = failure.get("kind") if isinstance(failure, dict) else None
    if record.get("collided"):
        return "Result: COLLISION" + (f" ({kind})" if kind else ""), "#cf222e"
    return "Result: FAILED" + (f" ({kind})" if kind else ""), "#bc4c00"


def result_html(record: dict | None, wall_time_s: float | None = None) -> str:
    """The result panel: verdict, metrics and the failure message, if any."""
    text, colour = result_headline(record)
    head = (f'<div id="robonav-result" data-success="{str(bool(record and record.get("success"))).lower()}" '
            f'style="font-weight:700;font-size:1.05em;color:{colour};margin:2px 0 6px 0">{esc(text)}</div>')
    if record is None:
        return head + '<div style="font-size:0.8em;color:#666">Set a goal and press <b>Plan &amp; execute</b>.</div>'
    planners = record.get("planner_used") or []
    agent = record.get("agent") or {}
    goal = ", ".join(fmt_num(v, digits=3) for v in (record.get("goal") or []))
    agent_text = f"{agent.get('backend', '?')}" + (f" ({agent.get('model')})" if agent.get("model") else "")
    rows = [
        ["success", yes_no(record.get("success"))],
        ["collided", yes_no(record.get("collided"))],
        ["reached error", fmt_num(record.get("reached_error_m"), "mm", 1000.0, 1)],
        ["min clearance", fmt_num(record.get("min_clearance_m"), "mm", 1000.0, 1)],
        ["planning time", fmt_num(record.get("planning_time_s"), "s", 1.0, 3)],
        ["execution time", fmt_num(record.get("execution_time_s"), "s", 1.0, 2)],
        ["traj. points", esc(record.get("trajectory_points"))],
        ["replans", esc(record.get("replans"))],
        ["planners", esc(", ".join(str(p) for p in planners) if planners else "\u2013")],
        ["agent", esc(agent_text, 40)],
    ]
    # two metric/value pairs per line keeps the panel short enough for the plot below it
    pairs = [rows[i] + (rows[i + 1] if i + 1 < len(rows) else ["", ""]) for i in range(0, len(rows), 2)]
    context = f"goal ({goal}) m \u00b7 {record.get('scene')} \u00b7 seed {record.get('seed')}"
    if wall_time_s is not None:
        context += f" \u00b7 {wall_time_s:.1f} s wall time"
    out = (head + f'<div style="font-size:0.75em;color:#555;margin:-4px 0 4px 0">{esc(context, 200)}</div>'
           + html_table(["metric", "value", "metric", "value"], pairs, "robonav-metrics"))
    failure = record.get("failure")
    if isinstance(failure, dict) and failure:
        out += (f'<div style="margin-top:6px;font-size:0.8em;color:#bc4c00"><b>{esc(failure.get("kind"))}</b>: '
                f'{esc(failure.get("message"), 600)}</div>')
    return out


# --------------------------------------------------------------------------- decision trace


def decision_rows(record: dict | None) -> list[dict[str, str]]:
    """One row per agent step: tool, planner, velocity, margin, outcome, reasoning, fallback."""
    rows = []
    for i, d in enumerate((record or {}).get("decisions") or []):
        if not isinstance(d, dict):
            continue
        inp = d.get("input") if isinstance(d.get("input"), dict) else {}
        out = d.get("output") if isinstance(d.get("output"), dict) else {}
        decision = d.get("decision") if isinstance(d.get("decision"), dict) else {}
        planner = _get(inp, "planner") or _get(decision, "planner") or _get(out, "planner")
        velocity = _get(inp, "velocity_scale", "velocity") or _get(decision, "velocity", "velocity_scale")
        margin = _get(inp, "safety_margin_m") or _get(decision, "safety_margin_m")
        outcome = _get(out, "status", "kind")
        if outcome is None and d.get("tool") == "env":
            n = _get(out, "obstacle_count")
            if n is None and isinstance(out.get("objects"), list):
                n = len(out["objects"])
            outcome = f"{n} obstacles" if n is not None else None
            if _get(out, "min_obstacle_distance_m") is not None:
                outcome = f"{outcome or ''}, min dist {fmt_num(out['min_obstacle_distance_m'], 'm', 1.0, 3)}"
        if outcome is None and d.get("tool") == "mem":
            hits = out.get("hits")
            outcome = f"{len(hits)} hits" if isinstance(hits, list) else None
        failure = _get(out, "failure")
        if isinstance(failure, dict) and failure.get("kind"):
            outcome = f"{outcome or ''} ({failure['kind']})"
        reasoning = _get(d, "reasoning") or _get(decision, "reasoning") or _get(inp, "reasoning") or _get(d, "note")
        fallback = _get(d, "fallback_reason", "fallback")
        if isinstance(fallback, bool):
            fallback = "yes" if fallback else None
        latency = _get(d, "latency_s", "decision_latency_s")
        decided_by = _get(d, "decided_by")
        rows.append({
            "step": esc(d.get("step", i)), "tool": esc(d.get("tool")), "planner": esc(planner),
            "velocity": fmt_num(velocity, digits=2) if velocity is not None else "",
            "margin": fmt_num(margin, "cm", 100.0, 1) if margin is not None else "",
            "outcome": esc(outcome), "reasoning": esc(reasoning), "fallback": esc(fallback),
            "latency": fmt_num(latency, "s", 1.0, 3) if latency is not None else "",
            "decided_by": esc(decided_by),
            "notes": esc("; ".join(str(n) for n in d.get("notes") or []) if isinstance(d.get("notes"), list) else ""),
            "raw": esc(str(raw[-1]), RAW_CHARS) if isinstance(raw := d.get("raw"), list) and raw else "",
            "raw_count": str(len(raw)) if isinstance(raw, list) else "0",
        })
    return rows


def decisions_html(record: dict | None) -> str:
    rows = decision_rows(record)
    if not rows:
        return '<div style="font-size:0.8em;color:#666">No decisions yet.</div>'
    table = html_table(["#", "tool", "planner", "vel", "margin", "outcome"],
                       [[r["step"], f"<b>{r['tool']}</b>", r["planner"], r["velocity"], r["margin"], r["outcome"]]
                        for r in rows], "robonav-decisions")
    notes = []
    for r in rows:
        bits = []
        if r["reasoning"]:
            bits.append(r["reasoning"])
        if r["fallback"]:
            bits.append(f'<span style="color:#bc4c00">fallback: {r["fallback"]}</span>')
        if r["notes"]:
            bits.append(f'<span style="color:#0969da">corrections: {r["notes"]}</span>')
        if r["raw"]:
            n = int(r["raw_count"])
            bits.append(f'raw reply{f" ({n} attempts, the last)" if n > 1 else ""}: '
                        f'<code class="robonav-raw" style="font-size:0.95em;white-space:pre-wrap">{r["raw"]}</code>')
        if r["decided_by"] or r["latency"]:
            who = f"by {r['decided_by']}" if r["decided_by"] else ""
            bits.append(f'<span style="color:#666">{" ".join(b for b in (who, r["latency"]) if b)}</span>')
        if bits:
            notes.append(f'<li><b>{r["step"]} {r["tool"]}</b>: ' + " \u00b7 ".join(bits) + "</li>")
    if notes:
        table += ('<ul style="font-size:0.75em;margin:6px 0 0 0;padding-left:14px;line-height:1.3">'
                  + "".join(notes) + "</ul>")
    return table


# ----------------------------------------------------------------------------------- memory


def memory_hits(record: dict | None) -> list[dict]:
    """Every hit of every ``mem`` step (the step number added as ``_step``)."""
    hits = []
    for i, d in enumerate((record or {}).get("decisions") or []):
        if isinstance(d, dict) and d.get("tool") == "mem" and isinstance(d.get("output"), dict):
            for h in d["output"].get("hits") or []:
                if isinstance(h, dict):
                    hits.append({"_step": d.get("step", i), **h})
    return hits


def memory_html(record: dict | None) -> str:
    if record is None:
        return '<div style="font-size:0.8em;color:#666">No run yet.</div>'
    mem_steps = [d for d in record.get("decisions") or [] if isinstance(d, dict) and d.get("tool") == "mem"]
    if not mem_steps:
        return '<div style="font-size:0.8em;color:#666">The agent did not consult memory in this run.</div>'
    hits = memory_hits(record)
    if not hits:
        notes = [esc(_get(d.get("output"), "message", "note", "status")) for d in mem_steps]
        extra = "; ".join(n for n in notes if n)
        return (f'<div style="font-size:0.8em;color:#666">Memory consulted {len(mem_steps)}x: no hit above the '
                f'similarity threshold.{(" " + extra) if extra else ""}</div>')
    rows = []
    for h in hits:
        ctx = h.get("safety_context") if isinstance(h.get("safety_context"), dict) else {}
        failed = [f"{p}" + (f" ({k})" if k else "") for p, k in zip(h.get("failed_planners") or [],
                                                                   list(h.get("failed_kinds") or []) + [None] * 99)]
        recovery = _get(h, "recovery", "recovery_strategy")
        if recovery is None:
            recovery = ("after " + ", ".join(failed)) if failed else "first try"
        ok = h.get("success")
        rows.append([
            esc(h["_step"]), esc(str(_get(h, "id", "entry_id", default=""))[:8]),
            fmt_num(_get(h, "kappa", "similarity", "score"), digits=3),
            esc(_get(h, "scene"), 24), "\u2013" if ok is None else ("ok" if ok else "failed"),
            esc(_get(h, "planner") or _get(ctx, "planner")),
            fmt_num(_get(h, "velocity_scale") or _get(ctx, "velocity_scale", "velocity"), digits=2),
            fmt_num(_get(h, "safety_margin_m") or _get(ctx, "safety_margin_m"), "cm", 100.0, 1),
            esc(recovery, 80),
        ])
    return html_table(["step", "entry", "\u03ba", "scene", "run", "planner", "vel", "margin", "recovery"], rows,
                      "robonav-memory")


def status_html(text: str, kind: str = "info") -> str:
    colour = {"info": "#444", "busy": "#0969da", "ok": "#1a7f37", "error": "#cf222e"}.get(kind, "#444")
    return f'<div id="robonav-status" data-kind="{kind}" style="font-size:0.82em;color:{colour}">{esc(text, 600)}</div>'


def log_html(lines: list[str]) -> str:
    """The agent's live progress lines (escaped), newest last."""
    if not lines:
        return ""
    body = "<br>".join(esc(line, 300) for line in lines)
    return ('<div style="margin-top:8px;font-size:0.72em;color:#444"><b>Agent log</b>'
            f'<div id="robonav-log" style="font-family:monospace;white-space:normal;max-height:220px;overflow-y:auto;'
            f'background:rgba(128,128,128,0.08);padding:4px;border-radius:4px">{body}</div></div>')
