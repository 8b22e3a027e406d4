"""``robonav perceive`` (one scene -> scene_report.json + pictures) and ``robonav perceive-eval``
(the perception benchmark over seeded scenario sets)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robonav.errors import InputError


def register(app: typer.Typer) -> None:
    @app.command("perceive")
    def perceive_cmd(
        out: Annotated[Path, typer.Option("--out", help="output directory")],
        scene: Annotated[Path | None, typer.Option("--scene", help="robonav-scene/1 file")] = None,
        scenario: Annotated[str | None, typer.Option("--scenario", help="S1..S5 instead of --scene")] = None,
        seed: Annotated[int, typer.Option("--seed", help="scenario seed and sensor-noise seed")] = 0,
        detector: Annotated[str, typer.Option("--detector", help="geometric (default) | oracle (ablation)")] = "geometric",
        noise: Annotated[bool, typer.Option("--noise/--no-noise", help="depth sensor noise (on by default)")] = True,
        goal_index: Annotated[int | None, typer.Option("--goal-index", help="goal of the scene (default 0)")] = None,
        goal: Annotated[tuple[float, float, float] | None, typer.Option("--goal", help="goal X Y Z [m] instead of --goal-index")] = None,
        bag: Annotated[Path | None, typer.Option("--bag", help="perceive a frame of this ROS 2 bag (directory, .mcap or .db3) instead of the simulator's camera; --scene/--scenario then only give the goal and the truth drawn in overlay.png")] = None,
        bag_frame: Annotated[int, typer.Option("--bag-frame", help="which frame of --bag (0 = the first)")] = 0,
        bag_tolerance: Annotated[float, typer.Option("--bag-tolerance", help="pairing tolerance of --bag's stamps [s]")] = 0.02,
        bag_topic: Annotated[list[str] | None, typer.Option("--bag-topic", help="override a topic or frame id of --bag, NAME=VALUE (see robonav record --help)")] = None,
    ) -> None:
        """Perceive a scene from the fixed RGB-D camera (or a recorded frame, --bag); write scene_report.json, rgb/depth/masks/overlay.png."""
        from robonav.commands.bag import check_bag_options, read_bag_frames
        from robonav.commands.common import (
            check_goal_options,
            check_out_dir,
            check_scene_options,
            goal_from_options,
            prepare_out_dir,
            scene_from_options,
        )
        from robonav.perception import DETECTORS

        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        if detector not in DETECTORS:
            raise InputError(f"--detector: unknown detector {detector!r} (valid: {', '.join(DETECTORS)})")
        files = ("scene_report.json", "rgb.png", "depth.png", "masks.png", "overlay.png")
        topics = check_bag_options(bag, bag_topic, bag_tolerance, detector)
        if bag is not None and bag_frame < 0:
            raise InputError(f"--bag-frame must be >= 0, got {bag_frame}")
        if bag is None or scene is not None or scenario is not None:
            check_scene_options(scene, scenario)
        check_goal_options(goal_index, list(goal) if goal is not None else None)
        if bag is not None and scene is None and scenario is None and goal_index is not None:
            raise InputError("--goal-index needs --scene or --scenario (a bag has no goals); give --goal X Y Z")
        check_out_dir(out, files)
        sc = None if scene is None and scenario is None else scene_from_options(scene, scenario, seed)
        g = None
        if goal is not None or (sc is not None and (sc.goals or goal_index is not None)):
            g = goal_from_options(sc, goal_index, list(goal) if goal is not None else None)
        frames = None
        if bag is not None:
            frames = read_bag_frames(bag, topics, bag_tolerance, noise, max_frames=bag_frame + 1).frames
            if bag_frame >= len(frames):
                raise InputError(f"--bag-frame {bag_frame}: the bag has {len(frames)} frame(s)")
        prepare_out_dir(out, files)

        from robonav.perception import perceive, perceive_world
        from robonav.perception.pictures import write_pictures
        from robonav.robot import load_robot
        from robonav.world.simulator import SimWorld

        if frames is not None:
            p = perceive(frames[bag_frame], g, detector=detector, seed=seed)
        else:
            robot = load_robot()
            world = SimWorld(sc)
            q = sc.start_q(robot)
            world.reset(q)
            p = perceive_world(world, q, g, detector=detector, seed=seed, noise=noise)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scene_report.json").write_text(p.report.to_json() + "\n")
        write_pictures(p, out, scene=sc)
        r = p.report
        typer.echo(f"{r.workspace_summary}; safe_to_move={r.safe_to_move}; "
                   f"{1000 * r.timing_s.get('total', 0):.0f} ms -> {out}/scene_report.json")

    @app.command("perceive-eval")
    def perceive_eval_cmd(
        scenarios: Annotated[str, typer.Option("--scenarios", help="comma-separated, e.g. S2,S3,S4")] = "S2,S3,S4",
        scenes: Annotated[int, typer.Option("--scenes", help="scenes per scenario (seeds 0..N-1)")] = 20,
        detector: Annotated[str, typer.Option("--detector", help="geometric | oracle")] = "geometric",
        noise: Annotated[bool, typer.Option("--noise/--no-noise")] = True,
        seed: Annotated[int, typer.Option("--seed", help="first scenario seed")] = 0,
        out: Annotated[Path | None, typer.Option("--out", help="write eval.json and rows.jsonl here")] = None,
    ) -> None:
        """Perception benchmark: recall, precision, support-point / size error, shape, zone, coverage, ms/frame."""
        from robonav.perception import DETECTORS
        from robonav.world.scenarios import scenario_names

        names = [s.strip().upper() for s in scenarios.split(",") if s.strip()]
        bad = [s for s in names if s not in scenario_names()]
        if not names or bad:
            raise InputError(f"--scenarios: unknown {', '.join(bad) or '(none given)'} (valid: {', '.join(scenario_names())})")
        if scenes < 1:
            raise InputError(f"--scenes must be >= 1, got {scenes}")
        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        if detector not in DETECTORS:
            raise InputError(f"--detector: unknown detector {detector!r} (valid: {', '.join(DETECTORS)})")
        if out is not None:
            from robonav.commands.common import prepare_out_dir

            prepare_out_dir(out, ("eval.json", "rows.jsonl"))
        from robonav.bench.perception_eval import print_summary, run_benchmark, write_results

        result = run_benchmark(names, scenes, detector=detector, noise=noise, first_seed=seed, progress=True)
        print_summary(result)
        if out is not None:
            write_results(result, out)
            typer.echo(f"wrote {out}/eval.json and {out}/rows.jsonl")
