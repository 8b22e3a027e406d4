"""``robonav gui``: the browser GUI (viser). Binds 127.0.0.1 unless ``--host`` says otherwise."""

from __future__ import annotations

import ipaddress
import math
import socket
from pathlib import Path
from typing import Annotated

import typer

from robonav.errors import InputError


def check_host(host: str) -> str:
    """``host`` must be an address or a name this machine resolves (nothing is bound yet)."""
    host = host.strip()
    if not host:
        raise InputError("--host: empty (use 127.0.0.1 for this machine only, 0.0.0.0 for every interface)")
    try:
        ipaddress.ip_address(host)
        return host
    except ValueError:
        pass
    try:
        socket.getaddrinfo(host, None)
    except socket.gaierror as e:
        raise InputError(f"--host {host}: cannot resolve it ({e.strerror})") from None
    return host


def check_port_free(host: str, port: int) -> None:
    """Refuse a port another process listens on (viser would silently move to the next one)."""
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise InputError(f"--host {host}: cannot resolve it ({e.strerror})") from None
    for family, socktype, proto, _, addr in infos[:1]:
        with socket.socket(family, socktype, proto) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as the server does
            try:
                s.bind(addr)
            except OSError as e:
                raise InputError(f"--port {port}: cannot listen on {host}:{port} ({e.strerror}); "
                                 "choose another port, or 0 for any free one") from None


def register(app: typer.Typer) -> None:
    @app.command("gui")
    def gui(
        scene_file: Annotated[Path | None, typer.Option("--scene", help="a robonav-scene/1 JSON file")] = None,
        scenario: Annotated[str | None, typer.Option("--scenario", help="S1..S5 (default S4 when no --scene)")] = None,
        seed: Annotated[int, typer.Option("--seed", help="scenario seed, also the run's seed")] = 0,
        agent: Annotated[str, typer.Option("--agent", help="agent backend (rules, openai, llamacpp)")] = "rules",
        memory: Annotated[str | None, typer.Option("--memory", help="experience memory: PATH or http://HOST:PORT")] = None,
        velocity_scale: Annotated[float | None, typer.Option("--velocity-scale",
                                                             help="override the agent's velocity scale (0.05..1)")] = None,
        host: Annotated[str, typer.Option("--host", help="interface to bind; 127.0.0.1 keeps it on this machine")] = "127.0.0.1",
        port: Annotated[int, typer.Option("--port", help="TCP port (0: any free port)")] = 8080,
        open_: Annotated[Path | None, typer.Option("--open", help="a finished run's result.json to replay "
                                                   "(its scenario and seed, or --scene), or a bench "
                                                   "results.jsonl with --trial N (or FILE#N)")] = None,
        trial: Annotated[int | None, typer.Option("--trial", help="with --open results.jsonl: the trial record "
                                                  "to replay (0-based, in file order)")] = None,
        max_runs: Annotated[int, typer.Option("--max-runs", help="runs going on at once across all tabs")] = 2,
        realtime: Annotated[float, typer.Option("--realtime", help="pace live execution to this factor of real "
                                                "time (1: as fast as the real arm; 0.25: four times slower)")] = 1.0,
    ) -> None:
        """Browser GUI: set a goal, watch the agent perceive, decide, plan and execute (viser)."""
        if scene_file is not None and scenario is not None:
            raise InputError("give either --scene FILE or --scenario S1..S5, not both")
        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        if not (math.isfinite(realtime) and 0.01 <= realtime <= 100.0):
            raise InputError(f"--realtime must be in [0.01, 100], got {realtime}")
        if trial is not None and open_ is None:
            raise InputError(f"--trial {trial}: give the bench results file with --open FILE")
        if max_runs < 1:
            raise InputError(f"--max-runs must be >= 1, got {max_runs}")
        if not 0 <= port <= 65535:
            raise InputError(f"--port must be in 0..65535, got {port}")
        if velocity_scale is not None and not (math.isfinite(velocity_scale) and 0.05 <= velocity_scale <= 1.0):
            raise InputError(f"--velocity-scale must be in [0.05, 1.0], got {velocity_scale}")
        host = check_host(host)
        from robonav.gui.episode import check_agent

        agent = check_agent(agent)
        if scene_file is not None and not scene_file.is_file():
            raise InputError(f"--scene {scene_file}: no such file")
        try:
            import viser  # noqa: F401  (the optional GUI extra)
        except ImportError:
            raise InputError("the GUI needs viser: pip install 'robonav[gui]'") from None
        from robonav.gui.app import RoboNavGui, SceneChoice, serve_forever
        from robonav.gui.episode import open_record, view_from_record

        replay = None
        if open_ is not None:
            record = open_record(str(open_), trial)    # a bad file is refused before anything listens
            if scene_file is None and scenario is None:
                if not record.get("scenario"):
                    raise InputError(f"--open {open_}: the record names no scenario (it ran on a scene file "
                                     f"'{record.get('scene')}'); give that file with --scene")
                # a bench trial's scene is its scenario at scene_seed (its run seed may differ)
                scenario, seed = str(record["scenario"]), int(record.get("scene_seed", record.get("seed")) or 0)
            replay = view_from_record(record)
        choice = (SceneChoice(scenario=None, seed=seed, path=str(scene_file)) if scene_file is not None
                  else SceneChoice(scenario=(scenario or "S4").upper(), seed=seed))
        scene = choice.load()          # a bad scene is refused before anything listens
        check_port_free(host, port)
        app_ = RoboNavGui(scene, choice, agent=agent, host=host, port=port, memory=memory,
                          velocity_scale=velocity_scale, max_runs=max_runs, replay=replay,
                          realtime=realtime).start()
        typer.echo(f"RoboNav-Arm GUI: {app_.url}  (scene {scene.name}, agent {agent}; Ctrl-C to stop)")
        if host in ("0.0.0.0", "::"):
            typer.echo(f"  on this machine: http://127.0.0.1:{app_.port}")
        if host not in ("127.0.0.1", "::1", "localhost"):
            typer.echo(f"warning: listening on {host}: anyone who can reach this machine can drive the robot GUI",
                       err=True)
        serve_forever(app_)
