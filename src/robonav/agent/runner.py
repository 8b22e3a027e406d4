"""One complete run: world + backend + memory + decision loop -> a ``robonav-result/1`` record.

``run_scene`` is what ``robonav run`` and the benchmarks call. Input problems raise
:class:`robonav.errors.InputError` before anything moves; an unusable memory store never does
(the run continues without memory and the record's ``memory.reason`` says why).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from urllib.parse import urlparse

import numpy as np

from robonav.agent.backends import BACKEND_NAMES, make_backend
from robonav.agent.loop import DecisionAgent, Episode
from robonav.agent.observe import DEFAULT_MAX_OBSERVES
from robonav.errors import InputError
from robonav.execution.tracking import TRACKERS
from robonav.limits import DEFAULT_AGENT_LIMITS
from robonav.memory.descriptor import KAPPA_THRESHOLD
from robonav.memory.store import MemoryUnavailable, open_memory
from robonav.numeric import rounded
from robonav.perception import DETECTORS
from robonav.record import build_record
from robonav.robot.model import load_robot
from robonav.world.simulator import SimWorld


@dataclass
class RunConfig:
    """Options of one run (CLI flags map one to one)."""

    agent: str = "rules"
    seed: int = 0
    detector: str = "geometric"
    noise: bool = True
    memory: str | None = None
    memory_write: bool = True
    memory_k: int = 3
    kappa_threshold: float | None = None
    llm_base_url: str | None = None
    llm_api_key: str | None = None
    llm_model: str | None = None
    llm_timeout_s: float = 30.0
    llm_json_mode: str | None = None
    #: the Decision-Making Prompt's form: full | compact (default: compact for llamacpp, full for openai)
    llm_prompt: str | None = None
    on_llm_failure: str = "rules"
    scene_analysis: bool = False
    max_steps: int = 20
    max_plans: int = 5
    #: force the velocity scale of every plan (clamped to the documented range); None: the agent decides
    velocity_scale_override: float | None = None
    #: plan around the space no view has seen (perception's SceneMap); False: detections only (ablation)
    unknown_space: bool = True
    #: observe moves per episode (robonav.agent.observe; 0 disables them: an ablation)
    max_observes: int = DEFAULT_MAX_OBSERVES
    #: moving-obstacle tracker during execution: perception (the camera, default) | oracle (ablation)
    tracker: str = TRACKERS[0]
    extra: dict = field(default_factory=dict)


def check_memory_spec(spec: str | None) -> None:
    if spec is None:
        return
    s = str(spec).strip()
    if not s:
        raise InputError("--memory: empty; give a directory or http://HOST:PORT")
    if "://" in s:
        u = urlparse(s)
        if u.scheme not in ("http", "https") or not u.hostname:
            raise InputError(f"--memory {spec}: expected a directory or http://HOST:PORT")
        try:
            u.port
        except ValueError:
            raise InputError(f"--memory {spec}: bad port") from None


def make_agent_backend(cfg: RunConfig):
    opts = {"base_url": cfg.llm_base_url, "api_key": cfg.llm_api_key, "model": cfg.llm_model,
            "timeout_s": cfg.llm_timeout_s, "json_mode": cfg.llm_json_mode, "prompt_style": cfg.llm_prompt}
    if cfg.agent == "llamacpp":
        opts.pop("base_url"), opts.pop("api_key"), opts.pop("json_mode")
    return make_backend(cfg.agent, **{k: v for k, v in opts.items() if v is not None})


def open_run_memory(cfg: RunConfig, log=print):
    """(store or None, reason or None): never raises for an unreachable / broken store."""
    if cfg.memory is None:
        return None, None
    try:
        return open_memory(cfg.memory, threshold=cfg.kappa_threshold or KAPPA_THRESHOLD,
                           read_only=not cfg.memory_write), None
    except MemoryUnavailable as e:
        log(f"warning: memory unavailable ({e}); continuing without memory")
        return None, str(e)


def validate_config(cfg: RunConfig) -> None:
    if cfg.agent not in BACKEND_NAMES:
        raise InputError(f"--agent {cfg.agent!r}: unknown backend (valid: {', '.join(BACKEND_NAMES)})")
    if cfg.detector not in DETECTORS:
        raise InputError(f"--detector {cfg.detector!r}: unknown detector (valid: {', '.join(DETECTORS)})")
    if cfg.tracker not in TRACKERS:
        raise InputError(f"--tracker {cfg.tracker!r}: unknown tracker (valid: {', '.join(TRACKERS)})")
    if cfg.on_llm_failure not in ("rules", "abort"):
        raise InputError(f"--on-llm-failure {cfg.on_llm_failure!r}: expected rules or abort")
    if not (cfg.llm_timeout_s > 0):
        raise InputError(f"--llm-timeout must be > 0 s, got {cfg.llm_timeout_s}")
    if cfg.max_steps < 1 or cfg.max_plans < 1:
        raise InputError("--max-steps and --max-plans must be >= 1")
    if cfg.max_observes < 0:
        raise InputError(f"--max-observes must be >= 0, got {cfg.max_observes}")
    if cfg.seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {cfg.seed}")
    if cfg.kappa_threshold is not None and not (0.0 < cfg.kappa_threshold <= 1.0):
        raise InputError(f"--kappa-threshold must be in (0, 1], got {cfg.kappa_threshold}")
    check_memory_spec(cfg.memory)
    if cfg.velocity_scale_override is not None:
        lo, hi = DEFAULT_AGENT_LIMITS.velocity_range
        if not lo <= cfg.velocity_scale_override <= hi:
            raise InputError(f"--velocity must be in [{lo}, {hi}], got {cfg.velocity_scale_override}")


def run_scene(scene, goal, cfg: RunConfig, *, scenario: str | None = None, backend=None, memory=None,
              memory_error: str | None = None, log=lambda m: None, frames=None, frames_source: str | None = None,
              truth: bool = True, control=None, observer=None):
    """Run one episode on ``scene`` towards ``goal`` (a GoalPose). Returns (record, episode).

    ``backend`` / ``memory`` may be passed in to share them across runs (benchmarks); otherwise
    they are made from ``cfg`` (and the backend closed afterwards; a passed-in store stays open).

    ``frames`` (recorded frames, e.g. a bag's; ``frames_source`` names them): perception starts from
    them instead of the simulated camera, the arm starts at the first frame's joint state, and
    observe moves are off (a recording cannot look from elsewhere). The motion still runs, is
    monitored and judged in the simulated world of ``scene``; ``truth=False`` says that scene is
    not the recorded one (no objects): the record's ``truth`` is then ``"none"`` and its contact /
    true clearance figures only cover the floor and the robot itself.

    ``control`` (a :class:`robonav.execution.control.RunControl`) / ``observer`` let a caller watch
    and cancel the run (:class:`robonav.agent.loop.DecisionAgent`); both default to none.
    """
    validate_config(cfg)
    own_backend = backend is None
    if backend is None:
        backend = make_agent_backend(cfg)
    own_memory = memory is None and memory_error is None
    if own_memory:
        memory, memory_error = open_run_memory(cfg, log)
    try:
        world = SimWorld(scene)
        world.reset(frames[0].q if frames else scene.start_q(load_robot()))
        agent = DecisionAgent(world, goal, backend, memory=memory, memory_error=memory_error, detector=cfg.detector,
                              noise=cfg.noise, seed=cfg.seed, llm_timeout_s=cfg.llm_timeout_s,
                              step_budget=cfg.max_steps, max_plans=cfg.max_plans, on_llm_failure=cfg.on_llm_failure,
                              scene_analysis=cfg.scene_analysis, memory_k=cfg.memory_k, memory_write=cfg.memory_write,
                              scene_name=scene.name, log=log, velocity_scale_override=cfg.velocity_scale_override,
                              unknown_space=cfg.unknown_space, max_observes=0 if frames else cfg.max_observes,
                              tracker=cfg.tracker, frames=frames, control=control, observer=observer)
        ep = agent.run()
        record = episode_record(ep, scene_name=scene.name, goal_xyz=np.asarray(goal.position, dtype=float),
                                seed=cfg.seed, scenario=scenario, detector=cfg.detector, redact=agent.redact)
        record["tracker"] = cfg.tracker
        record["frames_source"] = frames_source or ("recorded frames" if frames else "simulator camera")
        record["truth"] = "simulator scene" if truth else "none"
        return record, ep
    finally:
        if own_backend:
            backend.close()
        if own_memory and memory is not None:
            memory.close()


def episode_record(ep: Episode, *, scene_name: str, goal_xyz, seed: int, scenario: str | None = None,
                   detector: str = "geometric", redact=lambda x: x) -> dict:
    """The ``robonav-result/1`` record of an agent episode (:func:`robonav.record.build_record`).

    ``planning_time_s``: perception (env), memory queries, decision latency (LLM calls, retries,
    the optional scene analysis) and TPEM planning time, summed over the episode; the extra
    ``tpem_planning_time_s`` is the planner-only part. Observe moves (``tool: "observe"``) are real
    motion: in ``executed``, ``collided``, ``min_clearance_m``, ``execution_time_s``,
    ``trajectory_points`` and the planning times, never in ``planner_used`` / ``replans``; extra
    ``observe_moves`` counts them. ``reached_error_m`` is the distance to the goal, never to a
    viewpoint. Other extras: ``scenario``, ``detector``, ``memory``, ``fallbacks``, ``steps``,
    ``wall_time_s``, ``decision_latency_s``, ``final_tcp_error_m``. ``redact`` removes secrets.
    """
    st = ep.state
    outs = st.outcomes
    env_t = sum(h.tool_time_s for h in st.history if h.tool in ("env", "mem"))
    dec_t = sum(h.latency_s for h in st.history)
    scene_t = sum((h.output.get("llm_scene_analysis") or {}).get("latency_s", 0.0) or 0.0 for h in st.history
                  if h.tool == "env")
    tpem_plan = sum(o.planning_time_s for o in outs)
    reached_err = outs[-1].reached_error_m if outs and st.motion_tools[-1] == "plan" else None
    if reached_err is None and ep.final_tcp_error_m is not None and any(o.moved for o in outs):
        reached_err = ep.final_tcp_error_m
    extras = {
        "scenario": scenario, "detector": detector, "memory": ep.memory,
        "fallbacks": sum(1 for h in st.history if h.fallback_reason), "steps": ep.steps,
        "wall_time_s": rounded(ep.wall_time_s), "decision_latency_s": rounded(dec_t),
        "tpem_planning_time_s": rounded(tpem_plan), "final_tcp_error_m": rounded(ep.final_tcp_error_m),
        "observe_moves": sum(1 for h in st.history if h.tool == "observe"),
    }
    rec = build_record(scene_name=scene_name, goal_xyz=goal_xyz, seed=seed, agent=ep.backend, outcomes=outs,
                       planners_used=[a.planner for a in st.attempts], decisions=[h.to_json() for h in st.history],
                       success=ep.success, failure=ep.failure, planning_time_s=env_t + dec_t + scene_t + tpem_plan,
                       reached_error_m=reached_err, executed=(ep.executed_t, ep.executed_q), extras=extras)
    return redact(rec)
