"""The agent's tools A = {a_env, a_mem, a_plan}: thin adapters over OSUM, CMRM and TPEM.

Tools never call the agent. Each returns what happened plus the JSON-able trace ``output``.

* :class:`EnvTool` -- ``robonav.perception.perceive`` on the simulated camera, or on recorded
  frames (a ROS 2 bag, ``robonav.sensing.bag``) (perceived objects, never the ground truth;
  ground truth only via ``detector="oracle"``).
* :class:`MemTool` -- ``MemoryStore.query`` (kappa >= threshold) on the latest report.
* :class:`PlanTool` -- ``robonav.tpem.TPEM.plan_and_execute`` with a ``PlanRequest`` built
  from a checked decision (TPEM re-checks it too).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from robonav.agent.decision import Decision
from robonav.limits import DEFAULT_AGENT_LIMITS, AgentLimits
from robonav.perception import perceive, perceive_world
from robonav.perception.scene_map import SceneMap
from robonav.tpem import TPEM, PlanRequest, TPEMOutcome


def report_dict(report) -> dict:
    if report is None:
        return {}
    if hasattr(report, "model_dump"):
        return report.model_dump(mode="json")
    return dict(report)


def compact_objects(report: dict) -> list[dict]:
    keep = ("id", "label", "shape", "position", "size", "yaw", "radius", "height", "zone", "risk",
            "distance_to_tcp_m", "distance_to_robot_m", "uncertainty_m", "points")
    return [{k: o.get(k) for k in keep if o.get(k) is not None} for o in report.get("objects", [])]


class EnvTool:
    """a_env: perceive the world with the arm at ``q``.

    Views are fused in a ``robonav.perception.scene_map.SceneMap`` (one volumetric map per
    episode): the obstacles handed to planning are the detected objects plus the measured
    occupied space no object explains and the space no view has seen yet, as box obstacles, so
    unseen space is never planned through; objects seen earlier and hidden now by the arm, or that
    the arm now stands next to, are kept. ``unknown_space=False`` plans on the detections alone
    (an ablation).

    ``frames``: recorded frames (``robonav.sensing.frame.Frame``, e.g. a bag's) to perceive instead
    of the simulated camera: call i perceives ``frames[i]`` (the last one again once they are used
    up: a recording is a fixed view of a static scene); each frame with the joint state recorded
    in it.
    """

    def __init__(self, world, detector: str = "geometric", noise: bool = True, seed: int = 0,
                 unknown_space: bool = True, frames=None):
        self.world, self.detector, self.noise, self.seed = world, detector, noise, int(seed)
        self.frames = tuple(frames) if frames else None
        self.calls = 0
        self.scene_map = SceneMap() if unknown_space else None

    def obstacles(self, perception, q) -> list:
        """Planning obstacles after this view (detections, plus unknown space when fused)."""
        if self.scene_map is None:
            return list(perception.primitives)
        return list(self.scene_map.update(perception, np.asarray(q, dtype=float)))

    def __call__(self, q, goal_xyz, moved=()):
        """Perceive with the arm at ``q`` [rad] for ``goal_xyz`` [m]. ``moved``: ids of objects of
        the last view that TPEM's tracker saw move since (``TPEM.moved_ids``): forgotten before
        this view (:meth:`robonav.perception.scene_map.SceneMap.forget`)."""
        t0 = time.perf_counter()
        forgotten = self.scene_map.forget(moved) if self.scene_map is not None and moved else []
        occupancy = None if self.scene_map is None else self.scene_map.occupancy
        goal = np.asarray(goal_xyz, dtype=float)
        if self.frames is not None:
            frame = self.frames[min(self.calls, len(self.frames) - 1)]
            p = perceive(frame, goal, detector=self.detector, seed=self.seed * 1000 + self.calls, occupancy=occupancy)
            q = frame.q   # the view was taken with the arm where the recording had it
        else:
            p = perceive_world(self.world, np.asarray(q, dtype=float), goal, detector=self.detector,
                               seed=self.seed * 1000 + self.calls, noise=self.noise, occupancy=occupancy)
        self.calls += 1
        obstacles = self.obstacles(p, q)
        # the one-time start of a fresh simulator's offscreen renderer (a real camera is already
        # streaming when a goal arrives) is reported apart, not counted as perception time
        setup = float(p.timings.get("setup", 0.0))
        dt = time.perf_counter() - t0 - setup
        rep = report_dict(p.report)
        out = {
            "obstacle_count": rep.get("obstacle_count"), "min_obstacle_distance_m": rep.get("min_obstacle_distance_m"),
            "safe_to_move": rep.get("safe_to_move"), "workspace_summary": rep.get("workspace_summary"),
            "zone_counts": rep.get("zone_counts"), "safety_reasons": rep.get("safety_reasons"),
            "detector": rep.get("detector", self.detector), "objects": compact_objects(rep),
            "perception_time_s": round(dt, 4),
            "camera_setup_s": round(setup, 4),
            "planning_obstacles": len(obstacles),
        }
        if self.scene_map is not None:
            out["unknown_space"] = self.scene_map.summary()
            if forgotten:
                out["unknown_space"]["forgotten_moved"] = forgotten
        return p, rep, out, dt, obstacles


class MemTool:
    """a_mem: retrieve the k most similar experiences above the kappa threshold."""

    def __init__(self, store, k: int = 3):
        self.store, self.k = store, int(k)

    def __call__(self, primitives, q, goal_xyz):
        t0 = time.perf_counter()
        hits = self.store.query(primitives, np.asarray(q, dtype=float), np.asarray(goal_xyz, dtype=float), k=self.k)
        dt = time.perf_counter() - t0
        out = {"hits": [h.summary() for h in hits], "threshold": self.store.threshold, "k": self.k,
               "store": self.store.kind, "query_time_s": round(dt, 4)}
        return hits, out, dt


@dataclass(frozen=True)
class PlanCall:
    outcome: TPEMOutcome
    output: dict
    wall_time_s: float


class PlanTool:
    """a_plan: TPEM on the (perceived) primitives with the decision's parameters."""

    def __init__(self, world, limits: AgentLimits = DEFAULT_AGENT_LIMITS, tracker: str = "perception", control=None):
        self.tpem = TPEM(world, tracker=tracker, control=control)
        self.limits = limits

    def __call__(self, primitives, goal, decision: Decision, seed: int, seed_path=None) -> PlanCall:
        req = PlanRequest(planner=decision.planner, velocity_scale=float(decision.velocity_scale),
                          safety_margin_m=float(decision.safety_margin_m),
                          time_budget_s=float(decision.time_budget_s or self.limits.default_time_budget_s),
                          seed=int(seed),
                          seed_path=None if seed_path is None else [np.asarray(w, dtype=float) for w in seed_path])
        t0 = time.perf_counter()
        outcome = self.tpem.plan_and_execute(list(primitives), goal, req)
        dt = time.perf_counter() - t0
        return PlanCall(outcome=outcome, output=outcome.summary(), wall_time_s=dt)
