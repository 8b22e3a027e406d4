"""The run record ``robonav-result/1`` (shared/interfaces.md s.3) and the motion picture.

Fields as interfaces.md defines them; definitions used here:

* ``planning_time_s``: everything but execution, as the paper counts it: perception (env),
  memory queries, decision latency (LLM calls, retries) and TPEM planning time, summed over the
  episode. ``tpem_planning_time_s`` (extra) is the planner-only part.
* ``execution_time_s``: simulated duration of everything executed.
* ``trajectory_points``: points of the time-parameterised trajectories at the 10 Hz waypoint rate of
  a controller command (``robonav.execution.tpem.WAYPOINT_RATE_HZ``; the simulator tracks them at 500 Hz)
  (sum over plan calls).
* ``replans``: plan calls after the first (each follows a failed plan or a monitor stop and
  uses a changed planner or changed parameters).
* ``planner_used``: the planner of each plan call, in order.
* ``min_clearance_m``: smallest true robot-object distance over everything executed (null when
  nothing moved).
* ``executed``: the 7 arm joints at the control rate, all plan calls concatenated, ``t`` from the
  start of the first execution.

Observe moves (decision steps with ``tool: "observe"``, :mod:`robonav.agent.observe`) are real
motion to a viewpoint: their executed samples are in ``executed`` (in time order with the plan
calls), in ``collided`` and ``min_clearance_m``, their durations in ``execution_time_s``, their
trajectory points in ``trajectory_points`` and their TPEM planning time in ``planning_time_s`` /
``tpem_planning_time_s``. They are not plan attempts: ``planner_used`` / ``replans`` count only
``plan`` steps (the observe step's ``input.planner`` names the planner it used). Extra field
``observe_moves``: observe steps taken. ``reached_error_m`` is the distance to the goal, never to
a viewpoint.

Extra fields: ``scenario``, ``detector``, ``memory`` (store, availability and why not, hits used,
entry stored), ``fallbacks``, ``steps``, ``wall_time_s``, ``decision_latency_s``,
``tpem_planning_time_s``, ``final_tcp_error_m``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

RESULT_FORMAT = "robonav-result/1"


def _f(x, nd=6):
    if x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return round(v, nd) if math.isfinite(v) else None


def build_record(ep, *, scene_name: str, goal_xyz, seed: int, scenario: str | None = None,
                 detector: str = "geometric", redact=lambda x: x) -> dict:
    st = ep.state
    outs = st.outcomes
    g = lambda o, k, d=None: getattr(o, k, d)  # noqa: E731
    env_t = sum(h.tool_time_s for h in st.history if h.tool in ("env", "mem"))
    dec_t = sum(h.latency_s for h in st.history)
    scene_t = sum((h.output.get("llm_scene_analysis") or {}).get("latency_s", 0.0) or 0.0 for h in st.history if h.tool == "env")
    tpem_plan = sum(float(g(o, "planning_time_s", 0.0) or 0.0) for o in outs)
    executed_any = [o for o in outs if g(o, "executed_t") is not None and len(g(o, "executed_t")) > 0]
    clearances = [float(g(o, "min_true_clearance_m")) for o in executed_any
                  if g(o, "min_true_clearance_m") is not None and math.isfinite(float(g(o, "min_true_clearance_m")))]
    reached_err = None
    tools = list(getattr(st, "motion_tools", None) or ["plan"] * len(outs))
    if outs and tools[-1] == "plan":
        reached_err = _f(g(outs[-1], "reached_error_m"))
    if reached_err is None and ep.final_tcp_error_m is not None and executed_any:
        reached_err = _f(ep.final_tcp_error_m)
    rec = {
        "format": RESULT_FORMAT,
        "scene": scene_name,
        "goal": [float(v) for v in goal_xyz],
        "seed": int(seed),
        "agent": {k: v for k, v in ep.backend.items()},
        "success": bool(ep.success),
        "reached_error_m": reached_err,
        "collided": any(bool(g(o, "collided", False)) for o in outs),
        "min_clearance_m": _f(min(clearances)) if clearances else None,
        "planning_time_s": _f(env_t + dec_t + scene_t + tpem_plan),
        "execution_time_s": _f(sum(float(g(o, "execution_time_s", 0.0) or 0.0) for o in outs)),
        "trajectory_points": int(sum(int(g(o, "trajectory_points", 0) or 0) for o in outs)),
        "replans": max(0, len(st.attempts) - 1),
        "planner_used": [a.planner for a in st.attempts],
        "decisions": [h.to_json() for h in st.history],
        "executed": {"t": [round(float(v), 6) for v in ep.executed_t],
                     "q": [[round(float(v), 6) for v in row] for row in ep.executed_q]},
        "failure": ep.failure,
        # ---- extras
        "scenario": scenario,
        "detector": detector,
        "memory": ep.memory,
        "fallbacks": sum(1 for h in st.history if h.fallback_reason),
        "steps": ep.steps,
        "wall_time_s": _f(ep.wall_time_s),
        "decision_latency_s": _f(dec_t),
        "tpem_planning_time_s": _f(tpem_plan),
        "final_tcp_error_m": _f(ep.final_tcp_error_m),
        "observe_moves": sum(1 for h in st.history if h.tool == "observe"),
    }
    return redact(rec)


def plot_motion(path: str | Path, scene, record: dict, report: dict | None = None) -> Path:
    """A picture of the executed motion: top and side views of the TCP path among the true
    (filled) and perceived (dashed) obstacles, and the joint angles over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import patches

    from robonav.memory.descriptor import _kinematics

    path = Path(path)
    q = np.asarray(record["executed"]["q"], dtype=float).reshape(-1, 7)
    t = np.asarray(record["executed"]["t"], dtype=float)
    kin = _kinematics()
    idx = np.unique(np.linspace(0, len(q) - 1, min(len(q), 400)).round().astype(int)) if len(q) else []
    tcp = np.array([kin.fk(q[i])[0] for i in idx]) if len(q) else np.zeros((0, 3))
    fig = plt.figure(figsize=(13, 4.6))
    ax1, ax2, ax3 = fig.add_subplot(1, 3, 1), fig.add_subplot(1, 3, 2), fig.add_subplot(1, 3, 3)

    def footprint(ax, o, true: bool):
        kw = dict(fill=true, alpha=0.45 if true else 1.0, fc="0.55", ec="0.2" if true else "tab:blue",
                  ls="-" if true else "--", lw=1.0)
        shape = o["shape"]
        x, y, z = o["position"]
        if shape == "box":
            sx, sy, sz = o["size"]
            yaw = o.get("yaw", 0.0) or 0.0
            c, s = math.cos(yaw), math.sin(yaw)
            corner = (x - (c * sx - s * sy) / 2, y - (s * sx + c * sy) / 2)
            ax.add_patch(patches.Rectangle(corner, sx, sy, angle=math.degrees(yaw), **kw))
            return z, z + sz, (x, max(sx, sy) / 2)
        r = o["radius"]
        h = o.get("height", 2 * r)
        ax.add_patch(patches.Circle((x, y), r, **kw))
        return z, z + h, (x, r)

    def side(ax, o, zlo, zhi, xr, true: bool):
        x, half = xr
        ax.add_patch(patches.Rectangle((x - half, zlo), 2 * half, zhi - zlo, fill=true, alpha=0.45 if true else 1.0,
                                       fc="0.55", ec="0.2" if true else "tab:blue", ls="-" if true else "--", lw=1.0))

    objs = [o.model_dump() if hasattr(o, "model_dump") else o for o in (scene.objects if scene is not None else [])]
    for o in objs:
        zlo, zhi, xr = footprint(ax1, o, True)
        side(ax2, o, zlo, zhi, xr, True)
        m = o.get("motion")
        if m:  # a moving obstacle: where it goes while the arm moves
            p0 = np.asarray(o["position"], dtype=float)
            p1 = p0 + (m["stop_s"] - m["start_s"]) * np.asarray(m["velocity"], dtype=float)
            ax1.annotate("", xy=(p1[0], p1[1]), xytext=(p0[0], p0[1]),
                         arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.2, alpha=0.8))
    for o in (report or {}).get("objects", []) or []:
        try:
            zlo, zhi, xr = footprint(ax1, o, False)
            side(ax2, o, zlo, zhi, xr, False)
        except (KeyError, TypeError):
            continue
    goal = record["goal"]
    for ax, (i, j) in ((ax1, (0, 1)), (ax2, (0, 2))):
        if len(tcp):
            sc = ax.scatter(tcp[:, i], tcp[:, j], c=np.asarray(t)[idx] if len(t) else None, s=4, cmap="viridis", zorder=3)
            ax.plot(tcp[0, i], tcp[0, j], "go", ms=7, zorder=4, label="start")
        ax.plot(goal[i], goal[j], "r*", ms=13, zorder=4, label="goal")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    ax1.plot([0], [0], "ks", ms=6)
    # where each plan call's execution ended short of the goal (a monitor stop): the replans
    ends, n = [], 0
    for d in record.get("decisions", []):
        if d.get("tool") in ("plan", "observe"):
            n += int(d.get("output", {}).get("executed_samples") or 0)
            if d.get("output", {}).get("status") == "stopped" and n > 0:
                ends.append(n - 1)
    for k in ends:
        if k < len(q):
            pk, _ = kin.fk(q[k])
            ax1.plot(pk[0], pk[1], "x", color="tab:red", ms=9, mew=2, zorder=5)
            ax2.plot(pk[0], pk[2], "x", color="tab:red", ms=9, mew=2, zorder=5)
    ax1.set(xlabel="x [m]", ylabel="y [m]", title="top view (grey: true, dashed: perceived, x: stop)")
    ax1.set_xlim(-0.2, 1.0)
    ax1.set_ylim(-0.9, 0.9)
    ax2.set(xlabel="x [m]", ylabel="z [m]", title="side view")
    ax2.set_xlim(-0.2, 1.0)
    ax2.set_ylim(0.0, 1.2)
    ax1.legend(loc="lower left", fontsize=8)
    if len(q):
        for j in range(7):
            ax3.plot(t, q[:, j], lw=1, label=f"q{j + 1}")
        ax3.legend(fontsize=7, ncol=2)
    ax3.set(xlabel="t [s]", ylabel="joint angle [rad]", title="executed joints")
    ax3.grid(alpha=0.3)
    status = "success" if record["success"] else f"failure: {(record.get('failure') or {}).get('kind')}"
    clr = record.get("min_clearance_m")
    fig.suptitle(f"{record['scene']}  |  agent {record['agent'].get('backend')}  |  {status}  |  "
                 f"planners {', '.join(record['planner_used']) or '-'}  |  min clearance "
                 f"{'-' if clr is None else f'{clr:.3f} m'}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
