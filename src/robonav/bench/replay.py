"""The independent replay of an executed motion against the true objects.

A run record's ``executed`` field (``interfaces.md``: the joint positions the simulator actually
executed, at the control rate, with their execution-clock times) is put back, state by state, in a
fresh MuJoCo model of the scene's true objects (moving ones placed where their motion puts them
at each time): the robot-object distance of every state and any robot-object or robot-floor
penetration are measured there, with no part of the planner, the monitor or the executor in the
loop. A campaign reports this figure beside the run's own ``min_clearance_m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robonav.world.scene import Scene
from robonav.world.simulator import SimWorld


@dataclass(frozen=True)
class Replay:
    samples: int
    #: smallest robot-to-true-object distance [m] over the states (the checker's range if none nearer)
    min_clearance_m: float
    #: execution-clock time [s] of that state (None without samples)
    worst_t_s: float | None
    #: any state with a robot-object penetration or a robot-floor contact
    contact: bool


def replay_executed(scene: Scene, t, q) -> Replay:
    """Replay the states ``q`` (N, 7) [rad] at times ``t`` (N,) [s] in a fresh model of ``scene``."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(len(t), -1)[:, :7] if len(t) else np.zeros((0, 7))
    world = SimWorld(scene)
    m, d = world.model, world.data
    best, worst_t, contact = float("inf"), None, False
    for ti, qi in zip(t, q):
        d.qpos[world.qadr] = qi
        world.move_obstacles(float(ti))
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        c = world.true_clearance()
        if c < best:
            best, worst_t = c, float(ti)
        if c < 0 or world.floor_contacts():
            contact = True
    return Replay(samples=len(t), min_clearance_m=best if len(t) else float("nan"), worst_t_s=worst_t,
                  contact=contact)


def replay_record(scene: Scene, record: dict) -> Replay:
    """:func:`replay_executed` of a run record's ``executed`` motion."""
    ex = record.get("executed") or {}
    return replay_executed(scene, ex.get("t") or [], ex.get("q") or [])
