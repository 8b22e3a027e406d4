"""The MoveIt-default-like baseline the agent is compared against (``robonav bench --baseline``).

One pass, no agent, with what a MoveIt user gets out of the box:

* **perception**: the same OSUM as the agent's first view (:func:`robonav.perception.perceive`,
  the chosen detector, sensor noise on, perception seed ``seed * 1000`` like the agent's first
  ``env`` call); the *detections only* become collision objects (no unknown-space boxes, no
  memory);
* **collision checking**: the robot's collision primitives against the perceived primitives with
  **zero padding** (sigma_i = 0: no d_safe, no uncertainty, zone or motion terms; MoveIt's
  default ``padding`` 0 with FCL), plus self-collision and the floor. The floor and
  self clearances are the planning scene's fixed ones (``FLOOR_CLEARANCE_M`` = 1 cm,
  ``SELF_CLEARANCE_M`` = 2 mm; they are module constants of :mod:`robonav.planning.scene`);
* **edge checking**: OMPL's default ``DiscreteMotionValidator``: a motion is checked at states
  ``longest_valid_segment_fraction`` = 0.005 of the state space's maximum extent apart (MoveIt's
  default), i.e. about 0.075 rad of joint-space distance for the Gen3 here. Nothing between two
  checked states is looked at (our planners use conservative advancement instead,
  :func:`robonav.planning.validation.check_segment`);
* **planner**: OMPL ``RRTConnect`` with its default range, MoveIt's default 5 s planning time, goal
  states = the IK solutions of :class:`robonav.robot.kinematics.Kinematics` (several seeds) that
  are valid under the check above;
* **post-processing**: OMPL ``PathSimplifier.simplify`` (what ``simplifySolution`` runs in MoveIt),
  with the same discrete validator; no final validation;
* **time parameterisation**: :func:`robonav.planning.timing.time_parameterize` (TOPP-RA, like
  MoveIt's TOTG) at **velocity scale 0.1**, MoveIt's ``default_velocity_scaling_factor`` and
  ``default_acceleration_scaling_factor`` (the MoveIt Setup Assistant writes 0.1 for both);
  corners are blended up to 0.1 rad (TOTG's default ``path_tolerance``) *without* a collision
  check of the blend, as TOTG does;
* **execution**: :func:`robonav.execution.executor.execute` in the simulator with the same
  controller as the agent but **no clearance monitoring, no obstacle tracking, no stop, no
  replanning**. The truth (contacts with the real objects and the floor, exact minimum clearance)
  is recorded as for the agent.

``run_baseline(scene, goal, seed, detector)`` returns a ``robonav-result/1`` record
(shared/interfaces.md s.3) with ``agent = {"backend": "baseline", "model": null}``; ``success`` is
the TCP within ``REACH_TOLERANCE_M`` of the goal and no contact. Deterministic for a given seed
(RRTConnect normally solves long before its 5 s; only a run cut by that deadline could differ).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from robonav.planning.margins import SafetyMargins
from robonav.planning.planners.base import path_length, planning_bounds
from robonav.planning.planners.ompl_planners import JointStateSpace
from robonav.planning.scene import PlanningScene
from robonav.world.primitives import Primitive

ou.setLogLevel(ou.LOG_NONE)

BACKEND = "baseline"
PLANNER = "RRTConnect"
#: MoveIt's ``longest_valid_segment_fraction`` default (fraction of the state space's maximum extent).
LONGEST_VALID_SEGMENT_FRACTION = 0.005
#: MoveIt's default velocity and acceleration scaling factors.
VELOCITY_SCALE = 0.1
#: MoveIt's default allowed planning time [s].
PLANNING_TIME_S = 5.0
#: TOTG's default path tolerance, used as the largest (unchecked) corner blend [rad].
BLEND_MAX_RAD = 0.1
#: Collision checks the simplifier may spend (a count keeps the result machine-independent).
SIMPLIFY_MAX_CHECKS = 20000
SIMPLIFY_MAX_TIME_S = 3.0


@dataclass(frozen=True)
class ZeroPadding(SafetyMargins):
    """MoveIt's default collision objects: the primitives as perceived, sigma_i = 0 for all."""

    @property
    def base_m(self) -> float:
        return 0.0

    def breakdown(self, prim: Primitive) -> dict[str, float]:
        return {"d_safe": 0.0, "uncertainty": 0.0, "zone": 0.0, "moving": 0.0, "sigma": 0.0}


def build_baseline_scene(primitives: Sequence[Primitive], robot=None) -> PlanningScene:
    """The planning scene with the primitives un-inflated (self and floor requirements unchanged)."""
    return PlanningScene(primitives, robot=robot, margins=ZeroPadding())


class DiscreteChecking(JointStateSpace):
    """OMPL space information with a state validity checker on ``scene`` and OMPL's default
    (discrete) motion validator at ``resolution`` x the maximum extent, as MoveIt configures it.

    ``segment_rad``: joint-space distance between two checked states of a motion.
    """

    def __init__(self, scene: PlanningScene, start: np.ndarray, goals: Sequence[np.ndarray],
                 resolution: float = LONGEST_VALID_SEGMENT_FRACTION):
        lo, hi = planning_bounds(scene, np.asarray(start, dtype=float), [np.asarray(g, dtype=float) for g in goals])
        super().__init__(scene, lo, hi)
        self.si.setStateValidityCheckingResolution(float(resolution))
        self.si.setup()   # no motion validator set: OMPL installs its DiscreteMotionValidator
        self.resolution = float(resolution)

    @property
    def segment_rad(self) -> float:
        return self.resolution * float(self.si.getMaximumExtent())

    def check_motion(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """OMPL's discrete motion check of the straight segment qa -> qb."""
        return bool(self.si.checkMotion(self.state(qa), self.state(qb)))


def plan_rrtconnect(checking: DiscreteChecking, start: np.ndarray, goals: Sequence[np.ndarray], seed: int,
                    time_budget_s: float = PLANNING_TIME_S) -> tuple[list[np.ndarray], list[np.ndarray], str]:
    """RRTConnect + ``PathSimplifier.simplify`` with discrete edge checking.

    Returns (simplified path, raw path, message); empty paths when no solution was found."""
    scene = checking.scene
    ou.RNG.setSeed(int(seed) % 2_000_000_000 + 1)
    pdef = ob.ProblemDefinition(checking.si)
    pdef.addStartState(checking.state(start))
    goal = ob.GoalStates(checking.si)
    for g in goals:
        goal.addState(checking.state(g))
    pdef.setGoal(goal)
    planner = og.RRTConnect(checking.si)   # OMPL's default range, as MoveIt leaves it
    planner.setProblemDefinition(pdef)
    planner.setup()
    deadline = time.perf_counter() + float(time_budget_s)
    planner.solve(ob.PlannerTerminationCondition(lambda: time.perf_counter() >= deadline))
    if not pdef.hasExactSolution():
        return [], [], f"{PLANNER}: no exact solution within {time_budget_s:.1f} s"
    sol = pdef.getSolutionPath()
    raw = checking.path_from(sol)
    p = checking.path_to(raw)
    ps = og.PathSimplifier(checking.si, goal)
    t_end = time.perf_counter() + SIMPLIFY_MAX_TIME_S
    n_end = scene.n_checked + SIMPLIFY_MAX_CHECKS
    ps.simplify(p, ob.PlannerTerminationCondition(lambda: time.perf_counter() >= t_end or scene.n_checked >= n_end))
    path = checking.path_from(p)
    path[0] = np.asarray(start, dtype=float)
    return path, raw, ""


def _f(x, nd: int = 6):
    if x is None:
        return None
    v = float(x)
    return round(v, nd) if math.isfinite(v) else None


def run_baseline(scene, goal, seed: int = 0, detector: str = "geometric", *, velocity_scale: float = VELOCITY_SCALE,
                 noise: bool = True, time_budget_s: float = PLANNING_TIME_S, resolution: float = LONGEST_VALID_SEGMENT_FRACTION,
                 scenario: str | None = None) -> dict:
    """Run the baseline on ``scene`` (a Scene) towards ``goal`` (a GoalPose or (3,) [m]); see module doc."""
    from robonav.execution.executor import execute
    from robonav.execution.tpem import REACH_TOLERANCE_M, waypoint_count
    from robonav.perception import perceive
    from robonav.planning.timing import TimeParameterizationError, time_parameterize
    from robonav.robot.kinematics import Kinematics
    from robonav.robot.model import load_robot
    from robonav.world.scene import GoalPose
    from robonav.world.simulator import SimWorld

    t_wall = time.perf_counter()
    if isinstance(goal, GoalPose):
        pos = np.asarray(goal.position, dtype=float)
        quat = None if goal.quat_wxyz is None else np.asarray(goal.quat_wxyz, dtype=float)
    else:
        pos, quat = np.asarray(goal, dtype=float).reshape(3), None
    robot = load_robot()
    kin = Kinematics(robot)
    world = SimWorld(scene)
    q0 = scene.start_q(robot)
    world.reset(q0)

    rec = {
        "format": "robonav-result/1", "scene": scene.name, "goal": [float(v) for v in pos], "seed": int(seed),
        "agent": {"backend": BACKEND, "model": None},
        "success": False, "reached_error_m": None, "collided": False, "min_clearance_m": None,
        "planning_time_s": None, "execution_time_s": 0.0, "trajectory_points": 0, "replans": 0,
        "planner_used": [PLANNER], "decisions": [], "executed": {"t": [], "q": []}, "failure": None,
        "scenario": scenario, "detector": detector,
        "baseline": {"padding_m": 0.0, "edge_checking": "discrete", "longest_valid_segment_fraction": resolution,
                     "velocity_scale": velocity_scale, "planning_time_limit_s": time_budget_s,
                     "monitoring": False, "replanning": False},
    }

    # --- perception (detections only)
    t0 = time.perf_counter()
    perception = perceive(world, q0, pos, detector=detector, seed=int(seed) * 1000, noise=noise)
    primitives = list(perception.primitives)
    t_perceive = time.perf_counter() - t0
    rec["decisions"].append({"step": 0, "tool": "env", "input": {"detector": detector},
                             "output": {"obstacle_count": len(primitives), "perception_time_s": round(t_perceive, 4)}})

    # --- planning
    t1 = time.perf_counter()
    pscene = build_baseline_scene(primitives, robot)
    plan_out: dict = {"status": None}
    rec["decisions"].append({"step": 1, "tool": "plan",
                             "input": {"planner": PLANNER, "velocity_scale": velocity_scale, "safety_margin_m": 0.0,
                                       "edge_checking": "discrete"},
                             "output": plan_out})

    def finish(failure: dict | None, t_plan_end: float | None = None) -> dict:
        t_end = t_plan_end if t_plan_end is not None else time.perf_counter()
        rec["planning_time_s"] = _f(t_perceive + (t_end - t1))
        rec["failure"] = failure
        plan_out["n_checked_states"] = int(pscene.n_checked)
        rec["wall_time_s"] = _f(time.perf_counter() - t_wall)
        rec["perception_time_s"] = _f(t_perceive)
        return rec

    if not pscene.is_valid(q0):
        bad = ", ".join(f"{k} ({-s * 1000:.1f} mm)" for k, s in pscene.violations(q0)) or "invalid"
        plan_out["status"] = "start_in_collision"
        return finish({"kind": "start_in_collision", "message": f"the start configuration violates {bad}"})
    rng = np.random.default_rng([int(seed), 0x1C])
    ik = kin.ik(pos, quat, start=q0, n_seeds=8, max_solutions=6, rng=rng)
    if not ik.reachable:
        plan_out["status"] = "unreachable_goal"
        return finish({"kind": "unreachable_goal", "message": f"no IK solution reaches {np.round(pos, 3).tolist()} m"})
    goals = [q for q in ik.solutions if pscene.is_valid(q)]
    plan_out["ik_solutions"] = len(ik.solutions)
    plan_out["valid_goal_states"] = len(goals)
    if not goals:
        v = pscene.violations(ik.solutions[0])
        what = ", ".join(f"{k} by {-s * 1000:.1f} mm" for k, s in v[:3])
        plan_out["status"] = "goal_in_collision"
        return finish({"kind": "goal_in_collision",
                       "message": f"every IK solution ({len(ik.solutions)}) is in collision (nearest: {what})"})
    checking = DiscreteChecking(pscene, q0, goals, resolution)
    plan_out["segment_rad"] = round(checking.segment_rad, 6)
    try:
        path, raw, msg = plan_rrtconnect(checking, q0, goals, seed, time_budget_s)
    finally:
        checking.close()
    if not path:
        plan_out["status"] = "no_plan"
        return finish({"kind": "no_plan", "message": msg})
    plan_out.update(status="exact", waypoints=len(path), raw_waypoints=len(raw), path_length_rad=round(path_length(path), 6))
    dt = float(world.model.opt.timestep)
    try:
        traj = time_parameterize(path, robot, velocity_scale, dt_s=dt, scene=None, blend_max_rad=BLEND_MAX_RAD)
    except TimeParameterizationError as e:
        plan_out["status"] = "timing_failed"
        return finish({"kind": "no_plan", "message": f"time parameterisation failed: {e}"})
    t_plan_end = time.perf_counter()
    plan_out["duration_s"] = round(traj.duration_s, 6)

    # --- execution: no monitor (threshold -inf, never sampled), no tracker, no stop
    res = execute(world, traj, pscene, tracker=None, stop_threshold_m=-math.inf, monitor_period_steps=10 ** 9)
    tcp, _ = kin.fk(world.q)
    err = float(np.linalg.norm(tcp - pos))
    rec["reached_error_m"] = _f(err)
    rec["collided"] = bool(res.collided)
    rec["min_clearance_m"] = _f(res.min_true_clearance_m)
    rec["execution_time_s"] = _f(float(res.t[-1] - res.t[0]) if len(res.t) else 0.0)
    rec["trajectory_points"] = waypoint_count(traj.duration_s)
    rec["executed"] = {"t": [round(float(v), 6) for v in res.t],
                       "q": [[round(float(v), 6) for v in row] for row in res.q]}
    rec["contacts"] = list(res.contacts)
    rec["final_tcp_error_m"] = _f(err)
    plan_out["executed_samples"] = len(res.t)
    failure = None
    if res.collided:
        failure = {"kind": "collision", "message": f"true contact during execution: {res.contacts[:3]}"}
    elif err > REACH_TOLERANCE_M:
        failure = {"kind": "goal_not_reached", "message": f"execution ended {err * 1000:.1f} mm from the goal"}
    rec["success"] = failure is None
    return finish(failure, t_plan_end)
