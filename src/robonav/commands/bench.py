"""``robonav bench``: the paper's experiments side by side with ours, and the component benchmarks.

``robonav bench --scenarios S1,...,S5 --trials 30 --agent rules [--agent openai ...] [--baseline]
[--memory PATH] [--seed N] [--workers K] --out DIR`` runs the trials (resumable) and writes
``results.jsonl``, ``summary.json``, ``summary.md`` and the figures. Subcommands: ``memory``
(with vs without memory), ``latency`` (decision latency per backend), ``planners`` (the planner
portfolio on S1-S4, see docs/planner-benchmark.md).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated

import typer

from robonav.errors import InputError


def register(app: typer.Typer) -> None:
    bench_app = typer.Typer(help="Benchmarks: the paper's experiments (default) and component benchmarks.",
                            invoke_without_command=True, no_args_is_help=False, rich_markup_mode=None)
    app.add_typer(bench_app, name="bench")

    @bench_app.callback()
    def bench(
        ctx: typer.Context,
        out: Annotated[Path | None, typer.Option("--out", help="output directory")] = None,
        scenarios: Annotated[str, typer.Option("--scenarios", help="comma-separated S1..S5")] = "S1,S2,S3,S4,S5",
        trials: Annotated[int, typer.Option("--trials", help="trials (goals) per scenario and configuration")] = 30,
        agent: Annotated[list[str] | None, typer.Option("--agent", help="decision backend(s): rules | openai | llamacpp (repeatable)")] = None,
        baseline: Annotated[bool, typer.Option("--baseline", help="add the MoveIt-default-like baseline")] = False,
        memory: Annotated[str | None, typer.Option("--memory", help="experience memory shared by the agent trials (directory or http://HOST:PORT)")] = None,
        seed: Annotated[int, typer.Option("--seed", help="base seed (scenario seeds seed, seed+1, ... every 30 trials)")] = 0,
        workers: Annotated[int | None, typer.Option("--workers", help="worker processes (default: the core count)")] = None,
        detector: Annotated[str, typer.Option("--detector", help="perception detector: geometric | oracle")] = "geometric",
        tracker: Annotated[str, typer.Option("--tracker", help="moving obstacles during execution: perception (default) | oracle (ablation)")] = "perception",
        llm_base_url: Annotated[str | None, typer.Option("--llm-base-url", help="OpenAI-compatible endpoint (default $OPENAI_BASE_URL)")] = None,
        llm_model: Annotated[str | None, typer.Option("--llm-model", help="model name or GGUF path")] = None,
        llm_timeout: Annotated[float, typer.Option("--llm-timeout", help="seconds per decision step")] = 30.0,
    ) -> None:
        """Reproduce the paper's experiments (Section III) with our system beside the paper's figures."""
        if ctx.invoked_subcommand is not None:
            return
        if out is None:
            raise InputError("--out DIR is required")
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        from robonav.agent.backends import BACKEND_NAMES
        from robonav.agent.runner import check_memory_spec
        from robonav.bench.report import write_report
        from robonav.bench.runner import BASELINE, BenchOptions, bench_meta, parse_scenarios, plan_trials, run_bench

        scen = parse_scenarios(scenarios)
        agents = [a.strip().lower() for a in (agent or ["rules"])]
        bad = [a for a in agents if a not in BACKEND_NAMES]
        if bad:
            raise InputError(f"--agent {bad[0]!r}: unknown backend (valid: {', '.join(BACKEND_NAMES)})")
        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        check_memory_spec(memory)
        if workers is not None and workers < 1:
            raise InputError(f"--workers must be >= 1, got {workers}")
        workers = workers or os.cpu_count() or 1
        from robonav.execution.tracking import TRACKERS
        tracker = tracker.strip().lower()
        if tracker not in TRACKERS:
            raise InputError(f"--tracker {tracker!r}: unknown tracker (valid: {', '.join(TRACKERS)})")
        configs = list(dict.fromkeys(agents + ([BASELINE] if baseline else [])))
        plan = plan_trials(scen, trials, configs, seed)
        options = BenchOptions(seed=seed, memory=memory, detector=detector, llm_base_url=llm_base_url,
                               llm_model=llm_model, llm_timeout_s=llm_timeout, tracker=tracker)
        console = Console(stderr=True)
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      TimeRemainingColumn(), TextColumn("{task.fields[last]}"), console=console) as progress:
            task = progress.add_task("trials", total=len(plan), last="")

            def on_result(t, rec):
                ok = "ok" if rec.get("success") and not rec.get("collided") else (rec.get("failure") or {}).get("kind", "fail")
                progress.update(task, advance=1, last=f"{t.scenario}/{t.configuration}#{t.trial}: {ok}")

            records = run_bench(plan, options, out, workers, on_result=lambda t, r: on_result(t, r))
            progress.update(task, completed=len(records))
        summary = write_report(records, bench_meta(options, scen, trials, configs, workers), out)
        from robonav.bench.figures import representative_trajectories

        representative_trajectories(records, out)
        _print_summary(console, summary)
        console.print(f"wrote {out / 'results.jsonl'}, {out / 'summary.json'}, {out / 'summary.md'} and figures")

    @bench_app.command("memory")
    def bench_memory(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        scenarios: Annotated[str, typer.Option("--scenarios")] = "S3,S4",
        families: Annotated[int, typer.Option("--families", help="base scenes per scenario")] = 2,
        variants: Annotated[int, typer.Option("--variants", help="similar scenes per family")] = 4,
        seed: int = 0,
    ) -> None:
        """With vs without experience memory on repeated similar scenes: replans and planning time."""
        from robonav.bench.agent_bench import memory_benchmark, memory_rows_to_jsonl
        from robonav.bench.runner import parse_scenarios

        if families < 1 or variants < 2:
            raise InputError("--families must be >= 1 and --variants >= 2")
        res = memory_benchmark(parse_scenarios(scenarios), base_seeds=range(seed, seed + families), variants=variants,
                               seed=seed, log=lambda m: typer.echo(m, err=True))
        out.mkdir(parents=True, exist_ok=True)
        memory_rows_to_jsonl(res["rows"], out / "memory_rows.jsonl")
        (out / "memory_summary.json").write_text(json.dumps(res["summary"], indent=2) + "\n")
        typer.echo(json.dumps(res["summary"], indent=2))

    @bench_app.command("latency")
    def bench_latency(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        agent: Annotated[list[str] | None, typer.Option("--agent", help="backends (repeatable)")] = None,
        scenario: str = "S3",
        seeds: Annotated[int, typer.Option("--seeds", help="episodes per backend")] = 2,
    ) -> None:
        """Decision latency per backend over full episodes."""
        from robonav.bench.agent_bench import decision_latency

        res = decision_latency(agent or ["rules", "llamacpp"], scenario=scenario.upper(), seeds=range(seeds),
                               log=lambda m: typer.echo(m, err=True))
        out.mkdir(parents=True, exist_ok=True)
        (out / "latency.json").write_text(json.dumps(res, indent=2) + "\n")
        typer.echo(json.dumps(res, indent=2))

    @bench_app.command("planners")
    def bench_planners(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        scenarios: Annotated[str, typer.Option("--scenarios", help="comma-separated S1..S5")] = "S1,S2,S3,S4",
        goals: Annotated[int, typer.Option("--goals", help="goals per scenario")] = 10,
        planners: Annotated[str, typer.Option("--planners", help="comma-separated planner names, or all")] = "all",
        time_budget: Annotated[float, typer.Option("--time-budget", help="planning budget per call [s]")] = 1.0,
        seed: Annotated[int, typer.Option("--seed", help="scenario seed")] = 0,
        isolate: Annotated[bool, typer.Option("--isolate/--no-isolate", help="run each trial in a forked child killed if it ignores its deadline")] = False,
    ) -> None:
        """Every registered planner on the same problems: success, planning time, checked states/s, path quality."""
        from rich.console import Console

        from robonav.bench.planners import (
            MARKDOWN_FILE,
            ROWS_FILE,
            SUMMARY_FILE,
            benchmark_planners,
            check_options,
            parse_planners,
            print_table,
        )
        from robonav.bench.runner import parse_scenarios

        scen = parse_scenarios(scenarios)
        names = parse_planners(planners)
        check_options(goals, time_budget, seed)
        console = Console(stderr=True)
        if not console.is_terminal:
            console.width = 220   # the table has 12 columns; do not squeeze it into 80 in logs

        def on_row(r):
            console.print(f"{r['scenario']} goal {r['goal_index']} {r['planner']}: {r['status']} "
                          f"{1000 * r['planning_time_s']:.0f} ms", highlight=False)

        summary = benchmark_planners(scen, goals, names, time_budget, seed, out, on_row=on_row, isolate=isolate)
        print_table(console, summary)
        console.print(f"wrote {out / ROWS_FILE}, {out / SUMMARY_FILE}, {out / MARKDOWN_FILE}")


def _print_summary(console, summary: dict) -> None:
    from rich.table import Table

    table = Table(title="collision-free success and planning time")
    for col in ("scenario", "config", "trials", "success", "collisions", "plan time median (s)", "exec time mean (s)", "replans mean", "min clearance (m)"):
        table.add_column(col)
    for scen, cfgs in sorted(summary["groups"].items()):
        for config, s in sorted(cfgs.items()):
            m = s["metrics"]
            f = lambda v, d=3: "n/a" if v is None else f"{v:.{d}f}"  # noqa: E731
            table.add_row(scen, config, str(s["trials"]), f"{100 * s['success_rate']:.1f} %", str(s["collisions"]),
                          f(m["planning_time_s"]["median"]), f(m["execution_time_s"]["mean"], 2), f(m["replans"]["mean"], 2),
                          f(m["min_clearance_m"]["min"]))
    console.print(table)
