"""``robonav demo``: the main job of ``make demo``, offline.

The S4 dense-clutter scenario (seed 0): the first ``--goals`` goals (the paper's representative
goal first), each from the fixed start in a fresh simulator, decided by the offline ``rules``
policy with an embedded experience memory that carries over from goal to goal (wiped at the start,
so the demo is reproducible). Writes into ``--out``:

* ``goal_NN/result.json`` (``robonav-result/1``) and ``goal_NN/motion.png`` per goal;
* ``perception/`` (rgb, depth, masks, overlay of the first view of the first goal);
* ``trajectory.png``: the executed motion of the first goal that moved, rendered by MuJoCo;
* ``summary.json`` and the printed result table.

Exit code 0 when no goal ended in a contact (a safe refusal is not an error), 1 otherwise.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Annotated

import typer

DEMO_SCENARIO = "S4"


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo(
        out: Annotated[Path, typer.Option("--out", help="output directory")] = Path("out/demo"),
        goals: Annotated[int, typer.Option("--goals", help="how many of the scenario's goals to run (1..30)")] = 5,
        seed: Annotated[int, typer.Option("--seed", help="scenario and run seed")] = 0,
    ) -> None:
        """Run the S4 dense-clutter demo offline (rules policy, embedded memory); print a result table."""
        import numpy as np
        from rich.console import Console
        from rich.table import Table

        from robonav.agent.runner import RunConfig, open_run_memory, run_scene
        from robonav.bench.trajectory_figure import render_trajectory
        from robonav.commands.common import prepare_out_dir
        from robonav.errors import InputError
        from robonav.jsonio import write_json
        from robonav.perception.pictures import write_pictures
        from robonav.record.files import write_run_outputs
        from robonav.world.scenarios import N_GOALS, generate_scenario

        if not 1 <= goals <= N_GOALS:
            raise InputError(f"--goals must be in 1..{N_GOALS}, got {goals}")
        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        console = Console(width=None if Console().is_terminal else 150)
        prepare_out_dir(out, ("summary.json", "trajectory.png"))
        scene = generate_scenario(DEMO_SCENARIO, seed)
        mem_dir = out / "memory"
        shutil.rmtree(mem_dir, ignore_errors=True)
        cfg = RunConfig(agent="rules", seed=seed, memory=str(mem_dir))
        memory, memory_error = open_run_memory(cfg, lambda m: console.print(m))
        console.print(f"[bold]RoboNav-Arm demo[/]: scenario {DEMO_SCENARIO} ({scene.name}, {len(scene.objects)} objects), "
                      f"{goals} goal(s), rules policy, memory {mem_dir}")
        table = Table(title=f"{DEMO_SCENARIO} dense clutter, seed {seed}")
        for col in ("goal", "xyz [m]", "result", "planners", "planning [s]", "execution [s]", "min clearance [m]",
                    "contacts", "reach error [mm]"):
            table.add_column(col)
        rows, moved = [], None
        try:
            for i in range(goals):
                goal = scene.goal(i)
                record, ep = run_scene(scene, goal, cfg, scenario=DEMO_SCENARIO, memory=memory,
                                       memory_error=memory_error)
                gdir = out / f"goal_{i:02d}"
                write_run_outputs(gdir, scene, record, ep.state.report)
                if i == 0 and ep.state.perception is not None:
                    write_pictures(ep.state.perception, out / "perception", scene)
                if moved is None and (record.get("executed") or {}).get("q"):
                    moved = record
                fail = record.get("failure") or {}
                result = "[green]reached[/]" if record["success"] else f"[yellow]refused: {fail.get('kind')}[/]"
                if record.get("collided"):
                    result = "[red]CONTACT[/]"
                clear = record.get("min_clearance_m")
                err = record.get("reached_error_m")
                table.add_row(str(i), "(" + ", ".join(f"{v:.2f}" for v in record["goal"]) + ")", result,
                              ", ".join(record.get("planner_used") or []) or "-",
                              f"{record['planning_time_s']:.2f}", f"{record['execution_time_s']:.2f}",
                              "-" if clear is None else f"{clear:.3f}", "yes" if record.get("collided") else "no",
                              "-" if err is None or not record["success"] else f"{err * 1000:.2f}")
                rows.append({k: record.get(k) for k in ("goal", "success", "collided", "failure", "planner_used",
                                                         "planning_time_s", "execution_time_s", "min_clearance_m",
                                                         "reached_error_m", "replans", "trajectory_points")})
        finally:
            if memory is not None:
                memory.close()
        console.print(table)
        pictures = [str(out / f"goal_{i:02d}" / "motion.png") for i in range(goals)]
        if moved is not None:
            render_trajectory(scene, np.array(moved["executed"]["q"]), moved["goal"], out / "trajectory.png",
                              executed_t=np.array(moved["executed"]["t"]))
            pictures.append(str(out / "trajectory.png"))
        n_ok = sum(bool(r["success"]) for r in rows)
        n_contact = sum(bool(r["collided"]) for r in rows)
        write_json(out / "summary.json", {"scenario": DEMO_SCENARIO, "scene": scene.name, "seed": seed,
                                          "goals": rows, "reached": n_ok, "contacts": n_contact})
        console.print(f"{n_ok}/{goals} goals reached, {n_contact} with contact; pictures: {out}/goal_*/motion.png, "
                      f"{out}/trajectory.png, {out}/perception/overlay.png; summary {out / 'summary.json'}")
        raise typer.Exit(1 if n_contact else 0)
