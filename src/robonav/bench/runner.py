"""Run the paper's experiments: trials over scenarios x configurations, in a process pool,
resumable from ``results.jsonl``.

A *trial* is one goal of one generated scenario from the fixed start, in a fresh simulator:
trial ``i`` of scenario ``S`` uses goal ``i % 30`` of ``generate_scenario(S, seed + i // 30)``.
A *configuration* is an agent backend (``rules``, ``openai``, ``llamacpp``) or ``baseline``
(the MoveIt-default-like pipeline of :mod:`robonav.bench.baseline`). Each finished trial is one
run record (``robonav-result/1``) appended as a line of ``results.jsonl`` with the extra fields
``scenario``, ``configuration``, ``trial``, ``scene_seed``, ``goal_index`` and ``bench_options``
(what else the result depends on: :func:`options_fingerprint`). A re-run with the same options
skips the trials already there; a re-run into the same directory with other options (another
``--seed``, ``--detector``, memory or model) is refused before anything runs, so a summary never
mixes runs. An interrupted write leaves a torn last line: it is cut off before more records are
appended (its trial runs again); unreadable lines are skipped.

Workers are spawned processes that die with the main process (``PR_SET_PDEATHSIG`` on Linux, a
watchdog on the parent's pid elsewhere): a killed ``robonav bench`` leaves nothing running.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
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
    """Records already in ``results.jsonl`` (unreadable lines, such as a torn last line from an
    interrupted run, are dropped)."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text(errors="replace").splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict):
            records.append(rec)
    return records


def repair_results(path: Path) -> int:
    """Make ``results.jsonl`` end with a complete line before records are appended to it: a torn
    last line (an interrupted write) is cut off; a complete record that lacks only its newline
    gets it. Returns the number of bytes cut."""
    if not path.exists():
        return 0
    with path.open("rb+") as f:
        data = f.read()
        if not data or data.endswith(b"\n"):
            return 0
        start = data.rfind(b"\n") + 1
        try:
            json.loads(data[start:])
            f.write(b"\n")
            return 0
        except ValueError:
            f.truncate(start)
            return len(data) - start


def options_fingerprint(options: "BenchOptions") -> dict:
    """The options a trial's result depends on besides its key, as stored in each record
    (the LLM endpoint as a hash: a URL may carry credentials)."""
    d = asdict(options)
    url = d.pop("llm_base_url")
    d["llm_endpoint_sha256"] = hashlib.sha256(url.encode()).hexdigest()[:16] if url else None
    return d


def check_resume(records: list[dict], options: "BenchOptions", path: Path) -> None:
    """Refuse to add trials to ``path`` when its records were run with other options."""
    want = options_fingerprint(options)
    for r in records:
        got = r.get("bench_options")
        if got == want:
            continue
        if not isinstance(got, dict):
            why = "were written without their options (an earlier version)"
        else:
            diff = [f"{k} {got.get(k)!r} (now {v!r})" for k, v in want.items() if got.get(k) != v]
            why = "were run with " + ", ".join(diff)
        raise InputError(f"--out {path.parent}: the trials already in {path.name} {why}; use another --out "
                         f"directory, or the same options to resume")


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
                        llm_base_url=options.llm_base_url, llm_model=options.llm_model, llm_timeout_s=options.llm_timeout_s)
        if trial.configuration not in _BACKENDS:  # one backend (e.g. a loaded GGUF model) per worker
            _BACKENDS[trial.configuration] = make_agent_backend(cfg)
        record, _ = run_scene(scene, goal, cfg, scenario=trial.scenario, backend=_BACKENDS[trial.configuration])
    record.update(scenario=trial.scenario, configuration=trial.configuration, trial=trial.trial,
                  scene_seed=trial.scene_seed, goal_index=trial.goal_index,
                  bench_options=options_fingerprint(options))
    return record


#: prctl(2) option: the signal a process gets when the thread that created it ends.
_PR_SET_PDEATHSIG = 1
#: Seconds between the watchdog's looks at the parent (where prctl is unavailable).
_WATCHDOG_PERIOD_S = 1.0


def _die_with_parent(parent_pid: int) -> None:
    """End this worker when the main process ends, however it ends (SIGKILL included)."""
    armed = False
    if sys.platform.startswith("linux"):
        try:
            armed = ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent_pid:   # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(_WATCHDOG_PERIOD_S)
            os._exit(1)

        threading.Thread(target=watch, name="robonav-parent-watchdog", daemon=True).start()


def _worker_init(parent_pid: int) -> None:
    _die_with_parent(parent_pid)
    # one BLAS / OpenMP thread per worker process: the pool is the parallelism
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """The benchmark's pool: ``workers`` spawned processes (not forked: a fork of a process with
    threads -- renderers, ChromaDB, llama.cpp -- can inherit a held lock and hang), each of which
    dies with this process."""
    return ProcessPoolExecutor(max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),),
                               mp_context=multiprocessing.get_context("spawn"))


# ---------------------------------------------------------------------------- driver
def run_bench(trials: list[Trial], options: BenchOptions, out: Path, workers: int,
              on_result: Callable[[Trial, dict], None] = lambda t, r: None) -> list[dict]:
    """Run the trials not yet in ``out/results.jsonl``; return all records of these trials."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    repair_results(path)
    existing = load_results(path)
    check_resume(existing, options, path)
    done = {record_key(r): r for r in existing}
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
            with worker_pool(workers) as pool:
                futures = {pool.submit(run_trial, t, options): t for t in todo}
                for fut in as_completed(futures):
                    keep(futures[fut], fut.result())
    return [done[t.key] for t in trials if t.key in done]


def bench_meta(options: BenchOptions, scenarios, trials: int, configurations, workers: int) -> dict:
    import platform

    return {"scenarios": list(scenarios), "trials_per_scenario": trials, "configurations": list(configurations),
            "workers": workers, "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            **{k: v for k, v in asdict(options).items() if k != "llm_base_url"}}
