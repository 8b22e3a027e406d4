"""Run the paper's experiments: trials over scenarios x configurations, in a process pool,
resumable from ``results.jsonl``.

A *trial* is one goal of one generated scenario from the fixed start, in a fresh simulator:
trial ``i`` of scenario ``S`` uses goal ``i % 30`` of ``generate_scenario(S, seed + i // 30)``.
A *configuration* is an agent backend (``rules``, ``openai``, ``llamacpp``) or ``baseline``
(the MoveIt-default-like pipeline of :mod:`robonav.bench.baseline`). Each finished trial is one
run record (``robonav-result/1``) appended as a line of ``results.jsonl`` with the extra fields
``scenario``, ``configuration``, ``trial``, ``scene_seed`` and ``goal_index``; a re-run with the
same options skips the trials already there.
"""

from __future__ import annotations

import json
import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

from robonav.agent.runner import RunConfig, make_agent_backend, run_scene
from robonav.bench.baseline import run_baseline
from robonav.errors import InputError
from robonav.world.scenarios import N_GOALS, generate_scenario, scenario_names

BASELINE = "baseline"
RESULTS_FILE = "results.jsonl"


@dataclass(frozen=True)
class Trial:
    scenario: str
    configuration: str
    trial: int
    scene_seed: int
    goal_index: int

    @property
    def key(self) -> tuple[str, str, int]:
        return self.scenario, self.configuration, self.trial


@dataclass(frozen=True)
class BenchOptions:
    """What every trial shares. ``memory``: a store spec shared by the agent trials (never the baseline)."""

    seed: int = 0
    memory: str | None = None
    detector: str = "geometric"
    llm_base_url: str | None = None
    llm_model: str | None = None
    llm_timeout_s: float = 30.0
    tracker: str = "perception"


def parse_scenarios(text: str) -> list[str]:
    names = [s.strip().upper() for s in text.split(",") if s.strip()]
    bad = [s for s in names if s not in scenario_names()]
    if not names or bad:
        raise InputError(f"--scenarios {text!r}: expected a comma-separated list of {', '.join(scenario_names())}")
    return list(dict.fromkeys(names))


def plan_trials(scenarios: Iterable[str], trials: int, configurations: Iterable[str], seed: int) -> list[Trial]:
    if trials < 1:
        raise InputError(f"--trials must be >= 1, got {trials}")
    out = []
    for scen in scenarios:
        for config in configurations:
            for i in range(trials):
                out.append(Trial(scen, config, i, seed + i // N_GOALS, i % N_GOALS))
    return out


def load_results(path: Path) -> list[dict]:
    """Records already in ``results.jsonl`` (a torn last line from an interrupted run is dropped)."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def record_key(r: dict) -> tuple[str, str, int]:
    return r.get("scenario"), r.get("configuration"), r.get("trial")


# ---------------------------------------------------------------------------- worker side
_SCENES: dict = {}
_BACKENDS: dict = {}


def _scene(scenario: str, seed: int):
    key = (scenario, seed)
    if key not in _SCENES:
        _SCENES.clear() if len(_SCENES) > 8 else None
        _SCENES[key] = generate_scenario(scenario, seed)
    return _SCENES[key]


def run_trial(trial: Trial, options: BenchOptions) -> dict:
    """One trial in this process; returns its run record with the bench fields added."""
    scene = _scene(trial.scenario, trial.scene_seed)
    goal = scene.goal(trial.goal_index)
    run_seed = options.seed * 100_000 + trial.trial
    if trial.configuration == BASELINE:
        record = run_baseline(scene, goal, seed=run_seed, detector=options.detector)
    else:
        cfg = RunConfig(agent=trial.configuration, seed=run_seed, detector=options.detector, memory=options.memory,
                        llm_base_url=options.llm_base_url, llm_model=options.llm_model, llm_timeout_s=options.llm_timeout_s,
                        tracker=options.tracker)
        if trial.configuration not in _BACKENDS:  # one backend (e.g. a loaded GGUF model) per worker
            _BACKENDS[trial.configuration] = make_agent_backend(cfg)
        record, _ = run_scene(scene, goal, cfg, scenario=trial.scenario, backend=_BACKENDS[trial.configuration])
    record.update(scenario=trial.scenario, configuration=trial.configuration, trial=trial.trial,
                  scene_seed=trial.scene_seed, goal_index=trial.goal_index)
    return record


def _worker_init() -> None:
    # one BLAS / OpenMP thread per worker process: the pool is the parallelism
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


# ---------------------------------------------------------------------------- driver
def run_bench(trials: list[Trial], options: BenchOptions, out: Path, workers: int,
              on_result: Callable[[Trial, dict], None] = lambda t, r: None) -> list[dict]:
    """Run the trials not yet in ``out/results.jsonl``; return all records of these trials."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    done = {record_key(r): r for r in load_results(path)}
    todo = [t for t in trials if t.key not in done]
    with path.open("a") as f:
        def keep(t: Trial, rec: dict) -> None:
            f.write(json.dumps(rec) + "\n")
            f.flush()
            os.fsync(f.fileno())
            done[t.key] = rec
            on_result(t, rec)

        if workers <= 1:
            for t in todo:
                keep(t, run_trial(t, options))
        else:
            # spawned, not forked: a fork of a process with threads (renderers, ChromaDB, llama.cpp)
            # can inherit a held lock and hang
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, initializer=_worker_init, mp_context=ctx) as pool:
                futures = {pool.submit(run_trial, t, options): t for t in todo}
                for fut in as_completed(futures):
                    keep(futures[fut], fut.result())
    return [done[t.key] for t in trials if t.key in done]


def bench_meta(options: BenchOptions, scenarios, trials: int, configurations, workers: int) -> dict:
    import platform

    return {"scenarios": list(scenarios), "trials_per_scenario": trials, "configurations": list(configurations),
            "workers": workers, "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            **{k: v for k, v in asdict(options).items() if k != "llm_base_url"}}
