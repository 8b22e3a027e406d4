"""``robonav model-path``, ``robonav fk``, ``robonav ik``, ``robonav scenario``."""

from __future__ import annotations

import json
import math
from typing import Annotated

import numpy as np
import typer

from robonav.errors import InputError


def register(app: typer.Typer) -> None:
    @app.command("model-path")
    def model_path() -> None:
        """Print the path of the robot's MJCF file (Kinova Gen3 7-DOF + Robotiq 2F-85)."""
        from robonav.robot.model import MODEL_PATH

        typer.echo(str(MODEL_PATH))

    @app.command("fk")
    def fk(
        q: Annotated[tuple[float, float, float, float, float, float, float],
                     typer.Option("--q", help="7 joint angles Q1 ... Q7 [rad] after one --q, Kinova order/signs")],
    ) -> None:
        """Forward kinematics: print the TCP position [m] and orientation (wxyz) as JSON."""
        if not all(math.isfinite(v) for v in q):
            raise InputError(f"--q: expected 7 finite joint angles [rad], got {list(q)}")
        from robonav.robot.kinematics import Kinematics

        kin = Kinematics()
        qa = np.array(q, dtype=float)
        if not kin.robot.within_limits(qa):
            lo, hi = kin.robot.q_lower, kin.robot.q_upper
            bad = [f"q{j + 1}={qa[j]:.4f} not in [{lo[j]:.4f}, {hi[j]:.4f}]" for j in range(7) if not lo[j] <= qa[j] <= hi[j]]
            raise InputError("--q: outside the joint limits: " + ", ".join(bad))
        pos, quat = kin.fk(qa)
        typer.echo(json.dumps({"tcp_position": [round(float(v), 6) for v in pos],
                               "tcp_quat_wxyz": [round(float(v), 6) for v in quat]}))

    @app.command("ik")
    def ik(
        goal: Annotated[tuple[float, float, float], typer.Option("--goal", help="TCP position X Y Z [m], base frame")],
        quat: Annotated[tuple[float, float, float, float] | None,
                        typer.Option("--quat", help="orientation W X Y Z (default: grasp orientation)")] = None,
        seeds: Annotated[int, typer.Option(min=1, max=64, help="IK restarts")] = 8,
        seed: int = 0,
    ) -> None:
        """Inverse kinematics: print the joint solutions (nearest to home first) as JSON."""
        if not all(math.isfinite(v) for v in goal):
            raise InputError(f"--goal: expected 3 finite numbers X Y Z [m], got {list(goal)}")
        if quat is not None:
            norm = math.hypot(*quat)   # no overflow for huge components
            if not (all(math.isfinite(v) for v in quat) and 1e-9 < norm < math.inf):
                raise InputError(f"--quat: expected 4 finite numbers W X Y Z with a nonzero norm, got {list(quat)}")
            quat = tuple(v / norm for v in quat)
        from robonav.robot.kinematics import Kinematics

        res = Kinematics().ik(np.array(goal), quat_wxyz=quat, n_seeds=seeds, rng=np.random.default_rng(seed))
        typer.echo(json.dumps({"reachable": res.reachable, "solutions": [[round(float(v), 6) for v in s] for s in res.solutions],
                               "best_position_error_m": res.best_position_error_m}))
        if not res.reachable:
            raise typer.Exit(1)

    @app.command("scene-check")
    def scene_check(
        scene_file: Annotated[str, typer.Argument(help="a robonav-scene/1 JSON file")],
        seed: int = 0,
    ) -> None:
        """Validate a scene file; list its objects (inside/outside the workspace) and goal reachability."""
        from rich.console import Console
        from rich.table import Table
        from rich.text import Text

        from robonav.robot.kinematics import Kinematics
        from robonav.world.scene import load_scene
        from robonav.world.workspace import footprint_in_workspace

        scene = load_scene(scene_file)
        console = Console()
        # text from the file is shown as text: never as rich markup ("[/]", "[link=...]")
        table = Table(title=Text(f"scene '{scene.name}': {len(scene.objects)} objects"))
        for col in ("id", "label", "shape", "support point [m]", "workspace", "moving"):
            table.add_column(col)
        for o in scene.objects:
            inside = footprint_in_workspace(o.position, o.footprint_radius, o.position[2])
            table.add_row(Text(o.id), Text(o.label), o.shape, "(" + ", ".join(f"{v:.3f}" for v in o.position) + ")",
                          "inside" if inside else "outside", "yes" if o.moving else "")
        console.print(table)
        kin = Kinematics()
        start = scene.start_q(kin.robot)
        goals = Table(title="goals (IK with the grasp orientation; obstacles not considered here)")
        for col in ("#", "position [m]", "reachable"):
            goals.add_column(col)
        for i in range(len(scene.goals)):
            g = scene.goal(i)
            res = kin.ik(np.array(g.position), quat_wxyz=g.quat_wxyz, start=start, max_solutions=1,
                         rng=np.random.default_rng(seed))
            goals.add_row(str(i), "(" + ", ".join(f"{v:.3f}" for v in g.position) + ")", "yes" if res.reachable else "NO")
        console.print(goals)

    @app.command("scenario")
    def scenario(
        name: Annotated[str, typer.Argument(help="S1 empty, S2 outside only, S3 sparse, S4 dense, S5 dense + moving")],
        seed: Annotated[int, typer.Option(help="generator seed")] = 0,
    ) -> None:
        """Print a generated scenario as a robonav-scene/1 JSON scene file."""
        from robonav.world.scenarios import generate_scenario

        typer.echo(generate_scenario(name, seed).to_json())
