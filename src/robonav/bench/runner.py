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

Trials run on an executor (:mod:`robonav.bench.executors`): spawned worker processes that die
with the main process (the default), or Ray tasks on a local Ray or a cluster.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

from robonav.agent.runner import RunConfig, make_agent_backend, run_scene
from robonav.bench.baseline import run_baseline
from robonav.bench.executors import Executor, make_executor
from robonav.bench.observability import goal_observability
from robonav.errors import InputError
from robonav.perception.visibility import is_unknown_space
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
                        llm_base_url=options.llm_base_url, llm_model=options.llm_model, llm_timeout_s=options.llm_timeout_s,
                        tracker=options.tracker)
        if trial.configuration not in _BACKENDS:  # one backend (e.g. a loaded GGUF model) per worker
            _BACKENDS[trial.configuration] = make_agent_backend(cfg)
        record, ep = run_scene(scene, goal, cfg, scenario=trial.scenario, backend=_BACKENDS[trial.configuration])
        record["goal_observability"] = goal_observability(
            scene, goal.position, [p for p in ep.state.primitives if is_unknown_space(p)], seed=run_seed)
    record.update(scenario=trial.scenario, configuration=trial.configuration, trial=trial.trial,
                  scene_seed=trial.scene_seed, goal_index=trial.goal_index,
                  bench_options=options_fingerprint(options))
    return record


# ---------------------------------------------------------------------------- driver
FAILURES_FILE = "failures.jsonl"


def run_bench(trials: list[Trial], options: BenchOptions, out: Path, workers: int | None = None,
              on_result: Callable[[Trial, dict], None] = lambda t, r: None,
              executor: Executor | None = None,
              trial_fn: Callable[[Trial, BenchOptions], dict] = run_trial) -> list[dict]:
    """Run the trials not yet in ``out/results.jsonl`` on ``executor`` (default: ``workers``
    spawned processes, inline for 1) with ``trial_fn`` (a module-level function: workers import it)
    and return all records of these trials. Each record is
    appended as it arrives (``bench_attempts`` when a retry was needed); a trial that failed every
    attempt is appended to ``out/failures.jsonl`` instead (with its error) and runs again on resume."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    repair_results(path)
    existing = load_results(path)
    check_resume(existing, options, path)
    done = {record_key(r): r for r in existing}
    todo = [t for t in trials if t.key not in done]
    own = executor is None
    executor = executor or make_executor("process", workers)
    index = {t.key: i for i, t in enumerate(todo)}
    try:
        with path.open("a") as f, (out / FAILURES_FILE).open("a") as ff:
            for t, rec, error in executor.map(trial_fn, todo, (options,)):
                attempts = executor.attempts.get(index[t.key], 1)
                if error is not None:
                    ff.write(json.dumps({**asdict(t), "error": error, "attempts": attempts,
                                         "executor": executor.name}) + "\n")
                    ff.flush()
                    on_result(t, {"success": False, "failure": {"kind": "bench_error", "detail": error}})
                    continue
                if attempts > 1:
                    rec["bench_attempts"] = attempts
                f.write(json.dumps(rec) + "\n")
                f.flush()
                os.fsync(f.fileno())
                done[t.key] = rec
                on_result(t, rec)
    finally:
        if own:
            executor.close()
    if not (out / FAILURES_FILE).stat().st_size:
        (out / FAILURES_FILE).unlink()
    return [done[t.key] for t in trials if t.key in done]


def bench_meta(options: BenchOptions, scenarios, trials: int, configurations, workers: int,
               executor: str = "process") -> dict:
    import platform

    return {"scenarios": list(scenarios), "trials_per_scenario": trials, "configurations": list(configurations),
            "workers": workers, "executor": executor, "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            **{k: v for k, v in asdict(options).items() if k != "llm_base_url"}}
