"""The GUI's bridge to one agent episode.

The GUI never re-implements the agent: :func:`run_episode` calls
``robonav.agent.runner.run_scene``, the episode function ``robonav run`` calls, with the same
:class:`~robonav.agent.runner.RunConfig`, and turns what it returns (the run record of
shared/interfaces.md s.3 and the in-memory episode) into an :class:`EpisodeView`: the plain
arrays the viewer draws. This module does not import viser.

Where the viewer's extra layers come from:

* perceived objects: the last scene report the agent planned with (``episode.state.report``);
* inflated envelopes: the last plan call's primitives, each inflated by the sigma_i its planning
  scene used (``TPEMOutcome.sigma_m``);
* point cloud, camera image: the agent's latest perception (``episode.state.perception``);
* planned paths: each plan call's joint path (``TPEMOutcome.path``);
* believed clearance phi = d_i - sigma_i (to the inflated obstacles) and the monitor's stop
  threshold delta: ``TPEMOutcome.clearance_history`` / ``stop_threshold_m``, on the execution
  clock (``SimWorld.t_exec``, the same clock as ``executed.t`` and the moving obstacles).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from robonav.agent.backends import BACKEND_NAMES
from robonav.agent.runner import RunConfig, run_scene, validate_config
from robonav.errors import InputError
from robonav.execution.control import RunControl
from robonav.limits import DEFAULT_LIMITS
from robonav.perception.cloud import organised_points
from robonav.perception.pipeline import FLOOR_BAND_MIN_M, IDEAL_SIGMA_M
from robonav.planning.margins import SafetyMargins
from robonav.world.scene import GoalPose, Scene

#: Colours of perceived instances in the point cloud (RGB, uint8), cycled.
INSTANCE_COLOURS = np.array([
    [31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75],
    [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]], dtype=np.uint8)


@dataclass(frozen=True)
class EpisodeRequest:
    """One press of "Plan & execute": a scene, a goal and the run's options (``robonav run``'s)."""

    scene: Scene
    goal: GoalPose
    agent: str = "rules"
    seed: int = 0
    velocity_scale: float | None = None   # override of the agent's velocity choice, or None
    memory: str | None = None
    scenario: str | None = None
    detector: str = "geometric"
    noise: bool = True
    log: Callable[[str], None] | None = None
    #: watching and cancelling the run live (``run_scene``'s ``control`` / ``observer``), or None
    control: RunControl | None = None
    observer: Callable | None = None


@dataclass
class EpisodeView:
    """What the viewer shows of a finished episode (base frame, metres, seconds).

    ``record`` is the run record (``robonav-result/1``); ``executed_t`` (N,) / ``executed_q``
    (N, 7) the motion executed in the simulator; ``perceived`` the report objects of the last
    perception (scene-file geometry fields); ``envelopes`` (primitive-like dict, sigma_i [m]) of the
    planning scene of the last plan call; ``points`` (M, 3) / ``point_colors`` (M, 3) uint8 the point
    cloud perception worked on (robot pixels removed); ``planned_paths`` joint waypoints (K, 7) of
    each plan call; ``believed`` (t, phi) the monitor's clearance to the inflated obstacles on the
    executed timeline, ``delta_m`` its stop threshold; ``rgb`` the camera image (``images``: it, the
    depth and the instance / robot mask, :func:`camera_images`)."""

    record: dict
    executed_t: np.ndarray
    executed_q: np.ndarray
    perceived: list[dict] = field(default_factory=list)
    envelopes: list[tuple[dict, float]] = field(default_factory=list)
    points: np.ndarray | None = None
    point_colors: np.ndarray | None = None
    planned_paths: list[np.ndarray] = field(default_factory=list)
    believed: tuple[np.ndarray, np.ndarray] | None = None
    delta_m: float | None = None
    rgb: np.ndarray | None = None
    #: the last perception's camera images by kind (``IMAGE_KINDS``: rgb, depth, mask), (H, W, 3) uint8
    images: dict = field(default_factory=dict)
    points_include_floor: bool = True
    cloud_note: str = ""
    wall_time_s: float | None = None
    #: the occupancy belief after the latest perception: (kind "occupied" | "unknown", box as a
    #: scene-file dict) for each box of the fused scene map (``perception.scene_map``)
    belief: list[tuple[str, dict]] = field(default_factory=list)


# ------------------------------------------------------------------------------ the agent's API


def agent_names() -> tuple[str, ...]:
    """The agent backends the agent package registers (``rules`` first)."""
    return tuple(sorted(BACKEND_NAMES, key=lambda n: (n != "rules", n)))


def check_agent(name: str) -> str:
    names = agent_names()
    key = str(name).strip().lower()
    if key not in names:
        raise InputError(f"--agent: unknown backend '{name}' (valid: {', '.join(names)})")
    return key


def run_config(request: EpisodeRequest):
    """The ``RunConfig`` ``robonav run`` would build for these options (validated)."""
    cfg = RunConfig(agent=check_agent(request.agent), seed=int(request.seed), detector=request.detector,
                    noise=bool(request.noise), memory=request.memory,
                    velocity_scale_override=None if request.velocity_scale is None else float(request.velocity_scale))
    validate_config(cfg)
    return cfg


def run_episode(request: EpisodeRequest) -> EpisodeView:
    """Run one episode with the agent (``run_scene``, as ``robonav run`` does); return the view."""
    cfg = run_config(request)
    record, ep = run_scene(request.scene, request.goal, cfg, scenario=request.scenario,
                           log=request.log or (lambda msg: None), control=request.control, observer=request.observer)
    return view_from_episode(record, ep, request, cfg)


# --------------------------------------------------------------------------- episode -> view


def _obj_dict(o) -> dict:
    """Report object / primitive -> the scene-file geometry fields the viewer draws."""
    if isinstance(o, dict):
        return o
    d = {"id": getattr(o, "id", ""), "label": getattr(o, "label", ""), "shape": o.shape,
         "position": [float(v) for v in np.asarray(o.position, dtype=float)]}
    dims = tuple(float(v) for v in o.dims)
    if o.shape == "box":
        d.update(size=list(dims), yaw=float(getattr(o, "yaw", 0.0)))
    elif o.shape == "cylinder":
        d.update(radius=dims[0], height=dims[1])
    else:
        d.update(radius=dims[0])
    return d


def _last_plan_input(record: dict) -> dict:
    for d in reversed(record.get("decisions") or []):
        if isinstance(d, dict) and d.get("tool") == "plan" and isinstance(d.get("input"), dict):
            return d["input"]
    return {}


def envelopes(primitives, d_safe_m: float | None, sigma_by_id: dict | None = None) -> list[tuple[dict, float]]:
    """(object, sigma_i) of each primitive: sigma_i as the planning scene used it (``sigma_by_id``,
    TPEM's ``sigma_m``), else as the planning package's margins compute it for ``d_safe_m``."""
    if not primitives:
        return []
    sigma_by_id = sigma_by_id or {}
    margins = None
    if d_safe_m is not None:
        margins = SafetyMargins(d_safe_m=float(d_safe_m))
    out = []
    for p in primitives:
        sigma = sigma_by_id.get(getattr(p, "id", None))
        if sigma is None and margins is not None:
            sigma = margins.sigma(p)
        if sigma is not None and math.isfinite(float(sigma)):
            out.append((_obj_dict(p), float(sigma)))
    return out


#: The kinds of planning obstacle the occupancy belief adds to the detections (``Primitive.kind``).
BELIEF_KINDS = ("occupied", "unknown")


def belief_boxes(primitives) -> list[tuple[str, dict]]:
    """(kind, box dict) of the belief's occupied / unknown boxes among the planning obstacles."""
    return [(p.kind, _obj_dict(p)) for p in (primitives or []) if getattr(p, "kind", "object") in BELIEF_KINDS]


def _at_resolution(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A per-pixel mask at the frame's resolution (nearest upsampling of a decimated one)."""
    if mask.shape == tuple(shape):
        return mask
    factor = max(1, int(round(shape[0] / mask.shape[0])))
    up = np.repeat(np.repeat(mask, factor, axis=0), factor, axis=1)[: shape[0], : shape[1]]
    if up.shape != tuple(shape):
        raise ValueError(f"perception mask {mask.shape} does not match the frame {shape}")
    return up


def cloud_from_perception(p, hide_floor: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (M, 3) [m], colours (M, 3) uint8 and the RGB image of a Perception: the valid depth
    pixels the self filter kept, perceived instances in their colour, the rest in the camera's RGB.

    ``hide_floor`` drops the floor returns (they fill the view): points of no instance whose height
    above perception's fitted floor plane is within the floor band (``FLOOR_BAND_MIN_M`` or 3 sigma
    of the depth noise at their range)."""
    f = p.frame
    pts = organised_points(f.depth_m, f.intrinsics, f.T_base_cam)
    valid = (f.depth_m > 0) & np.all(np.isfinite(pts), axis=-1)
    removed = getattr(getattr(p, "self_mask", None), "removed", None)
    if removed is not None:
        valid &= ~_at_resolution(np.asarray(removed, dtype=bool), valid.shape)
    cols = f.rgb.copy()
    inst = getattr(p, "instance_mask", None)
    if inst is not None:
        inst = _at_resolution(np.asarray(inst), valid.shape)
    on = inst >= 0 if inst is not None else np.zeros(valid.shape, bool)
    if inst is not None:
        cols[on] = INSTANCE_COLOURS[inst[on] % len(INSTANCE_COLOURS)]
    if hide_floor and getattr(p, "floor", None) is not None:
        sigma = f.sensor.sigma_m(f.depth_m) if f.sensor is not None else IDEAL_SIGMA_M
        with np.errstate(invalid="ignore"):
            height = np.asarray(p.floor.height(pts.reshape(-1, 3)), dtype=float).reshape(valid.shape)
            band = np.maximum(FLOOR_BAND_MIN_M, 3.0 * sigma)
            valid &= on | (height > band)
    return pts[valid].astype(np.float32), cols[valid].astype(np.uint8), f.rgb


#: What the camera panel can show (:func:`camera_images`).
IMAGE_KINDS = ("rgb", "depth", "mask")
#: Mask image colours: no depth, measured but no instance, the robot (self filter).
MASK_NO_DEPTH, MASK_BACKGROUND, MASK_ROBOT = (0, 0, 0), (70, 70, 70), (150, 165, 200)
DEPTH_NEAR_RGB, DEPTH_FAR_RGB = np.array([240, 200, 40]), np.array([40, 90, 220])


def camera_images(p) -> dict[str, np.ndarray]:
    """The camera images of a Perception, each (H, W, 3) uint8: ``rgb`` as captured; ``depth`` from
    near (yellow) to far (blue) over the 2nd-98th percentile of the valid depths, no depth black;
    ``mask`` the perceived instances in their colours (as in the point cloud), the pixels the self
    filter gave to the robot light blue-grey, the rest dark grey, no depth black."""
    f = p.frame
    depth = np.asarray(f.depth_m, dtype=float)
    valid = np.isfinite(depth) & (depth > 0)
    out = {"rgb": np.asarray(f.rgb, dtype=np.uint8)}
    img = np.zeros(depth.shape + (3,), np.uint8)
    if valid.any():
        lo, hi = np.percentile(depth[valid], [2.0, 98.0])
        u = np.clip((depth - lo) / max(hi - lo, 1e-6), 0.0, 1.0)[..., None]
        img[valid] = (DEPTH_NEAR_RGB * (1 - u) + DEPTH_FAR_RGB * u)[valid].astype(np.uint8)
    out["depth"] = img
    mask = np.zeros(depth.shape + (3,), np.uint8)
    mask[valid] = MASK_BACKGROUND
    removed = getattr(getattr(p, "self_mask", None), "removed", None)
    if removed is not None:
        mask[_at_resolution(np.asarray(removed, dtype=bool), depth.shape) & valid] = MASK_ROBOT
    inst = getattr(p, "instance_mask", None)
    if inst is not None:
        inst = _at_resolution(np.asarray(inst), depth.shape)
        on = inst >= 0
        mask[on] = INSTANCE_COLOURS[inst[on] % len(INSTANCE_COLOURS)]
    out["mask"] = mask
    return out


def _believed(outcomes, executed_t: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The monitor's believed clearance phi over the executed timeline (TPEMOutcome.clearance_history)."""
    ts, phis, t_end = [], [], None
    for o in outcomes:
        t = np.asarray(o.clearance_history.get("t", []), dtype=float)
        phi = np.asarray(o.clearance_history.get("phi", []), dtype=float)
        if len(t) == 0 or len(t) != len(phi):
            continue
        if t_end is not None and t[0] <= t_end:
            t = t - t[0] + t_end + 1e-3
        ts.append(t)
        phis.append(phi)
        t_end = float(t[-1])
    if not ts:
        return None
    t, phi = np.concatenate(ts), np.concatenate(phis)
    ok = np.isfinite(t) & np.isfinite(phi)
    return (t[ok], phi[ok]) if ok.sum() >= 2 else None


def _delta(outcomes) -> float:
    """The monitor's stop threshold on phi [m] of the episode's calls (the default when none ran)."""
    return float(outcomes[0].stop_threshold_m) if outcomes else DEFAULT_LIMITS.stop_threshold_m


def state_layers(view: EpisodeView, st, decisions: list) -> EpisodeView:
    """Fill ``view``'s perception and planning layers from the agent's state ``st`` (an
    ``AgentState``, during the run or after it) and the decisions so far (JSON step records)."""
    outcomes = list(getattr(st, "outcomes", []) or [])
    report = getattr(st, "report", None)
    if report is not None:
        rep = report if isinstance(report, dict) else report.model_dump(mode="json")
        view.perceived = [o for o in rep.get("objects", []) if isinstance(o, dict)]
    plan_in = _last_plan_input({"decisions": decisions})
    last_sigma = getattr(outcomes[-1], "sigma_m", None) if outcomes else None
    view.envelopes = envelopes(getattr(st, "primitives", None), plan_in.get("safety_margin_m"),
                               last_sigma if isinstance(last_sigma, dict) else None)
    view.belief = belief_boxes(getattr(st, "primitives", None))
    view.planned_paths = []
    for o in outcomes:
        path = getattr(o, "path", None)
        if path is not None and len(path) >= 2:
            view.planned_paths.append(np.asarray([np.asarray(w, dtype=float) for w in path]))
    view.delta_m = _delta(outcomes)
    p = getattr(st, "perception", None)
    if p is not None and hasattr(p, "frame"):
        n_env = sum(1 for d in decisions if isinstance(d, dict) and d.get("tool") == "env")
        view.points, view.point_colors, view.rgb = cloud_from_perception(p)
        view.images = camera_images(p)
        view.points_include_floor = False
        view.cloud_note = (f"Point cloud and camera image: the agent's last perception (of {n_env}); "
                           "perceived instances coloured, robot pixels removed, floor points hidden.")
    return view


def view_from_episode(record: dict, ep, request: EpisodeRequest, cfg) -> EpisodeView:
    st = getattr(ep, "state", None)
    view = EpisodeView(record=record, executed_t=np.asarray(ep.executed_t, dtype=float).reshape(-1),
                       executed_q=np.asarray(ep.executed_q, dtype=float).reshape(-1, 7))
    state_layers(view, st, record.get("decisions") or [])
    view.believed = _believed(list(getattr(st, "outcomes", []) or []), view.executed_t)
    return view


# ----------------------------------------------------------------------- a finished run's file

RESULT_FORMAT = "robonav-result/1"


#: A result file larger than this is refused unread [bytes].
MAX_RECORD_BYTES = 256 * 1024 * 1024


def _read_json(path: str):
    p = Path(path)
    if not p.is_file():
        raise InputError(f"--open {path}: no such file")
    if p.stat().st_size > MAX_RECORD_BYTES:
        raise InputError(f"--open {path}: {p.stat().st_size} bytes is larger than {MAX_RECORD_BYTES} (not a result file)")
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, RecursionError, ValueError) as e:   # JSONDecodeError is a ValueError
        raise InputError(f"--open {path}: not valid JSON: {str(e)[:200]}") from None


def load_record(path: str) -> dict:
    """A ``robonav-result/1`` file (``robonav run``'s ``result.json``), checked for what a replay
    needs: ``goal`` (3 numbers [m], base frame) and ``executed`` (``t`` (N,) [s], ``q`` (N, 7) [rad])."""
    return check_record(_read_json(path), path)


def split_trial(path: str, trial: int | None) -> tuple[str, int | None]:
    """``FILE#N`` -> (FILE, N) when no ``--trial`` is given (``#`` inside an existing file's name is kept)."""
    if trial is None and "#" in path and not Path(path).exists():
        head, _, tail = path.rpartition("#")
        try:
            return head, int(tail)
        except ValueError:
            raise InputError(f"--open {path}: the trial after '#' must be an integer, got {tail!r}") from None
    return path, trial


def load_trial(path: str, trial: int | None) -> dict:
    """Record ``trial`` (0-based, in file order, unreadable lines skipped as ``robonav bench`` does)
    of a bench ``results.jsonl``; checked as :func:`load_record` checks a result file."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"--open {path}: no such file")
    if trial is None:
        raise InputError(f"--open {path}: a bench results file holds many trials: give --trial N (or {path}#N)")
    if p.stat().st_size > MAX_RECORD_BYTES:
        raise InputError(f"--open {path}: {p.stat().st_size} bytes is larger than {MAX_RECORD_BYTES}")
    from robonav.bench.runner import load_results

    records = load_results(p)
    if not 0 <= int(trial) < len(records):
        valid = f"0..{len(records) - 1}" if records else "none: it holds no readable record"
        raise InputError(f"--trial {trial}: {path} has {len(records)} trial record(s) (valid: {valid})")
    return check_record(records[int(trial)], f"{path}#{trial}")


def open_record(path: str, trial: int | None = None) -> dict:
    """What ``robonav gui --open`` replays: a ``result.json``, or trial N of a ``results.jsonl``
    (``--trial N`` or ``FILE#N``)."""
    path, trial = split_trial(str(path), trial)
    if trial is not None or path.endswith(".jsonl"):
        return load_trial(path, trial)
    return load_record(path)


def check_record(rec, path: str) -> dict:
    """``rec`` checked for a replay (see :func:`load_record`); errors name ``path`` and the field."""
    if not isinstance(rec, dict) or rec.get("format") != RESULT_FORMAT:
        got = rec.get("format") if isinstance(rec, dict) else type(rec).__name__
        raise InputError(f"--open {path}: format: expected {RESULT_FORMAT!r}, got {got!r}")
    goal = rec.get("goal")
    if not (isinstance(goal, list) and len(goal) == 3 and all(isinstance(v, (int, float)) and math.isfinite(v)
                                                             for v in goal)):
        raise InputError(f"--open {path}: goal: expected 3 finite numbers [m], got {goal!r}")
    ex = rec.get("executed")
    try:
        t = np.asarray(ex["t"], dtype=float).reshape(-1)
        q = np.asarray(ex["q"], dtype=float).reshape(len(t), 7) if len(t) else np.zeros((0, 7))
    except (TypeError, KeyError, ValueError):
        raise InputError(f"--open {path}: executed: expected {{\"t\": [N numbers], \"q\": [N x 7 numbers]}}") from None
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.diff(t) >= 0)):
        raise InputError(f"--open {path}: executed: t must be finite and non-decreasing, q finite")
    if not isinstance(rec.get("decisions", []), list):
        raise InputError(f"--open {path}: decisions: expected a list")
    return rec


def view_from_record(record: dict) -> EpisodeView:
    """What a finished record shows: its executed motion, decisions and metrics (no perception:
    the record keeps none; the planned paths are not in it either)."""
    ex = record["executed"]
    t = np.asarray(ex["t"], dtype=float).reshape(-1)
    return EpisodeView(record=record, executed_t=t, executed_q=np.asarray(ex["q"], dtype=float).reshape(len(t), 7),
                       wall_time_s=record.get("wall_time_s"))
