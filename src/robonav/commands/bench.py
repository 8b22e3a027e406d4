"""``robonav bench``: the paper's experiments side by side with ours, and the component benchmarks.

``robonav bench --scenarios S1,...,S5 --trials 30 --agent rules [--agent openai ...] [--baseline]
[--memory PATH] [--seed N] [--workers K] --out DIR`` runs the trials (resumable) and writes
``results.jsonl``, ``summary.json``, ``summary.md`` and the figures. Subcommands: ``memory``
(with vs without memory), ``llm`` (the paper's LLM comparison), ``planners`` (the planner
portfolio on S1-S4, see docs/planner-benchmark.md), ``perception-speed`` (perception CPU time
per frame and stage, :mod:`robonav.bench.perception_speed`).
"""

from __future__ import annotations

import json
from contextlib import contextmanager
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
        workers: Annotated[int | None, typer.Option("--workers", help="worker processes (default: the core count; ray: the local Ray's CPUs)")] = None,
        executor: Annotated[str, typer.Option("--executor", help="where trials run: process (spawned workers here) | ray (a local Ray, or --ray-address)")] = "process",
        ray_address: Annotated[str | None, typer.Option("--ray-address", help="an existing Ray cluster (auto, HOST:6379, ray://HOST:10001)")] = None,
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

        from robonav.agent.backends import BACKEND_NAMES
        from robonav.agent.runner import check_memory_spec
        from robonav.bench.report import write_report
        from robonav.bench.runner import (
            BASELINE,
            RESULTS_FILE,
            BenchOptions,
            bench_meta,
            check_resume,
            load_results,
            parse_scenarios,
            plan_trials,
            run_bench,
        )
        from robonav.commands.common import prepare_out_dir
        from robonav.perception import DETECTORS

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
        if detector not in DETECTORS:
            raise InputError(f"--detector {detector!r}: unknown detector (valid: {', '.join(DETECTORS)})")
        if not llm_timeout > 0:
            raise InputError(f"--llm-timeout must be > 0 s, got {llm_timeout}")
        from robonav.bench.executors import EXECUTORS, make_executor

        if executor not in EXECUTORS:
            raise InputError(f"--executor {executor!r}: unknown executor (valid: {', '.join(EXECUTORS)})")
        if ray_address and executor != "ray":
            raise InputError("--ray-address needs --executor ray")
        from robonav.execution.tracking import TRACKERS
        tracker = tracker.strip().lower()
        if tracker not in TRACKERS:
            raise InputError(f"--tracker {tracker!r}: unknown tracker (valid: {', '.join(TRACKERS)})")
        prepare_out_dir(out, ("results.jsonl", "summary.json", "summary.md"))
        configs = list(dict.fromkeys(agents + ([BASELINE] if baseline else [])))
        plan = plan_trials(scen, trials, configs, seed)
        options = BenchOptions(seed=seed, memory=memory, detector=detector, llm_base_url=llm_base_url,
                               llm_model=llm_model, llm_timeout_s=llm_timeout, tracker=tracker)
        check_resume(load_results(out / RESULTS_FILE), options, out / RESULTS_FILE)   # before anything runs
        runner = make_executor(executor, workers, ray_address)
        workers = runner.workers
        console = Console(stderr=True)
        with _trial_progress(console, len(plan)) as on_result:
            try:
                records = run_bench(plan, options, out, on_result=on_result, executor=runner)
            finally:
                runner.close()
        summary = write_report(records, bench_meta(options, scen, trials, configs, workers, runner.name), out)
        from robonav.bench.figures import representative_trajectories

        representative_trajectories(records, out)
        _print_summary(console, summary)
        console.print(f"wrote {out / 'results.jsonl'}, {out / 'summary.json'}, {out / 'summary.md'} and figures")

    @bench_app.command("campaign")
    def bench_campaign(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        scenarios: Annotated[str | None, typer.Option("--scenarios", help="comma-separated scenario names (default: every family)")] = None,
        seeds: Annotated[int, typer.Option("--seeds", help="scene seeds per scenario")] = 3,
        goals: Annotated[int, typer.Option("--goals", help="goals per scene (1..30)")] = 10,
        detectors: Annotated[str, typer.Option("--detectors", help="comma-separated: geometric,oracle")] = "geometric,oracle",
        baseline: Annotated[bool, typer.Option("--baseline/--no-baseline", help="the MoveIt-default-like baseline beside the agent")] = True,
        seed: Annotated[int, typer.Option("--seed", help="base seed")] = 0,
        executor: Annotated[str, typer.Option("--executor", help="process | ray")] = "ray",
        ray_address: Annotated[str | None, typer.Option("--ray-address", help="an existing Ray cluster (default: a local Ray)")] = None,
        workers: Annotated[int | None, typer.Option("--workers", help="worker processes / local Ray CPUs (default: the core count)")] = None,
    ) -> None:
        """A safety campaign: every family x seeds x detectors, agent and baseline, depth noise on, every
        executed motion replayed against the true objects; worst cases with the command reproducing each."""
        from rich.console import Console

        from robonav.bench.campaign import CampaignPlan, run_campaign
        from robonav.bench.executors import make_executor
        from robonav.bench.runner import BASELINE, parse_scenarios
        from robonav.commands.common import prepare_out_dir
        from robonav.world.scenarios import scenario_names

        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        plan = CampaignPlan(scenarios=tuple(parse_scenarios(scenarios) if scenarios else scenario_names()),
                            seeds=seeds, goals=goals, seed=seed,
                            detectors=tuple(d.strip() for d in detectors.split(",") if d.strip()),
                            configurations=("rules", BASELINE) if baseline else ("rules",))
        prepare_out_dir(out, ("campaign.json", "campaign.md"))
        runner = make_executor(executor, workers, ray_address)
        console = Console(stderr=True)
        with _trial_progress(console, plan.size) as on_result:
            try:
                summary = run_campaign(plan, out, runner, on_result=on_result)
            finally:
                runner.close()
        console.print(f"{summary['trials']} trials, {summary['contacts']} contacts, "
                      f"{summary['collision_free_success']} collision-free successes, {summary['wall_time_s']} s "
                      f"({summary['trials_per_s']} trials/s, {runner.name}, {runner.workers} workers)", highlight=False)
        console.print(f"wrote {out / 'campaign.json'}, {out / 'campaign.md'}")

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
        from robonav.commands.common import prepare_out_dir

        if families < 1 or variants < 2:
            raise InputError("--families must be >= 1 and --variants >= 2")
        prepare_out_dir(out, ("memory_rows.jsonl", "memory_summary.json"))
        res = memory_benchmark(parse_scenarios(scenarios), base_seeds=range(seed, seed + families), variants=variants,
                               seed=seed, log=lambda m: typer.echo(m, err=True))
        out.mkdir(parents=True, exist_ok=True)
        memory_rows_to_jsonl(res["rows"], out / "memory_rows.jsonl")
        (out / "memory_summary.json").write_text(json.dumps(res["summary"], indent=2) + "\n")
        typer.echo(json.dumps(res["summary"], indent=2))

    @bench_app.command("perception-speed")
    def bench_perception_speed(
        scenarios: Annotated[str, typer.Option("--scenarios", help="comma-separated scenario names")] = "S4,GAPS",
        scenes: Annotated[int, typer.Option("--scenes", help="scenes per scenario (seeds SEED..SEED+N-1)")] = 3,
        views: Annotated[int, typer.Option("--views", help="frames fused per scene (same pose)")] = 2,
        seed: Annotated[int, typer.Option("--seed", help="first scenario seed")] = 0,
        out: Annotated[Path | None, typer.Option("--out", help="write perception_speed.json and .md here")] = None,
    ) -> None:
        """Perception CPU time per frame, per stage (median, p90): self filter, floor, map fusion (its
        ray insertion, updates, read-back), segmentation, fitting, bounding, report, belief boxes."""
        from robonav.bench.runner import parse_scenarios

        names = parse_scenarios(scenarios)
        if scenes < 1:
            raise InputError(f"--scenes must be >= 1, got {scenes}")
        if views < 1:
            raise InputError(f"--views must be >= 1, got {views}")
        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        if out is not None:
            from robonav.commands.common import prepare_out_dir

            prepare_out_dir(out, ("perception_speed.json", "perception_speed.md"))
        from robonav.bench.perception_speed import run, table

        res = run(names, scenes, views=views, first_seed=seed)
        md = table(res) + f"\n\nload average {res['load_average']:.2f} on {res['cpus']} cores\n"
        typer.echo(md)
        if out is not None:
            (out / "perception_speed.json").write_text(json.dumps(res, indent=1) + "\n")
            (out / "perception_speed.md").write_text(md)
            typer.echo(f"wrote {out / 'perception_speed.json'}, {out / 'perception_speed.md'}")

    @bench_app.command("llm")
    def bench_llm(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        scenarios: Annotated[str, typer.Option("--scenarios", help="comma-separated scenario names")] = "S1,S2,S3,S4",
        trials: Annotated[int, typer.Option("--trials", help="trials per scenario and entry")] = 5,
        endpoint: Annotated[list[str] | None, typer.Option("--endpoint", help="an OpenAI-compatible endpoint URL[#MODEL] (repeatable; key from $OPENAI_API_KEY)")] = None,
        gguf: Annotated[list[str] | None, typer.Option("--gguf", help="a local GGUF model file (repeatable)")] = None,
        bundled: Annotated[bool, typer.Option("--bundled/--no-bundled", help="include the bundled Gemma 3 270M")] = True,
        seed: Annotated[int, typer.Option("--seed", help="base seed")] = 0,
        llm_timeout: Annotated[float, typer.Option("--llm-timeout", help="seconds per decision step")] = 30.0,
    ) -> None:
        """The paper's LLM comparison: per backend / model success, planning time, decision latency,
        fallback rate, guardrail corrections, agreement with the rules policy (the reference row)."""
        from robonav.bench.llm_bench import PLOT_FILE, ROWS_FILE, TABLE_FILE, llm_benchmark, markdown_table, parse_entries
        from robonav.bench.runner import parse_scenarios

        if not (llm_timeout > 0):
            raise InputError(f"--llm-timeout must be > 0 s, got {llm_timeout}")
        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        entries = parse_entries(endpoint or [], gguf or [], bundled=bundled)
        summary = llm_benchmark(entries, parse_scenarios(scenarios), trials, seed, out, llm_timeout_s=llm_timeout,
                                log=lambda m: typer.echo(m, err=True))
        typer.echo(markdown_table(summary))
        typer.echo(f"wrote {out / ROWS_FILE}, {out / TABLE_FILE}, {out / PLOT_FILE}")

    @bench_app.command("planners")
    def bench_planners(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        suite: Annotated[str, typer.Option("--suite", help="easy (S1-S4 from the start) | blocked (S3/S4 goal to goal, "
                                                           "straight segment blocked) | hard (MotionBenchMaker-style families)")] = "easy",
        scenarios: Annotated[str, typer.Option("--scenarios", help="easy suite: comma-separated S1..S4; blocked: S3,S4")] = "S1,S2,S3,S4",
        families: Annotated[str, typer.Option("--families", help="hard suite: comma-separated families, or all")] = "all",
        goals: Annotated[int, typer.Option("--goals", help="easy suite: goals per scenario")] = 10,
        planners: Annotated[str, typer.Option("--planners", help="comma-separated planner names, or all")] = "all",
        time_budget: Annotated[float, typer.Option("--time-budget", help="planning budget per call [s]")] = 1.0,
        seed: Annotated[int, typer.Option("--seed", help="first scene seed")] = 0,
        seeds: Annotated[int | None, typer.Option("--seeds", help="scene seeds seed..seed+N-1 (default: easy 1, blocked 6, hard 4)")] = None,
        direct: Annotated[bool, typer.Option("--direct/--no-direct", help="try the straight segment first (as TPEM does)")] = False,
        peer: Annotated[str | None, typer.Option("--peer", help="also run a peer planner on every query: roboplan")] = None,
        peer_step: Annotated[float, typer.Option("--peer-step", help="the peer's discrete edge-check step [rad]")] = 0.01,
        isolate: Annotated[bool, typer.Option("--isolate/--no-isolate", help="run each trial in a forked child killed if it ignores its deadline")] = False,
    ) -> None:
        """Registered planners (and a peer) on the same queries: success, planning time, checked states/s, path quality."""
        from rich.console import Console

        from robonav.bench.hard import parse_families
        from robonav.bench.planner_suites import (
            BLOCKED_SCENARIOS,
            DEFAULT_SEEDS,
            blocked_queries,
            check_suite,
            easy_queries,
            hard_queries,
        )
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
        from robonav.commands.common import prepare_out_dir
        from robonav.robot.model import load_robot

        kind = check_suite(suite)
        names = parse_planners(planners)
        check_options(goals, time_budget, seed)
        n_seeds = DEFAULT_SEEDS[kind] if seeds is None else seeds
        if n_seeds < 1:
            raise InputError(f"--seeds must be >= 1, got {n_seeds}")
        if not (0.0 < peer_step <= 0.5):
            raise InputError(f"--peer-step must be in (0, 0.5] rad, got {peer_step}")
        seed_list = list(range(seed, seed + n_seeds))
        if kind == "hard":
            groups = parse_families(families)
        else:
            groups = parse_scenarios(scenarios if kind == "easy" or scenarios != "S1,S2,S3,S4" else ",".join(BLOCKED_SCENARIOS))
            allowed = ("S1", "S2", "S3", "S4") if kind == "easy" else BLOCKED_SCENARIOS
            bad = [g for g in groups if g not in allowed]
            if bad:
                raise InputError(f"--scenarios: {bad[0]} is not part of the {kind} suite (valid: {', '.join(allowed)})")
        peer_obj = None
        if peer is not None:
            from robonav.bench.peers import make_peer

            peer_obj = make_peer(peer, step_rad=peer_step)
        prepare_out_dir(out, (ROWS_FILE, SUMMARY_FILE, MARKDOWN_FILE))
        console = Console(stderr=True)
        if not console.is_terminal:
            console.width = 220   # the table has 13 columns; do not squeeze it into 80 in logs
        robot = load_robot()
        console.print(f"building the {kind} suite ({', '.join(groups)}; seeds {seed_list[0]}..{seed_list[-1]})", highlight=False)
        if kind == "easy":
            queries = easy_queries(groups, goals, seed_list, robot)
        elif kind == "blocked":
            queries = blocked_queries(groups, seed_list, robot)
        else:
            queries = hard_queries(groups, seed_list, robot)

        def on_row(r):
            console.print(f"{r['problem']} {r['planner']}: {r['status']} {1000 * r['planning_time_s']:.0f} ms", highlight=False)

        meta = {"suite": kind, "scenarios": groups, "seeds": seed_list, "goals": goals if kind == "easy" else None,
                "seed": seed, "queries": len(queries)}
        summary = benchmark_planners(queries, names, time_budget, out, on_row=on_row, isolate=isolate, try_direct=direct,
                                     peer=peer_obj, meta=meta)
        print_table(console, summary)
        console.print(f"wrote {out / ROWS_FILE}, {out / SUMMARY_FILE}, {out / MARKDOWN_FILE}")


@contextmanager
def _trial_progress(console, total: int):
    """A progress bar over ``total`` trials; yields the ``on_result(trial, record)`` that advances it."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), TextColumn("{task.fields[last]}"), console=console) as progress:
        task = progress.add_task("trials", total=total, last="")

        def on_result(t, rec):
            ok = "ok" if rec.get("success") and not rec.get("collided") else (rec.get("failure") or {}).get("kind", "fail")
            progress.update(task, advance=1, last=f"{t.scenario}/{t.configuration}#{t.trial}: {ok}")

        yield on_result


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
