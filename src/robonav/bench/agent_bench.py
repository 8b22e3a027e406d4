"""Benchmarks of the agent layer (called by ``robonav bench``; never by timed unit tests).

* :func:`memory_benchmark` -- repeated similar scenes (an S3/S4 scene and seeded variants with
  every object nudged by a few millimetres to a centimetre, the same goal): each variant is run
  once without memory and once with a store that accumulates the previous variants' experience.
  Rows: replans, planning time (record's, and TPEM-only), success, whether a remembered
  trajectory seeded the planner, the hits' kappa. The summary compares the two conditions over
  the warm trials (all but the first of each family, which has no experience to draw on).
(Decision latency per backend is part of ``robonav bench llm``, :mod:`robonav.bench.llm_bench`.)
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from robonav.agent.runner import RunConfig, run_scene
from robonav.memory.store import open_memory
from robonav.world.scenarios import generate_scenario
from robonav.world.scene import BoxObject, Scene


def jittered_variant(scene, seed: int, jitter_m: float = 0.008, yaw_rad: float = 0.03):
    """``scene`` with every static object moved by N(0, jitter_m) in x, y and turned by N(0, yaw_rad)."""
    rng = np.random.default_rng([7, seed])
    objects = []
    for o in scene.objects:
        if o.motion is not None:
            objects.append(o)
            continue
        d = o.model_dump()
        x, y, z = o.position
        d["position"] = (round(x + float(rng.normal(0, jitter_m)), 4), round(y + float(rng.normal(0, jitter_m)), 4), z)
        if isinstance(o, BoxObject):
            d["yaw"] = round(o.yaw + float(rng.normal(0, yaw_rad)), 4)
        objects.append(type(o).model_validate(d))
    return Scene(format=scene.format, name=f"{scene.name}_var{seed}", start=scene.start, goals=scene.goals,
                 objects=objects)


def _row(record: dict, family: str, trial: int, condition: str) -> dict:
    hits = [h for d in record["decisions"] if d["tool"] == "mem" for h in (d["output"].get("hits") or [])]
    mem = record.get("memory") or {}
    return {
        "family": family, "trial": trial, "condition": condition, "scene": record["scene"],
        "success": bool(record["success"]), "collided": bool(record["collided"]), "replans": record["replans"],
        "planning_time_s": record["planning_time_s"], "tpem_planning_time_s": record.get("tpem_planning_time_s"),
        "planner_used": record["planner_used"], "seeded": bool(mem.get("seeded_from")),
        "hits": len(hits), "best_kappa": max((h["kappa"] for h in hits), default=None),
        "failure": (record.get("failure") or {}).get("kind"),
    }


def _stats(values) -> dict:
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"n": 0, "mean": None, "median": None}
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(np.median(v)), "p95": float(np.percentile(v, 95))}


def memory_benchmark(scenarios: Iterable[str] = ("S3", "S4"), base_seeds: Iterable[int] = (0, 1), variants: int = 4,
                     goal_index: int = 0, agent: str = "rules", memory: str | None = None, jitter_m: float = 0.008,
                     detector: str = "geometric", seed: int = 0, log=lambda m: None) -> dict:
    """With vs without memory on repeated similar scenes. Returns ``{"rows": [...], "summary": {...}}``.

    ``memory``: a store spec to use (a fresh temporary directory per family when None).
    """
    rows = []
    for scen in scenarios:
        for base in base_seeds:
            family = f"{scen}-seed{base}"
            base_scene = generate_scenario(scen, int(base), n_goals=max(1, goal_index + 1))
            goal = base_scene.goal(goal_index)
            scenes = [base_scene] + [jittered_variant(base_scene, k, jitter_m) for k in range(1, variants)]
            with tempfile.TemporaryDirectory(prefix="robonav-membench-") as tmp:
                store = open_memory(memory or str(Path(tmp) / "mem"))
                for trial, sc in enumerate(scenes):
                    for condition in ("without", "with"):
                        cfg = RunConfig(agent=agent, seed=seed + trial, detector=detector,
                                        memory=store.spec if condition == "with" else None)
                        record, _ = run_scene(sc, goal, cfg, scenario=scen, memory=store if condition == "with" else None,
                                              memory_error=None if condition == "with" else "disabled for the benchmark")
                        rows.append(_row(record, family, trial, condition))
                        log(f"{family} trial {trial} {condition:7s} memory: success={rows[-1]['success']} "
                            f"replans={rows[-1]['replans']} planning={rows[-1]['planning_time_s']:.3f}s "
                            f"seeded={rows[-1]['seeded']}")
                store.close()
    return {"rows": rows, "summary": summarize_memory_rows(rows)}


def summarize_memory_rows(rows: list[dict]) -> dict:
    out = {}
    warm = [r for r in rows if r["trial"] > 0]
    for cond in ("without", "with"):
        rs = [r for r in warm if r["condition"] == cond]
        out[cond] = {"trials": len(rs), "success_rate": (sum(r["success"] for r in rs) / len(rs)) if rs else None,
                     "replans": _stats(r["replans"] for r in rs),
                     "planning_time_s": _stats(r["planning_time_s"] for r in rs),
                     "tpem_planning_time_s": _stats(r["tpem_planning_time_s"] for r in rs),
                     "seeded_share": (sum(r["seeded"] for r in rs) / len(rs)) if rs else None,
                     "collisions": sum(r["collided"] for r in rs)}
    w, wo = out["with"], out["without"]
    if w["trials"] and wo["trials"]:
        out["delta"] = {
            "replans_mean": w["replans"]["mean"] - wo["replans"]["mean"],
            "planning_time_s_median": w["planning_time_s"]["median"] - wo["planning_time_s"]["median"],
            "tpem_planning_time_s_median": w["tpem_planning_time_s"]["median"] - wo["tpem_planning_time_s"]["median"],
        }
    return out


def memory_rows_to_jsonl(rows: list[dict], path: str | Path) -> Path:
    import json

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


__all__ = ["jittered_variant", "memory_benchmark", "summarize_memory_rows", "memory_rows_to_jsonl"]
