"""``summary.json``, ``summary.md`` and the PNG figures of a bench run.

The markdown reproduces the paper's three tables with our figures beside the paper's.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from robonav.bench import paper
from robonav.bench.metrics import collision_free_success, summarize_all, trial_values

PAPER_METRICS = ("planning_time_s", "execution_time_s", "trajectory_points", "replans")
METRIC_TITLES = {"planning_time_s": "planning time (s)", "execution_time_s": "execution time (s)",
                 "trajectory_points": "trajectory points", "replans": "replans (new planner chosen)"}


def _ms(d: dict | None, digits: int = 2) -> str:
    if not d or d.get("mean") is None:
        return "n/a"
    return f"{d['mean']:.{digits}f} +- {d['std']:.{digits}f}"


def _paper_ms(v: tuple[float, float] | None) -> str:
    return "-" if v is None else f"{v[0]} +- {v[1]}"


def build_summary(records: list[dict], meta: dict) -> dict:
    return {"format": "robonav-bench-summary/1", "meta": meta, "groups": summarize_all(records)}


def summary_markdown(summary: dict) -> str:
    groups = summary["groups"]
    meta = summary.get("meta", {})
    lines = ["# RoboNav-Arm benchmark", ""]
    if meta:
        lines += [f"- {k}: {v}" for k, v in meta.items()] + [""]
    configs = sorted({c for g in groups.values() for c in g})

    lines += ["## Performance per scenario (mean +- std over collision-free successful trials; paper beside)", ""]
    header = "| scenario | configuration | " + " | ".join(f"{METRIC_TITLES[m]} ours | paper" for m in PAPER_METRICS) + " |"
    lines += [header, "|" + "---|" * (2 + 2 * len(PAPER_METRICS))]
    for scen in sorted(groups):
        for config in configs:
            s = groups[scen].get(config)
            if s is None:
                continue
            cells = []
            for m in PAPER_METRICS:
                digits = 3 if m == "planning_time_s" else 2
                cells += [_ms(s["metrics_successful"][m], digits), _paper_ms(paper.PERFORMANCE.get(scen, {}).get(m))]
            lines.append(f"| {scen} | {config} | " + " | ".join(cells) + " |")
    lines += ["", "## Collision-free success rate", ""]
    lines += ["| scenario | configuration | trials | successful | rate | collisions | failures | paper rate |",
              "|---|---|---|---|---|---|---|---|"]
    for scen in sorted(groups):
        for config in configs:
            s = groups[scen].get(config)
            if s is None:
                continue
            p = paper.SUCCESS.get(scen)
            prate = f"{100 * p[1] / p[0]:.1f} % ({p[1]}/{p[0]})" if p else "-"
            fails = ", ".join(f"{k}: {v}" for k, v in sorted(s["failures"].items())) or "-"
            lines.append(f"| {scen} | {config} | {s['trials']} | {s['successful']} | {100 * s['success_rate']:.1f} % | "
                         f"{s['collisions']} | {fails} | {prate} |")
    seen = [(scen, config, groups[scen][config]) for scen in sorted(groups) for config in configs
            if "goal_observability" in groups[scen].get(config, {})]
    if seen:
        lines += ["", "## Success on the goals the run's views showed free (robonav.bench.observability)", ""]
        lines += ["| scenario | configuration | observable goals | successful of them | rate | hidden goals | "
                  "no 2 cm solution found |", "|---|---|---|---|---|---|---|"]
        for scen, config, s in seen:
            o = s["goal_observability"]
            rate = "-" if s["success_rate_observable"] is None else f"{100 * s['success_rate_observable']:.1f} %"
            lines.append(f"| {scen} | {config} | {o.get('observable', 0)} | {s['successful_observable']} | {rate} | "
                         f"{o.get('hidden', 0)} | {o.get('no_clear_solution', 0)} |")
    lines += ["", "## Ours: safety and decision figures (all trials)", ""]
    lines += ["| scenario | configuration | planning time median / p95 (s) | min clearance median / min (m) | reached error median (m) | LLM latency share | fallbacks |",
              "|---|---|---|---|---|---|---|"]
    for scen in sorted(groups):
        for config in configs:
            s = groups[scen].get(config)
            if s is None:
                continue
            m = s["metrics"]
            pt, cl, er = m["planning_time_s"], m["min_clearance_m"], m["reached_error_m"]
            fmt = lambda v, d=3: "n/a" if v is None else f"{v:.{d}f}"  # noqa: E731
            lines.append(f"| {scen} | {config} | {fmt(pt['median'])} / {fmt(pt['p95'])} | {fmt(cl['median'])} / {fmt(cl['min'])} | "
                         f"{fmt(er['median'], 4)} | {fmt(m['llm_latency_share']['mean'])} | {fmt(m['fallbacks']['mean'], 2)} |")
    llm_configs = [c for c in configs if c not in ("rules", "baseline")]
    if llm_configs:
        lines += ["", "## LLM comparison on S3 / S4 (mean +- std; paper's models beside)", ""]
        cols = llm_configs + ["rules"] + list(paper.LLM_COMPARISON)
        lines += ["| metric | " + " | ".join(cols) + " |", "|" + "---|" * (1 + len(cols))]
        for m in PAPER_METRICS:
            row = []
            for c in cols:
                if c in paper.LLM_COMPARISON:
                    row.append(" / ".join(_paper_ms(paper.LLM_COMPARISON[c][s][m]) for s in ("S3", "S4")))
                else:
                    row.append(" / ".join(_ms(groups.get(s, {}).get(c, {}).get("metrics", {}).get(m)) for s in ("S3", "S4")))
            lines.append(f"| {METRIC_TITLES[m]} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def write_figures(records: list[dict], summary: dict, out: Path) -> list[Path]:
    """Metric bars beside the paper's, planning-time distributions, clearance histogram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = summary["groups"]
    scens = sorted(groups)
    configs = sorted({c for g in groups.values() for c in g})
    paths = []

    fig, axes = plt.subplots(1, 4, figsize=(18, 4.2))
    width = 0.8 / (len(configs) + 1)
    x = np.arange(len(scens))
    for ax, m in zip(axes, PAPER_METRICS):
        for k, config in enumerate(configs):
            means = [groups[s].get(config, {}).get("metrics_successful", {}).get(m, {}).get("mean") or 0 for s in scens]
            stds = [groups[s].get(config, {}).get("metrics_successful", {}).get(m, {}).get("std") or 0 for s in scens]
            ax.bar(x + k * width, means, width, yerr=stds, capsize=3, label=f"ours ({config})")
        pm = [paper.PERFORMANCE.get(s, {}).get(m, (0, 0)) for s in scens]
        ax.bar(x + len(configs) * width, [p[0] for p in pm], width, yerr=[p[1] for p in pm], capsize=3,
               label="paper (MoveIt + Llama-3.1-70B)", color="0.6")
        ax.set_xticks(x + width * len(configs) / 2, scens)
        ax.set_title(METRIC_TITLES[m])
        if m.endswith("_time_s"):
            ax.set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "metrics_vs_paper.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4))
    data, labels = [], []
    for s in scens:
        for config in configs:
            v = [trial_values(r)["planning_time_s"] for r in records
                 if r.get("scenario") == s and (r.get("configuration") or r.get("agent", {}).get("backend")) == config]
            v = [t for t in v if t is not None]
            if v:
                data.append(v)
                labels.append(f"{s}\n{config}")
    if data:
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    ax.set_ylabel("planning time per trial (s)")
    ax.set_title("planning-time distributions")
    fig.tight_layout()
    paths.append(out / "planning_time_distribution.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    for config in configs:
        v = [r.get("min_clearance_m") for r in records
             if (r.get("configuration") or r.get("agent", {}).get("backend")) == config and r.get("min_clearance_m") is not None]
        if v:
            ax.hist(np.array(v) * 100, bins=30, alpha=0.6, label=config)
    ax.axvline(0, color="r", lw=1)
    ax.set_xlabel("true minimum clearance per trial (cm)")
    ax.set_ylabel("trials")
    ax.legend()
    ax.set_title("clearance to the real objects")
    fig.tight_layout()
    paths.append(out / "clearance_histogram.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def write_report(records: list[dict], meta: dict, out: Path) -> dict:
    summary = build_summary(records, meta)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "summary.md").write_text(summary_markdown(summary))
    write_figures(records, summary, out)
    return summary


def successes(records: list[dict]) -> int:
    return sum(collision_free_success(r) for r in records)
