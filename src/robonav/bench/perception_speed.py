"""Perception speed benchmark (``robonav bench perception-speed``): where a frame's CPU goes.

For each scenario and seed the scene is generated, the arm put at its start and its renderer
warmed up (one render); then ``views`` frames are perceived into one
:class:`robonav.perception.scene_map.SceneMap` (the same camera pose and arm; sensor noise and
perception's random draws seeded by ``seed * 100 + view``), as the views of an episode fuse.
Each frame gives the process CPU time [ms] of every stage of
:func:`robonav.perception.pipeline.perceive` (``Perception.cpu``: self filter -- its robot
render included --, floor, fusion into the occupancy map, segmentation, fitting + completion,
bounding, the rest of the report), the map's own parts (``OccupancyMap.last.timings``: preparing
the rays, OctoMap's ray insertion, the node updates, reading the grid back) and the belief boxes
(``SceneMap.update``). ``cpu_total`` = perception + belief, the issue's "perception + fusion"
(the simulated sensor excluded); ``cpu_total_no_render`` leaves out the self filter's render of
the robot model (wall time of the render: a GPU's job on a real robot). The summary has, per
view class (``first``: a map's first view, ``later``: the rest) and over all frames, the median
and 90th percentile of each figure.
"""

from __future__ import annotations

import os
import time

import numpy as np

from robonav.bench.perception_eval import start_world
from robonav.perception.scene_map import SceneMap
from robonav.robot.model import load_robot
from robonav.world.scenarios import generate_scenario

#: Stages of ``Perception.cpu`` in pipeline order (``report`` there includes ``bound``; here it is the rest).
STAGES = ("self_filter", "floor", "fusion", "segment", "fit", "bound", "report")
MAP_PARTS = ("prepare", "rays", "updates", "read")


def frame_figures(p, scene_map: SceneMap) -> dict:
    """CPU ms per stage of one perceived frame ``p`` and of the belief update that followed."""
    cpu = {k: 1000 * v for k, v in p.cpu.items()}
    row = {f"cpu_{k}": cpu.get(k, 0.0) for k in STAGES}
    row["cpu_report"] = cpu.get("report", 0.0) - cpu.get("bound", 0.0)
    row.update({f"cpu_map_{k}": 1000 * p.occupancy.last.timings.get(k, 0.0) for k in MAP_PARTS})
    row["cpu_belief"] = 1000 * scene_map.timings.get("belief_cpu", 0.0)
    row["cpu_perception"] = 1000 * p.timings.get("cpu_perception", 0.0)
    row["cpu_total"] = row["cpu_perception"] + row["cpu_belief"]
    row["render_ms"] = 1000 * p.self_mask.render_s
    row["cpu_total_no_render"] = row["cpu_total"] - row["render_ms"]
    row["wall_total"] = 1000 * (p.timings.get("total", 0.0) + scene_map.timings.get("belief", 0.0))
    row["rays"] = p.occupancy.last.rays
    row["objects"] = len(p.report.objects)
    row["unknown_boxes"] = len(scene_map.unknown)
    return row


def run(scenarios: list[str], scenes: int, views: int = 2, first_seed: int = 0, robot=None) -> dict:
    """Perceive ``scenes`` scenes per scenario, ``views`` frames each; returns rows and summary."""
    robot = robot or load_robot()
    rows = []
    for name in scenarios:
        for seed in range(first_seed, first_seed + scenes):
            world, q, goal = start_world(generate_scenario(name, seed), robot)
            sm = SceneMap(robot)
            for v in range(views):
                p = sm.perceive_world(world, q, goal, seed=seed * 100 + v)
                rows.append(dict(scenario=name, seed=seed, view=v, **frame_figures(p, sm)))
    return dict(config=dict(scenarios=scenarios, scenes=scenes, views=views, first_seed=first_seed),
                rows=rows, summary=summarise(rows), load_average=os.getloadavg()[0], cpus=os.cpu_count(),
                time=time.strftime("%Y-%m-%d %H:%M:%S"))


def summarise(rows: list[dict]) -> dict:
    keys = [k for k in rows[0] if k.startswith(("cpu_", "render_", "wall_", "rays"))] if rows else []
    out = {}
    for label, sel in (("first", [r for r in rows if r["view"] == 0]), ("later", [r for r in rows if r["view"] > 0]),
                       ("all", rows)):
        if sel:
            out[label] = {"frames": len(sel), **{k: {"median": round(float(np.median([r[k] for r in sel])), 1),
                                                      "p90": round(float(np.percentile([r[k] for r in sel], 90)), 1)}
                                                  for k in keys}}
    return out


def table(res: dict) -> str:
    """Markdown table: median (p90) CPU ms per stage, first / later views / all."""
    s = res["summary"]
    cols = [c for c in ("first", "later", "all") if c in s]
    lines = ["| CPU ms per frame, median (p90) | " + " | ".join(f"{c} ({s[c]['frames']} frames)" for c in cols) + " |",
             "|---|" + "---|" * len(cols)]
    for k in s[cols[0]]:
        if k == "frames":
            continue
        lines.append(f"| {k} | " + " | ".join(f"{s[c][k]['median']:.0f} ({s[c][k]['p90']:.0f})" for c in cols) + " |")
    return "\n".join(lines)
