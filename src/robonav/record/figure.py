"""The executed motion of a run record as a picture (``robonav run`` writes ``motion.png``)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np

from robonav.robot.kinematics import tcp_position
from robonav.world.primitives import primitive_from_object

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the non-interactive backend is chosen)
from matplotlib import patches  # noqa: E402


def plot_motion(path: str | Path, scene, record: dict, report: dict | None = None) -> Path:
    """A picture of the executed motion: top and side views of the TCP path among the true
    (filled) and perceived (dashed) obstacles, and the joint angles over time."""
    path = Path(path)
    q = np.asarray(record["executed"]["q"], dtype=float).reshape(-1, 7)
    t = np.asarray(record["executed"]["t"], dtype=float)
    idx = np.unique(np.linspace(0, len(q) - 1, min(len(q), 400)).round().astype(int)) if len(q) else []
    tcp = np.array([tcp_position(q[i]) for i in idx]) if len(q) else np.zeros((0, 3))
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

    objs = [_drawn(o) for o in (scene.objects if scene is not None else [])]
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
            ax.scatter(tcp[:, i], tcp[:, j], c=np.asarray(t)[idx] if len(t) else None, s=4, cmap="viridis", zorder=3)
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
            pk = tcp_position(q[k])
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


def _drawn(o) -> dict:
    """A true object as scene-file fields to draw (a mesh object: its axis-aligned bounding box)."""
    d = o.model_dump() if hasattr(o, "model_dump") else dict(o)
    if d.get("shape") == "mesh":
        box = primitive_from_object(o)
        d = {"shape": "box", "position": d["position"], "size": list(box.dims), "yaw": 0.0, "motion": d.get("motion")}
    return d

