"""``robonav memory stats|search|clear --memory SPEC``: inspect and manage the CMRM store.

SPEC is a directory (embedded ChromaDB) or ``http://HOST:PORT`` (a ``chroma run`` server).
An unreachable store prints one line and exits 1.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

MemoryOpt = Annotated[str, typer.Option("--memory", help="a directory (embedded ChromaDB) or http://HOST:PORT")]


def _open(spec: str, threshold: float | None = None, read_only: bool = False):
    from robonav.agent.runner import check_memory_spec
    from robonav.memory.descriptor import KAPPA_THRESHOLD
    from robonav.memory.store import MemoryUnavailable, open_memory

    check_memory_spec(spec)
    if "://" not in spec and not Path(spec).is_dir():
        typer.echo(f"error: no memory store at {spec}", err=True)
        raise typer.Exit(1)
    try:
        return open_memory(spec, threshold=threshold or KAPPA_THRESHOLD, read_only=read_only)
    except MemoryUnavailable as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None


def register(app: typer.Typer) -> None:
    mem_app = typer.Typer(help="Inspect and manage the experience memory (CMRM, ChromaDB).", no_args_is_help=True,
                          rich_markup_mode=None)
    app.add_typer(mem_app, name="memory")

    @mem_app.command("stats")
    def stats(memory: MemoryOpt, as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False) -> None:
        """Entries, successes / failures, planners that worked, descriptor size."""
        from robonav.memory.store import MemoryUnavailable

        store = _open(memory, read_only=True)
        try:
            s = store.stats()
        except MemoryUnavailable as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(1) from None
        finally:
            store.close()
        if as_json:
            typer.echo(json.dumps(s, indent=2))
            return
        typer.echo(f"{s['store']} store {s['spec']} (collection {s['collection']}): {s['entries']} entries, "
                   f"{s['successes']} successful ({s['with_trajectory']} with a trajectory), {s['failures']} failed; "
                   f"planners that worked: " + (", ".join(f"{k} x{v}" for k, v in sorted(s["planners"].items())) or "-")
                   + f"; descriptor {s['descriptor_dim']} values, kappa threshold {s['kappa_threshold']}"
                   + (f"; {s['unreadable']} entries could not be read (damaged store)" if s["unreadable"] else ""))

    @mem_app.command("search")
    def search(
        memory: MemoryOpt,
        scene_file: Annotated[Path | None, typer.Option("--scene", help="robonav-scene/1 file")] = None,
        scenario: Annotated[str | None, typer.Option("--scenario", help="S1..S5 instead of --scene")] = None,
        seed: Annotated[int, typer.Option("--seed", help="scenario seed and perception seed")] = 0,
        goal_index: Annotated[int | None, typer.Option("--goal-index", help="goal of the scene (default 0)")] = None,
        goal: Annotated[tuple[float, float, float] | None, typer.Option("--goal", help="goal X Y Z [m]")] = None,
        k: Annotated[int, typer.Option("--k", help="how many entries", min=1, max=100)] = 5,
        threshold: Annotated[float | None, typer.Option("--threshold", help="kappa threshold (default 0.5; 0 lists the nearest whatever their similarity)")] = None,
        source: Annotated[str, typer.Option("--from", help="describe the scene as perceived (geometric detector) or from the scene file's truth")] = "perceived",
        as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
    ) -> None:
        """The entries most similar (kappa) to a scene + goal, as the agent would retrieve them."""
        from robonav.commands.common import goal_from_options, scene_from_options
        from robonav.errors import InputError
        from robonav.memory.store import MemoryUnavailable
        from robonav.robot.model import load_robot
        from robonav.text import printable

        if source not in ("perceived", "truth"):
            raise InputError(f"--from {source!r}: expected perceived or truth")
        if threshold is not None and not 0.0 <= threshold <= 1.0:
            raise InputError(f"--threshold must be in [0, 1], got {threshold}")
        sc = scene_from_options(scene_file, scenario, seed)
        g = goal_from_options(sc, goal_index, list(goal) if goal is not None else None)
        q = sc.start_q(load_robot())
        store = _open(memory, read_only=True)   # a missing or broken store is reported before perceiving
        try:
            if source == "truth":
                from robonav.world.primitives import primitives_from_scene

                obstacles = primitives_from_scene(sc)
            else:
                from robonav.perception import perceive_world
                from robonav.world.simulator import SimWorld

                world = SimWorld(sc)
                world.reset(q)
                obstacles = list(perceive_world(world, q, g.position, seed=seed).primitives)
            hits = store.query(obstacles, q, g.position, k=k, threshold=threshold)
        except MemoryUnavailable as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(1) from None
        finally:
            store.close()
        rows = [h.summary() for h in hits]
        if as_json:
            typer.echo(json.dumps(rows, indent=2))
            return
        if not rows:
            typer.echo(f"no entry with kappa >= {store.threshold if threshold is None else threshold}")
            return
        for r in rows:   # entries come from a store others may write: printable only
            typer.echo(printable(f"kappa {r['kappa']:.3f}  {r['id'][:12]}  scene {r['scene']}  "
                       f"{'success' if r['success'] else 'failure'}  planner {r['planner']}  v {r['velocity_scale']}  "
                       f"margin {r['safety_margin_m']}  failed {','.join(r['failed_planners']) or '-'}  "
                       f"tau {r['trajectory_points']} pts", 1000))

    @mem_app.command("clear")
    def clear(memory: MemoryOpt,
              yes: Annotated[bool, typer.Option("--yes", help="really delete every entry")] = False) -> None:
        """Delete every entry of the store (asks for --yes)."""
        from robonav.errors import InputError
        from robonav.memory.store import MemoryUnavailable

        if not yes:
            raise InputError(f"memory clear deletes every entry of {memory}: add --yes to confirm")
        store = _open(memory)
        try:
            n = store.clear()
        except MemoryUnavailable as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(1) from None
        finally:
            store.close()
        typer.echo(f"cleared {n} entries from {memory}")
