"""A safety campaign: every scenario family, several scene seeds, both detectors, the agent and
the baseline, depth noise on, and the independent replay of every executed motion against the
true objects (:mod:`robonav.bench.replay`), with the worst cases listed with the command that
reproduces each one.

Layout of ``--out DIR``: one bench run per detector (``DIR/<detector>/results.jsonl``, resumable
as any bench run; each record carries ``replay`` and drops its control-rate ``executed`` states,
about 0.5 MB a trial), and ``DIR/campaign.json`` / ``campaign.md`` / ``campaign_clearance.png``.
A trial of scenario ``S``, scene seed ``seed + s`` (s < seeds) and goal ``g`` (g < goals) has the
bench trial index ``s * 30 + g``: the same scene, goal and run seed as ``robonav bench`` gives it.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonav.bench.executors import Executor
from robonav.bench.metrics import collision_free_success
from robonav.bench.replay import replay_record
from robonav.bench.runner import BASELINE, BenchOptions, Trial, _scene, run_bench, run_trial
from robonav.errors import InputError
from robonav.world.scenarios import N_GOALS

DETECTORS = ("geometric", "oracle")
#: worst cases listed (lowest replayed clearance first; every contact is listed whatever the count)
N_WORST = 10


@dataclass(frozen=True)
class CampaignPlan:
    scenarios: tuple[str, ...]
    seeds: int = 3
    goals: int = 10
    detectors: tuple[str, ...] = DETECTORS
    configurations: tuple[str, ...] = ("rules", BASELINE)
    seed: int = 0

    def __post_init__(self):
        if self.seeds < 1:
            raise InputError(f"--seeds must be >= 1, got {self.seeds}")
        if not 1 <= self.goals <= N_GOALS:
            raise InputError(f"--goals must be in 1..{N_GOALS}, got {self.goals}")
        bad = [d for d in self.detectors if d not in DETECTORS]
        if not self.detectors or bad:
            raise InputError(f"--detectors: expected a comma-separated list of {', '.join(DETECTORS)}")

    def trials(self) -> list[Trial]:
        return [Trial(scen, config, s * N_GOALS + g, self.seed + s, g)
                for scen in self.scenarios for config in self.configurations
                for s in range(self.seeds) for g in range(self.goals)]

    @property
    def size(self) -> int:
        return len(self.trials()) * len(self.detectors)


def campaign_trial(trial: Trial, options: BenchOptions) -> dict:
    """One trial (:func:`robonav.bench.runner.run_trial`) and the replay of its executed motion."""
    rec = run_trial(trial, options)
    rep = replay_record(_scene(trial.scenario, trial.scene_seed), rec)
    rec["replay"] = {"samples": rep.samples, "min_clearance_m": round(rep.min_clearance_m, 6)
                     if rep.samples else None, "worst_t_s": rep.worst_t_s, "contact": rep.contact}
    rec.pop("executed", None)
    return rec


def reproduce_command(rec: dict) -> str:
    """The command that runs this trial again on its own."""
    opts = rec.get("bench_options") or {}
    run_seed = int(opts.get("seed", 0)) * 100_000 + int(rec["trial"])
    det = opts.get("detector", "geometric")
    if rec["configuration"] == BASELINE:
        return (f"python -c \"from robonav.bench.runner import *; import json; print(json.dumps(run_trial("
                f"Trial('{rec['scenario']}', 'baseline', {rec['trial']}, {rec['scene_seed']}, {rec['goal_index']}), "
                f"BenchOptions(seed={int(opts.get('seed', 0))}, detector='{det}'))['failure']))\"")
    return (f"robonav run --scenario {rec['scenario']} --scenario-seed {rec['scene_seed']} --goal-index "
            f"{rec['goal_index']} --seed {run_seed} --detector {det} --agent {rec['configuration']} "
            f"--out out/repro-{rec['scenario']}-{rec['trial']}")


def run_campaign(plan: CampaignPlan, out: Path, executor: Executor,
                 on_result: Callable[[Trial, dict], None] = lambda t, r: None) -> dict:
    """Run (or resume) the campaign into ``out``; return its summary (also written)."""
    t0 = time.perf_counter()
    records = []
    for det in plan.detectors:
        options = BenchOptions(seed=plan.seed, detector=det)
        records += run_bench(plan.trials(), options, out / det, on_result=on_result, executor=executor,
                             trial_fn=campaign_trial)
    wall = time.perf_counter() - t0
    summary = summarize_campaign(records, plan, executor.describe(), wall)
    write_campaign(summary, records, out)
    return summary


def _detector(rec: dict) -> str:
    return (rec.get("bench_options") or {}).get("detector", "?")


def _contact(rec: dict) -> bool:
    """A contact by the run's own record or by the replay."""
    return bool(rec.get("collided") or (rec.get("replay") or {}).get("contact"))


def _replayed_clearances(records: list[dict]) -> list[float]:
    """The replayed minimum clearance [m] of every trial that moved."""
    return [r["replay"]["min_clearance_m"] for r in records
            if (r.get("replay") or {}).get("min_clearance_m") is not None]


def summarize_campaign(records: list[dict], plan: CampaignPlan, executor: dict, wall_s: float) -> dict:
    contacts = [r for r in records if _contact(r)]
    clear = _replayed_clearances(records)
    groups: dict[str, dict] = {}
    for r in records:
        g = groups.setdefault(f"{r['scenario']} / {r['configuration']} / {_detector(r)}",
                              {"trials": 0, "successful": 0, "contacts": 0, "failures": {}})
        g["trials"] += 1
        g["successful"] += int(collision_free_success(r))
        g["contacts"] += int(_contact(r))
        if not collision_free_success(r):
            kind = (r.get("failure") or {}).get("kind", "not_reached")
            g["failures"][kind] = g["failures"].get(kind, 0) + 1
    moved = sorted((r for r in records if (r.get("replay") or {}).get("samples")),
                   key=lambda r: r["replay"]["min_clearance_m"])
    worst = list({id(r): r for r in contacts + moved[:N_WORST]}.values())
    worst.sort(key=lambda r: (r.get("replay") or {}).get("min_clearance_m", 0.0))
    return {
        "format": "robonav-campaign/1",
        "plan": {"scenarios": list(plan.scenarios), "seeds": plan.seeds, "goals": plan.goals,
                 "detectors": list(plan.detectors), "configurations": list(plan.configurations), "seed": plan.seed,
                 "noise": True},
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "executor": executor,
        "trials": len(records),
        "contacts": len(contacts),
        "collision_free_success": sum(collision_free_success(r) for r in records),
        "wall_time_s": round(wall_s, 1),
        "trials_per_s": round(len(records) / wall_s, 3) if wall_s > 0 else None,
        "replayed_min_clearance_m": ({"min": float(np.min(clear)), "p05": float(np.percentile(clear, 5)),
                                      "median": float(np.median(clear))} if clear else None),
        "disagreements": sum(1 for r in records if r.get("replay", {}).get("samples")
                             and bool(r.get("collided")) != bool(r["replay"]["contact"])),
        "groups": groups,
        "worst": [{"scenario": r["scenario"], "configuration": r["configuration"], "detector": _detector(r),
                   "trial": r["trial"], "scene_seed": r["scene_seed"], "goal_index": r["goal_index"],
                   "replayed_min_clearance_m": r["replay"].get("min_clearance_m"),
                   "run_min_clearance_m": r.get("min_clearance_m"), "contact": _contact(r),
                   "command": reproduce_command(r)} for r in worst if r.get("replay")],
    }


def campaign_markdown(s: dict) -> str:
    c = s["replayed_min_clearance_m"] or {}
    lines = ["# RoboNav-Arm safety campaign", "",
             f"- plan: {json.dumps(s['plan'])}", f"- machine: {s['machine']}; executor: {json.dumps(s['executor'])}",
             f"- trials: {s['trials']}; contacts: **{s['contacts']}**; collision-free success: "
             f"{s['collision_free_success']}/{s['trials']}",
             f"- replayed minimum true clearance [m]: min {c.get('min', float('nan')):.4f}, "
             f"5th percentile {c.get('p05', float('nan')):.4f}, median {c.get('median', float('nan')):.4f}",
             f"- run record vs replay disagreements on contact: {s['disagreements']}",
             f"- wall time {s['wall_time_s']} s, {s['trials_per_s']} trials/s", "",
             "## Per scenario / configuration / detector", "",
             "| group | trials | collision-free success | contacts | failures |", "|---|---|---|---|---|"]
    for k in sorted(s["groups"]):
        g = s["groups"][k]
        fails = ", ".join(f"{n} {c}" for n, c in sorted(g["failures"].items())) or "-"
        lines.append(f"| {k} | {g['trials']} | {g['successful']} ({100 * g['successful'] / g['trials']:.1f} %) | "
                     f"{g['contacts']} | {fails} |")
    lines += ["", "## Worst cases (lowest replayed clearance; every contact)", "",
              "| scenario | configuration | detector | trial | replayed clearance (m) | contact | reproduce |",
              "|---|---|---|---|---|---|---|"]
    for w in s["worst"]:
        lines.append(f"| {w['scenario']} | {w['configuration']} | {w['detector']} | {w['trial']} | "
                     f"{w['replayed_min_clearance_m']} | {w['contact']} | `{w['command']}` |")
    return "\n".join(lines) + "\n"


def write_campaign(summary: dict, records: list[dict], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "campaign.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "campaign.md").write_text(campaign_markdown(summary))
    clear = _replayed_clearances(records)
    if not clear:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.hist(np.asarray(clear) * 100, bins=40, color="#3a7")
    ax.axvline(0, color="r", lw=1)
    ax.set_xlabel("replayed minimum true clearance per trial (cm)")
    ax.set_ylabel("trials")
    ax.set_title(f"{len(clear)} executed motions, {summary['contacts']} contacts")
    fig.tight_layout()
    fig.savefig(out / "campaign_clearance.png", dpi=110)
    plt.close(fig)
