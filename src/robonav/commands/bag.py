"""``robonav record`` (the simulator's frames -> a ROS 2 bag) and the ``--bag`` options that
``perceive`` and ``run`` share (a bag's frames -> perception).

Frame ``i`` of a recording is the frame ``robonav perceive --seed (SEED + i)`` perceives live (the
same scene, start configuration, camera and noise draw), stamped ``i / 30`` s: nothing moves while
recording (the scene before execution). Topics, frames, encodings: :mod:`robonav.sensing.bag`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from robonav.errors import InputError

#: ``--bag-topic NAME=VALUE`` names (the fields of robonav.sensing.bag.BagTopics).
TOPIC_HELP = ("override a topic or frame id of the bag, NAME=VALUE, repeatable; NAME: rgb, depth, camera_info, "
              "joint_states, tf_static, base_frame, camera_link_frame, camera_frame")


def bag_topics(overrides: list[str] | None):
    """:class:`robonav.sensing.bag.BagTopics` with ``NAME=VALUE`` overrides (checked)."""
    from robonav.sensing.bag import BagTopics

    names = [f.name for f in dataclasses.fields(BagTopics)]
    values = {}
    for item in overrides or []:
        name, sep, value = str(item).partition("=")
        name, value = name.strip(), value.strip()
        if not sep or name not in names:
            raise InputError(f"--bag-topic: expected NAME=VALUE with NAME one of {', '.join(names)}, got {item!r}")
        if not value or not value.isprintable() or any(c.isspace() for c in value):
            raise InputError(f"--bag-topic {name}: expected a topic name or frame id without spaces, got {value!r}")
        values[name] = value
    return BagTopics(**values)


def check_bag_options(bag: Path | None, topic_overrides: list[str] | None, tolerance_s: float, detector: str):
    """The options of ``--bag`` checked before the bag is read; returns the topics."""
    topics = bag_topics(topic_overrides)
    if bag is None:
        if topic_overrides:
            raise InputError("--bag-topic needs --bag FILE")
        return topics
    if not (tolerance_s >= 0 and tolerance_s < float("inf")):
        raise InputError(f"--bag-tolerance must be a finite number >= 0 [s], got {tolerance_s}")
    if detector == "oracle":
        raise InputError("--detector oracle needs the simulator's segmentation; a recording (--bag) has none")
    return topics


def read_bag_frames(bag: Path, topics, tolerance_s: float, noise: bool, max_frames: int | None = None):
    """The frames of ``--bag`` (their depth declared D435-like, or ideal with ``--no-noise``)."""
    from robonav.sensing.bag import MAX_FRAMES, read_bag
    from robonav.sensing.noise import D435

    return read_bag(bag, topics, tolerance_s=tolerance_s, max_frames=max_frames or MAX_FRAMES,
                    sensor=D435 if noise else None)


def register(app: typer.Typer) -> None:
    @app.command("record")
    def record_cmd(
        out: Annotated[Path, typer.Option("--out", help="the new bag: a directory (rosbag2: metadata.yaml + one storage file)")],
        scene: Annotated[Path | None, typer.Option("--scene", help="robonav-scene/1 file")] = None,
        scenario: Annotated[str | None, typer.Option("--scenario", help="S1..S5 instead of --scene")] = None,
        seed: Annotated[int, typer.Option("--seed", help="scenario seed; frame i uses noise seed SEED + i")] = 0,
        frames: Annotated[int, typer.Option("--frames", help="frames to record (30 Hz stamps)")] = 1,
        storage: Annotated[str, typer.Option("--storage", help="mcap | sqlite3")] = "mcap",
        depth_encoding: Annotated[str, typer.Option("--depth-encoding", help="16UC1 (mm) | 32FC1 (m)")] = "16UC1",
        rgb_encoding: Annotated[str, typer.Option("--rgb-encoding", help="rgb8 | bgr8")] = "rgb8",
        noise: Annotated[bool, typer.Option("--noise/--no-noise", help="depth sensor noise (on by default)")] = True,
        topic: Annotated[list[str] | None, typer.Option("--bag-topic", help=TOPIC_HELP)] = None,
    ) -> None:
        """Record the simulated camera's frames (RGB, depth, camera info, joint state, static transform) as a ROS 2 bag."""
        from robonav.commands.common import check_scene_options, scene_from_options
        from robonav.sensing.bag import DEPTH_ENCODINGS, RECORD_RATE_HZ, RGB_ENCODINGS
        from robonav.sensing.rosbag_io import check_new_bag_path, check_storage

        if seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {seed}")
        if not 1 <= frames <= 300:
            raise InputError(f"--frames must be in [1, 300], got {frames}")
        if depth_encoding not in DEPTH_ENCODINGS:
            raise InputError(f"--depth-encoding: unknown {depth_encoding!r} (valid: {', '.join(DEPTH_ENCODINGS)})")
        if rgb_encoding not in RGB_ENCODINGS:
            raise InputError(f"--rgb-encoding: unknown {rgb_encoding!r} (valid: {', '.join(RGB_ENCODINGS)})")
        check_storage(storage)
        topics = bag_topics(topic)
        check_scene_options(scene, scenario)
        check_new_bag_path(out)
        sc = scene_from_options(scene, scenario, seed)

        import numpy as np

        from robonav.robot import load_robot
        from robonav.sensing.bag import write_bag
        from robonav.sensing.sim_camera import sim_camera
        from robonav.world.simulator import SimWorld

        world = SimWorld(sc)
        world.reset(sc.start_q(load_robot()))
        camera = sim_camera(world)
        shots = []
        for i in range(frames):   # the rng of `perceive --seed SEED+i`: the same frame as live
            f = camera.capture(np.random.default_rng([seed + i, 3]), noise=noise)
            shots.append(dataclasses.replace(f, stamp_s=f.stamp_s + i / RECORD_RATE_HZ))
        write_bag(out, shots, storage=storage, depth_encoding=depth_encoding, rgb_encoding=rgb_encoding, topics=topics)
        typer.echo(f"recorded {frames} frame(s) of {sc.name} ({storage}, depth {depth_encoding}, {rgb_encoding}) -> {out}")
