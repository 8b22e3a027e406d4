"""``robonav run``: perceive, decide, plan, execute, replan; write DIR/result.json + DIR/motion.png.

Exit codes: 0 success (goal reached, no contact), 1 safe refusal or failure, 2 bad input (nothing
executed).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run(
        out: Annotated[Path, typer.Option("--out", help="output directory (result.json, motion.png, scene_report.json)")],
        scene_file: Annotated[Path | None, typer.Option("--scene", help="robonav-scene/1 JSON file")] = None,
        scenario: Annotated[str | None, typer.Option("--scenario", help="generate S1..S5 instead of --scene")] = None,
        goal_index: Annotated[int | None, typer.Option("--goal-index", help="goal of the scene (default 0)")] = None,
        goal: Annotated[tuple[float, float, float] | None, typer.Option("--goal", help="goal TCP position X Y Z [m], base frame")] = None,
        agent: Annotated[str, typer.Option("--agent", help="decision backend: rules | openai | llamacpp")] = "rules",
        memory: Annotated[str | None, typer.Option("--memory", help="experience memory: a directory (embedded ChromaDB) or http://HOST:PORT (chroma run)")] = None,
        seed: Annotated[int, typer.Option("--seed", help="run seed (noise, planners, LLM); also the scenario seed")] = 0,
        scenario_seed: Annotated[int | None, typer.Option("--scenario-seed", help="scenario seed when it differs from --seed")] = None,
        detector: Annotated[str, typer.Option("--detector", help="perception detector: geometric | oracle (ablation: true segmentation)")] = "geometric",
        no_noise: Annotated[bool, typer.Option("--no-noise", help="noise-free depth")] = False,
        llm_base_url: Annotated[str | None, typer.Option("--llm-base-url", help="OpenAI-compatible endpoint (default $OPENAI_BASE_URL)")] = None,
        llm_model: Annotated[str | None, typer.Option("--llm-model", help="model name (openai; default $ROBONAV_LLM_MODEL) or GGUF path (llamacpp)")] = None,
        llm_api_key: Annotated[str | None, typer.Option("--llm-api-key", help="API key (prefer $OPENAI_API_KEY: command lines are visible to other users)", show_default=False)] = None,
        llm_timeout: Annotated[float, typer.Option("--llm-timeout", help="seconds per decision step for the LLM (retry included)")] = 30.0,
        llm_json_mode: Annotated[str | None, typer.Option("--llm-json-mode", help="openai: object (response_format json_object, default) | schema (+ the step's JSON schema, llama.cpp-python servers) | off")] = None,
        llm_prompt: Annotated[str | None, typer.Option("--llm-prompt", help="the decision prompt: compact (small local models; the llamacpp default) | full (the paper's, the openai default)")] = None,
        on_llm_failure: Annotated[str, typer.Option("--on-llm-failure", help="rules: the rules policy takes the step; abort: refuse safely (failure llm_unavailable)")] = "rules",
        scene_analysis: Annotated[bool, typer.Option("--scene-analysis/--no-scene-analysis", help="LLM backends: also ask the paper's Scene Analysis Prompt after each perception (advisory, recorded)")] = False,
        max_steps: Annotated[int, typer.Option("--max-steps", help="decision step budget")] = 20,
        max_plans: Annotated[int, typer.Option("--max-plans", help="plan calls per episode (a plan a tracked mover "
                                                "stopped gives its call back, up to 4 times: the waits budget)")] = 5,
        kappa_threshold: Annotated[float | None, typer.Option("--kappa-threshold", help="memory retrieval threshold on kappa (default 0.5)")] = None,
        unknown_space: Annotated[bool, typer.Option("--unknown-space/--no-unknown-space", help="treat space hidden from the camera as occupied (default); --no-unknown-space plans on the detections alone (ablation)")] = True,
        tracker: Annotated[str, typer.Option("--tracker", help="moving obstacles during execution: perception (the camera, default) | oracle (ablation: the simulator's truth)")] = "perception",
        velocity: Annotated[float | None, typer.Option("--velocity", help="force the velocity scale of every plan (0.05..1.0); default: the agent decides")] = None,
        memory_readonly: Annotated[bool, typer.Option("--memory-readonly", help="query memory but do not store this run")] = False,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="only the summary line")] = False,
        bag: Annotated[Path | None, typer.Option("--bag", help="perception starts from this ROS 2 bag's frames (directory, .mcap or .db3), the arm from its joint state; --scene/--scenario (optional) is then the simulated truth the motion is executed and judged in, else none (an empty world; give --goal)")] = None,
        bag_tolerance: Annotated[float, typer.Option("--bag-tolerance", help="pairing tolerance of --bag's stamps [s]")] = 0.02,
        bag_topic: Annotated[list[str] | None, typer.Option("--bag-topic", help="override a topic or frame id of --bag, NAME=VALUE (see robonav record --help)")] = None,
        trajectory_out: Annotated[Path | None, typer.Option("--trajectory-out", help="also write the executed motion as a trajectory_msgs/JointTrajectory bag (a new directory)")] = None,
        trajectory_storage: Annotated[str, typer.Option("--trajectory-storage", help="storage of --trajectory-out: mcap | sqlite3")] = "mcap",
    ) -> None:
        """Plan and execute one goal of a scene with the decision agent; write DIR/result.json."""
        from robonav.agent.runner import RunConfig, run_scene, validate_config
        from robonav.commands.bag import check_bag_options, read_bag_frames
        from robonav.commands.common import (
            check_goal_options,
            check_out_dir,
            check_scene_options,
            goal_from_options,
            prepare_out_dir,
            scene_from_options,
        )
        from robonav.errors import InputError
        from robonav.record.files import RUN_FILES, write_run_outputs
        from robonav.robot.model import load_robot
        from robonav.sensing.rosbag_io import check_new_bag_path, check_storage
        from robonav.text import printable
        from robonav.world.scene import Scene

        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        cfg = RunConfig(agent=agent.strip().lower(), seed=seed, detector=detector, noise=not no_noise, memory=memory,
                        memory_write=not memory_readonly, kappa_threshold=kappa_threshold, llm_base_url=llm_base_url,
                        llm_api_key=llm_api_key, llm_model=llm_model, llm_timeout_s=llm_timeout, llm_json_mode=llm_json_mode, llm_prompt=llm_prompt,
                        on_llm_failure=on_llm_failure, scene_analysis=scene_analysis, max_steps=max_steps,
                        max_plans=max_plans, velocity_scale_override=velocity,
                        unknown_space=unknown_space, tracker=tracker.strip().lower())
        validate_config(cfg)   # the options first: a generated scenario takes seconds
        topics = check_bag_options(bag, bag_topic, bag_tolerance, cfg.detector)
        if trajectory_out is not None:
            check_storage(trajectory_storage, "--trajectory-storage")
            check_new_bag_path(trajectory_out, "--trajectory-out")
        truth = bag is None or scene_file is not None or scenario is not None
        if truth:
            check_scene_options(scene_file, scenario)
        elif goal is None:
            raise InputError("run --bag without --scene/--scenario needs --goal X Y Z (a bag has no goals)")
        check_goal_options(goal_index, list(goal) if goal is not None else None)
        check_out_dir(out, RUN_FILES)
        if truth:
            scn = scene_from_options(scene_file, scenario, seed if scenario_seed is None else scenario_seed)
        else:   # no truth: the motion runs in a world without objects
            scn = Scene(format="robonav-scene/1", name=f"bag {printable(bag.name, 100) or 'recording'} (no truth)")
        frames = None
        if bag is not None:
            frames = read_bag_frames(bag, topics, bag_tolerance, cfg.noise).frames
            scn = scn.model_copy(update={"start": [float(v) for v in frames[0].q]})
        g = goal_from_options(scn, goal_index, list(goal) if goal is not None else None)
        scn.start_q(load_robot())   # a start beyond the joint limits is bad input, refused now
        prepare_out_dir(out, RUN_FILES)   # before anything moves: a bad --out is refused, not found out afterwards

        def log(msg: str) -> None:   # messages quote server errors and LLM text: printable only
            if not quiet or msg.startswith("warning"):
                typer.echo(printable(msg, 2000), err=True)

        record, ep = run_scene(scn, g, cfg, scenario=scenario.upper() if scenario else None, log=log, frames=frames,
                               frames_source=None if bag is None else f"bag {bag}", truth=truth)
        paths = write_run_outputs(out, scn, record, ep.state.report)
        if trajectory_out is not None:
            from robonav.record.trajectory import write_trajectory

            write_trajectory(trajectory_out, ep.executed_t, ep.executed_q, storage=trajectory_storage,
                             stamp_s=frames[0].stamp_s if frames else 0.0)
        mem = record.get("memory") or {}
        mem_note = ""
        if memory is not None:
            mem_note = (f", memory {'unavailable (' + str(mem.get('reason')) + ')' if not mem.get('available') else 'ok'}"
                        f"{', seeded from ' + mem['seeded_from'][:8] if mem.get('seeded_from') else ''}")
        if record["success"]:
            typer.echo(f"success: reached {record['goal']} (error {record['reached_error_m']:.4f} m), "
                       f"{len(record['planner_used'])} plan(s) [{', '.join(record['planner_used'])}], "
                       f"min clearance {record['min_clearance_m']:.3f} m{'' if truth else ' (no truth: a world without objects)'}, "
                       f"{record['fallbacks']} fallback(s){mem_note} "
                       f"-> {paths['result']}")
            raise typer.Exit(0)
        f = record.get("failure") or {}
        typer.echo(printable(f"refused/failed: {f.get('kind')}: {f.get('message')}{mem_note} -> {paths['result']}", 4000),
                   err=False)
        sys.stdout.flush()
        raise typer.Exit(1)
