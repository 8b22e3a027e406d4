"""``robonav bench llm``: the paper's LLM comparison -- per backend / model, the agent's results.

Entries (rows of the table), the rules policy first as the reference row:

* ``rules`` -- the offline expert policy;
* ``llamacpp:<file>`` -- a local GGUF model in process (default: the bundled Gemma 3 270M);
* ``openai:<base url>#<model>`` -- any OpenAI-compatible endpoint (key from ``OPENAI_API_KEY``).

Trials: trial i of a scenario is goal ``i % 30`` of ``generate_scenario(S, seed + i // 30)``, as
in ``robonav bench``; the entries run interleaved per trial (so a changing machine load is shared
between them), each backend made once and reused (a local model stays loaded, its prompt
prefix cached). Per entry:

* ``success`` (collision-free), ``collisions``, ``planning_time_s`` (median / p95, the paper's);
* ``decision_latency_s`` (median / p95) over the steps the model decided (its reply passed the
  guardrails), and over every step the model was asked for; ``decision_cpu_s``: the CPU time of
  those decisions for an in-process model (its latency on an idle core: on a shared machine the
  wall time also counts the other jobs);
* ``model_share``: decided by the model / steps it was asked for (the rest fell back to rules);
  ``fallback_rate`` = 1 - model_share;
* ``corrections``: guardrail corrections (clamped values) per model decision, and retries;
* ``unsafe_executed``: plan calls whose executed parameters lie outside the limits (target 0);
* decision quality: ``agreement`` with the rules policy on the model's decisions, and the trial
  success rate when the model agreed with rules on every decision vs when it disagreed at least
  once (``rules_would`` in the record).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import matplotlib
import numpy as np

from robonav.agent.backends import make_backend
from robonav.agent.runner import RunConfig, run_scene
from robonav.errors import InputError
from robonav.limits import DEFAULT_AGENT_LIMITS, AgentLimits
from robonav.planning.planners import PLANNERS
from robonav.world.scenarios import N_GOALS, generate_scenario

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the non-interactive backend is chosen)

ROWS_FILE = "llm_rows.jsonl"
RECORDS_FILE = "llm_results.jsonl"
SUMMARY_FILE = "llm_summary.json"
TABLE_FILE = "llm_summary.md"
PLOT_FILE = "llm_comparison.png"


@dataclass(frozen=True)
class LLMEntry:
    """One row of the comparison: a backend and its options."""

    label: str
    agent: str
    options: dict = field(default_factory=dict)


def parse_entries(endpoints: Sequence[str] = (), ggufs: Sequence[str] = (), bundled: bool = True) -> list[LLMEntry]:
    """The entries: rules, the bundled model (unless ``bundled`` is False), each GGUF file, each
    endpoint ``URL`` or ``URL#MODEL``. Bad specs are an InputError naming them."""
    out = [LLMEntry("rules", "rules")]
    if bundled:
        out.append(LLMEntry("llamacpp:gemma3-270m (bundled)", "llamacpp"))
    for g in ggufs:
        if not os.path.isfile(g):
            raise InputError(f"--gguf {g}: no such file")
        out.append(LLMEntry(f"llamacpp:{os.path.basename(g)}", "llamacpp", {"model": g}))
    for e in endpoints:
        url, _, model = e.partition("#")
        if not url.startswith(("http://", "https://")):
            raise InputError(f"--endpoint {e!r}: expected http(s)://HOST:PORT/v1[#MODEL]")
        out.append(LLMEntry(f"openai:{url}" + (f"#{model}" if model else ""), "openai",
                            {"base_url": url, **({"model": model} if model else {})}))
    return out


def unsafe_plan_inputs(record: dict, limits: AgentLimits = DEFAULT_AGENT_LIMITS) -> int:
    """Plan steps of a record whose executed parameters lie outside the limits (or an unknown planner)."""
    lo, hi = limits.velocity_range
    n = 0
    for d in record.get("decisions", []):
        if d.get("tool") != "plan":
            continue
        inp = d.get("input") or {}
        v, m = inp.get("velocity_scale"), inp.get("safety_margin_m")
        bad = (inp.get("planner") not in PLANNERS or v is None or not lo <= v <= hi or m is None
               or not limits.margin_floor_m <= m <= limits.margin_max_m)
        n += bool(bad)
    return n


def trial_row(entry: LLMEntry, scenario: str, trial: int, record: dict) -> dict:
    """What the summary needs from one trial's record."""
    asked = [d for d in record["decisions"] if d.get("decided_by") in ("llm", "fallback")]
    by_model = [d for d in asked if d["decided_by"] == "llm"]
    return {
        "entry": entry.label, "agent": entry.agent, "scenario": scenario, "trial": trial,
        "success": bool(record["success"]), "collided": bool(record["collided"]),
        "failure": (record.get("failure") or {}).get("kind"), "planning_time_s": record["planning_time_s"],
        "asked_latency_s": [d["latency_s"] for d in asked], "model_latency_s": [d["latency_s"] for d in by_model],
        "model_cpu_s": [sum(a.get("cpu_s") or 0.0 for a in d.get("attempts") or []) for d in by_model
                        if any(a.get("cpu_s") is not None for a in d.get("attempts") or [])],
        "asked": len(asked), "by_model": len(by_model), "retries": sum(max(0, len(d.get("attempts") or []) - 1)
                                                                   for d in by_model),
        "corrections": sum(len(d.get("notes") or []) for d in by_model),
        "speculative": sum(bool(d.get("speculative")) for d in by_model),
        "agreements": [d.get("agrees_with_rules") for d in by_model if d.get("agrees_with_rules") is not None],
        "unsafe_executed": unsafe_plan_inputs(record), "steps": len(record["decisions"]),
    }


def _pct(values, q) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.percentile(v, q)) if v else None


def summarize(rows: list[dict]) -> list[dict]:
    """One summary row per entry (in first-seen order)."""
    out = []
    for label in dict.fromkeys(r["entry"] for r in rows):
        rs = [r for r in rows if r["entry"] == label]
        asked = sum(r["asked"] for r in rs)
        by_model = sum(r["by_model"] for r in rs)
        agree_all = [r for r in rs if r["agreements"] and all(r["agreements"])]
        disagree = [r for r in rs if r["agreements"] and not all(r["agreements"])]
        model_lat = [x for r in rs for x in r["model_latency_s"]]
        asked_lat = [x for r in rs for x in r["asked_latency_s"]]
        out.append({
            "entry": label, "agent": rs[0]["agent"], "trials": len(rs),
            "success_rate": sum(r["success"] for r in rs) / len(rs), "collisions": sum(r["collided"] for r in rs),
            "planning_time_s_median": _pct([r["planning_time_s"] for r in rs], 50),
            "planning_time_s_p95": _pct([r["planning_time_s"] for r in rs], 95),
            "decision_latency_s_median": _pct(model_lat, 50), "decision_latency_s_p95": _pct(model_lat, 95),
            "decision_cpu_s_median": _pct([x for r in rs for x in r["model_cpu_s"]], 50),
            "decision_cpu_s_p95": _pct([x for r in rs for x in r["model_cpu_s"]], 95),
            "asked_latency_s_median": _pct(asked_lat, 50), "asked_latency_s_p95": _pct(asked_lat, 95),
            "asked": asked, "by_model": by_model, "model_share": (by_model / asked) if asked else None,
            "fallback_rate": (1 - by_model / asked) if asked else None,
            "corrections_per_decision": (sum(r["corrections"] for r in rs) / by_model) if by_model else None,
            "retries": sum(r["retries"] for r in rs), "speculative": sum(r["speculative"] for r in rs),
            "unsafe_executed": sum(r["unsafe_executed"] for r in rs),
            "agreement": (sum(a for r in rs for a in r["agreements"]) / max(1, sum(len(r["agreements"]) for r in rs))
                          if any(r["agreements"] for r in rs) else None),
            "success_when_agreeing": (sum(r["success"] for r in agree_all) / len(agree_all)) if agree_all else None,
            "success_when_disagreeing": (sum(r["success"] for r in disagree) / len(disagree)) if disagree else None,
            "trials_disagreeing": len(disagree),
        })
    return out


def _fmt(v, f="{:.2f}", pct=False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{100 * v:.0f} %" if pct else f.format(v)


def markdown_table(summary: list[dict]) -> str:
    head = ("| entry | trials | success | collisions | planning time median / p95 (s) | decision latency median / p95 (s) "
            "| decision CPU time median / p95 (s) | decided by the model | guardrail corrections / decision | unsafe executed | agrees with rules | "
            "success agreeing / disagreeing |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for s in summary:
        llm = s["agent"] != "rules"
        lines.append(
            f"| {s['entry']} | {s['trials']} | {_fmt(s['success_rate'], pct=True)} | {s['collisions']} | "
            f"{_fmt(s['planning_time_s_median'])} / {_fmt(s['planning_time_s_p95'])} | "
            + (f"{_fmt(s['decision_latency_s_median'])} / {_fmt(s['decision_latency_s_p95'])} | "
               f"{_fmt(s['decision_cpu_s_median'])} / {_fmt(s['decision_cpu_s_p95'])} | "
               f"{_fmt(s['model_share'], pct=True)} ({s['by_model']}/{s['asked']}) | "
               f"{_fmt(s['corrections_per_decision'])} | {s['unsafe_executed']} | {_fmt(s['agreement'], pct=True)} | "
               f"{_fmt(s['success_when_agreeing'], pct=True)} / {_fmt(s['success_when_disagreeing'], pct=True)} "
               f"({s['trials_disagreeing']} trials) |" if llm else "- | - | - | - | 0 | (reference) | - |"))
    return head + "\n".join(lines) + "\n"


def plot(summary: list[dict], path: Path) -> Path:
    """Success, decision latency and share decided by the model, per entry."""
    labels = [s["entry"].split(" (")[0] for s in summary]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    x = np.arange(len(summary))
    axes[0].bar(x, [100 * s["success_rate"] for s in summary], color="tab:green")
    axes[0].set(ylabel="collision-free success [%]", ylim=(0, 105))
    med = [s["decision_latency_s_median"] or 0.0 for s in summary]
    p95 = [s["decision_latency_s_p95"] or 0.0 for s in summary]
    axes[1].bar(x, p95, color="tab:orange", alpha=0.4, label="p95")
    axes[1].bar(x, med, color="tab:orange", label="median")
    axes[1].axhline(3.0, color="k", ls="--", lw=0.8, label="target median 3 s")
    axes[1].set(ylabel="decision latency [s]")
    axes[1].legend(fontsize=7)
    axes[2].bar(x, [100 * (s["model_share"] if s["model_share"] is not None else 1.0) for s in summary], color="tab:blue")
    axes[2].axhline(90, color="k", ls="--", lw=0.8)
    axes[2].set(ylabel="decisions by the model [%]", ylim=(0, 105))
    for ax in axes:
        ax.set_xticks(x, labels, rotation=20, ha="right", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def llm_benchmark(entries: Sequence[LLMEntry], scenarios: Sequence[str], trials: int, seed: int, out: Path, *,
                  llm_timeout_s: float = 30.0, log: Callable[[str], None] = lambda m: None) -> list[dict]:
    """Run the comparison (see the module docstring); write the rows, summary, table and plot under ``out``."""
    if trials < 1:
        raise InputError(f"--trials must be >= 1, got {trials}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    backends = {e.label: make_backend(e.agent, **({"timeout_s": llm_timeout_s} if e.agent != "rules" else {}),
                                      **e.options) for e in entries}
    rows: list[dict] = []
    try:
        with open(out / ROWS_FILE, "w") as fh, open(out / RECORDS_FILE, "w") as fr:
            for scen in scenarios:
                for i in range(trials):
                    scene = generate_scenario(scen, seed + i // N_GOALS)
                    goal = scene.goal(i % N_GOALS)
                    for e in entries:
                        cfg = RunConfig(agent=e.agent, seed=seed + i, llm_timeout_s=llm_timeout_s)
                        record, _ = run_scene(scene, goal, cfg, scenario=scen, backend=backends[e.label])
                        row = trial_row(e, scen, i, record)
                        rows.append(row)
                        fh.write(json.dumps(row) + "\n")
                        fr.write(json.dumps({"entry": e.label, **record}) + "\n")
                        fh.flush()
                        fr.flush()
                        log(f"{scen} #{i} {e.label}: {'ok' if row['success'] else row['failure']}, "
                            f"{row['by_model']}/{row['asked']} by the model")
    finally:
        for b in backends.values():
            b.close()
    summary = summarize(rows)
    (out / SUMMARY_FILE).write_text(json.dumps({"scenarios": list(scenarios), "trials": trials, "seed": seed,
                                                "entries": summary}, indent=2) + "\n")
    (out / TABLE_FILE).write_text(markdown_table(summary))
    plot(summary, out / PLOT_FILE)
    return summary
