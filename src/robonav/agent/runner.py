"""One complete run: world + backend + memory + decision loop -> a ``robonav-result/1`` record.

``run_scene`` is what ``robonav run`` and the benchmarks call. Input problems raise
:class:`robonav.errors.InputError` before anything moves; an unusable memory store never does
(the run continues without memory and the record's ``memory.reason`` says why).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlparse

import numpy as np

from robonav.agent.observe import DEFAULT_MAX_OBSERVES
from robonav.errors import InputError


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
    from robonav.agent.backends.base import make_backend

    opts = {"base_url": cfg.llm_base_url, "api_key": cfg.llm_api_key, "model": cfg.llm_model,
            "timeout_s": cfg.llm_timeout_s, "json_mode": cfg.llm_json_mode}
    if cfg.agent == "llamacpp":
        opts.pop("base_url"), opts.pop("api_key"), opts.pop("json_mode")
    return make_backend(cfg.agent, **{k: v for k, v in opts.items() if v is not None})


def open_run_memory(cfg: RunConfig, log=print):
    """(store or None, reason or None): never raises for an unreachable / broken store."""
    if cfg.memory is None:
        return None, None
    from robonav.memory.descriptor import KAPPA_THRESHOLD
    from robonav.memory.store import MemoryUnavailable, open_memory

    try:
        return open_memory(cfg.memory, threshold=cfg.kappa_threshold or KAPPA_THRESHOLD), None
    except MemoryUnavailable as e:
        log(f"warning: memory unavailable ({e}); continuing without memory")
        return None, str(e)


def validate_config(cfg: RunConfig) -> None:
    from robonav.agent.backends.base import BACKEND_NAMES

    if cfg.agent not in BACKEND_NAMES:
        raise InputError(f"--agent {cfg.agent!r}: unknown backend (valid: {', '.join(BACKEND_NAMES)})")
    from robonav.perception import DETECTORS

    if cfg.detector not in DETECTORS:
        raise InputError(f"--detector {cfg.detector!r}: unknown detector (valid: {', '.join(DETECTORS)})")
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
        from robonav.agent.decision import VELOCITY_MAX, VELOCITY_MIN

        if not VELOCITY_MIN <= cfg.velocity_scale_override <= VELOCITY_MAX:
            raise InputError(f"--velocity must be in [{VELOCITY_MIN}, {VELOCITY_MAX}], got {cfg.velocity_scale_override}")


def run_scene(scene, goal, cfg: RunConfig, *, scenario: str | None = None, backend=None, memory=None,
              memory_error: str | None = None, log=lambda m: None):
    """Run one episode on ``scene`` towards ``goal`` (a GoalPose). Returns (record, episode).

    ``backend`` / ``memory`` may be passed in to share them across runs (benchmarks); otherwise
    they are made from ``cfg`` (and the backend closed afterwards; a passed-in store stays open).
    """
    from robonav.agent.loop import DecisionAgent
    from robonav.agent.record import build_record
    from robonav.robot.model import load_robot
    from robonav.world.simulator import SimWorld

    validate_config(cfg)
    own_backend = backend is None
    if backend is None:
        backend = make_agent_backend(cfg)
    own_memory = memory is None and memory_error is None
    if own_memory:
        memory, memory_error = open_run_memory(cfg, log)
    try:
        world = SimWorld(scene)
        world.reset(scene.start_q(load_robot()))
        agent = DecisionAgent(world, goal, backend, memory=memory, memory_error=memory_error, detector=cfg.detector,
                              noise=cfg.noise, seed=cfg.seed, llm_timeout_s=cfg.llm_timeout_s,
                              step_budget=cfg.max_steps, max_plans=cfg.max_plans, on_llm_failure=cfg.on_llm_failure,
                              scene_analysis=cfg.scene_analysis, memory_k=cfg.memory_k, memory_write=cfg.memory_write,
                              scene_name=scene.name, log=log, velocity_scale_override=cfg.velocity_scale_override,
                              unknown_space=cfg.unknown_space, max_observes=cfg.max_observes)
        ep = agent.run()
        record = build_record(ep, scene_name=scene.name, goal_xyz=np.asarray(goal.position, dtype=float), seed=cfg.seed,
                              scenario=scenario, detector=cfg.detector, redact=agent.redact)
        return record, ep
    finally:
        if own_backend:
            backend.close()
        if own_memory and memory is not None:
            memory.close()


def write_outputs(out_dir: Path, scene, record: dict, ep) -> dict[str, Path]:
    """DIR/result.json, DIR/motion.png (the executed motion), DIR/scene_report.json (last report)."""
    from robonav.agent.record import plot_motion
    from robonav.commands.common import write_json

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"result": out_dir / "result.json", "motion": out_dir / "motion.png"}
    write_record(paths["result"], record)
    if ep.state.report is not None:
        paths["scene_report"] = out_dir / "scene_report.json"
        write_json(paths["scene_report"], ep.state.report)
    plot_motion(paths["motion"], scene, record, ep.state.report)
    return paths


def write_record(path: Path, record: dict) -> None:
    """result.json: indented, except the long ``executed`` arrays (one line each)."""
    import json

    from robonav.commands.common import to_jsonable

    rec = to_jsonable(record)
    executed = rec.pop("executed", None)
    text = json.dumps(rec, indent=2)
    if executed is not None:
        ex = ('{\n    "t": ' + json.dumps(executed.get("t", []), separators=(",", ":"))
              + ',\n    "q": ' + json.dumps(executed.get("q", []), separators=(",", ":")) + "\n  }")
        text = text[:-2] + ',\n  "executed": ' + ex + "\n}"
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(text + "\n")
