"""Pictures of one perception: the measured depth, the instance masks and an overlay.

* ``depth.png``: measured depth, colour-mapped (near = bright), black = no return;
* ``masks.png``: one colour per instance, the self-filtered robot in dark grey;
* ``overlay.png``: left, detections drawn on the RGB image (outline, id, label, zone); right, a top
  view (base frame, x up the page... drawn with x to the right) of the reported primitives coloured
  by zone beside the true objects (dashed), with the workspace sector, the tool and the goal.

Matplotlib with the Agg backend; nothing here is imported by the perception pipeline itself.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image

from robonav.perception.cloud import project
from robonav.world import workspace as ws
from robonav.world.primitives import primitive_from_object

ZONE_COLOURS = {"inside": (0.15, 0.45, 0.95), "critical": (0.90, 0.15, 0.15), "outside": (0.45, 0.45, 0.45)}


def _palette(n: int) -> np.ndarray:
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return np.array([cmap(i % 20)[:3] for i in range(max(n, 1))])


def depth_image(depth_m: np.ndarray, max_m: float = 2.5) -> np.ndarray:
    import matplotlib

    z = np.clip(depth_m / max_m, 0, 1)
    rgb = (matplotlib.colormaps["magma_r"](z)[..., :3] * 255).astype(np.uint8)
    rgb[depth_m <= 0] = 0
    return rgb


def mask_image(instance_mask: np.ndarray, robot_mask: np.ndarray | None = None) -> np.ndarray:
    n = int(instance_mask.max()) + 1
    pal = (_palette(n) * 255).astype(np.uint8)
    out = np.full(instance_mask.shape + (3,), 255, np.uint8)
    if robot_mask is not None:
        out[robot_mask] = (70, 70, 70)
    sel = instance_mask >= 0
    out[sel] = pal[instance_mask[sel]]
    return out


def _outline_xy(shape: str, position, dims, yaw: float) -> np.ndarray:
    x, y = float(position[0]), float(position[1])
    if shape == "box":
        hx, hy = dims[0] / 2, dims[1] / 2
        c, s = math.cos(yaw), math.sin(yaw)
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
        return corners @ np.array([[c, s], [-s, c]]) + [x, y]
    r = dims[0]
    t = np.linspace(0, 2 * math.pi, 48)
    return np.column_stack([x + r * np.cos(t), y + r * np.sin(t)])


def _truth_dims(obj):
    """(dims, yaw) of a true object's outline (a mesh: its axis-aligned bounding box)."""
    if obj.shape == "mesh":
        return primitive_from_object(obj).dims, 0.0
    if obj.shape == "box":
        return tuple(obj.size), obj.yaw
    if obj.shape == "cylinder":
        return (obj.radius, obj.height), 0.0
    return (obj.radius,), 0.0


def overlay_figure(perception, scene=None, path: str | Path | None = None):
    """The overlay picture (RGB + detections | top view of reported vs true); saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Wedge

    rep = perception.report
    frame = perception.frame
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(15, 6.2), gridspec_kw={"width_ratios": [1.35, 1]})
    ax0.imshow(frame.rgb)
    robot = perception.robot_mask
    if robot.any():
        ax0.contour(robot, levels=[0.5], colors=["#ffcc00"], linewidths=0.8)
    for i, o in enumerate(rep.objects):
        m = perception.instance_mask == i
        if not m.any():
            continue
        col = ZONE_COLOURS[o.zone]
        ax0.contour(m, levels=[0.5], colors=[col], linewidths=1.4)
        vv, uu = np.nonzero(m)
        ax0.text(uu.mean(), vv.min() - 4, f"{o.id} {o.shape}\n{o.zone}", color="white", fontsize=7, ha="center",
                 va="bottom", bbox=dict(facecolor=col, alpha=0.75, pad=1, edgecolor="none"))
    # goal in the image
    if rep.goal is not None:
        u, v, z = project(np.array([rep.goal]), frame.intrinsics, frame.T_base_cam)
        if z[0] > 0:
            ax0.plot(u, v, marker="*", color="lime", markersize=14, markeredgecolor="k")
    ax0.set_title(f"detections ({rep.detector}, noise {'on' if rep.noise else 'off'}): {rep.obstacle_count} objects; "
                  f"arm outline yellow", fontsize=9)
    ax0.axis("off")

    # top view: x to the right, y up
    wedge = Wedge((0, 0), ws.R_MAX_M, -math.degrees(ws.AZIMUTH_MAX_RAD), math.degrees(ws.AZIMUTH_MAX_RAD),
                  width=ws.R_MAX_M - ws.R_MIN_M, facecolor=(0.85, 0.95, 0.85), edgecolor=(0.4, 0.6, 0.4), lw=0.8)
    ax1.add_patch(wedge)
    ax1.add_patch(plt.Circle((0, 0), 0.08, color="0.3"))
    if scene is not None:
        for obj in scene.objects:
            dims, yaw = _truth_dims(obj)
            xy = _outline_xy("box" if obj.shape == "mesh" else obj.shape, obj.position, dims, yaw)
            ax1.plot(xy[:, 0], xy[:, 1], "k--", lw=1.0)
            ax1.text(obj.position[0], obj.position[1], obj.id, fontsize=6, color="0.25", ha="center", va="center")
    for o in rep.objects:
        xy = _outline_xy(o.shape, o.position, o.dims, o.yaw)
        col = ZONE_COLOURS[o.zone]
        ax1.fill(xy[:, 0], xy[:, 1], color=col, alpha=0.35)
        ax1.plot(xy[:, 0], xy[:, 1], color=col, lw=1.5)
        grown = _outline_xy(o.shape, o.position, tuple(d + 2 * o.uncertainty_m if k < (2 if o.shape == "box" else 1) else d
                                                       for k, d in enumerate(o.dims)), o.yaw)
        ax1.plot(grown[:, 0], grown[:, 1], color=col, lw=0.6, ls=":")
        ax1.plot(o.position[0], o.position[1], "+", color=col, ms=6)
        if o.position_paper is not None:
            ax1.plot(o.position_paper[0], o.position_paper[1], "x", color="m", ms=4)
    if rep.tcp_position is not None:
        ax1.plot(rep.tcp_position[0], rep.tcp_position[1], "o", color="orange", ms=6, label="tool (TCP)")
        if rep.goal is not None:
            ax1.plot([rep.tcp_position[0], rep.goal[0]], [rep.tcp_position[1], rep.goal[1]], color="orange", lw=0.8, ls="--")
    if rep.goal is not None:
        ax1.plot(rep.goal[0], rep.goal[1], "*", color="lime", ms=14, markeredgecolor="k", label="goal")
    ax1.plot([], [], "k--", label="truth")
    for z, c in ZONE_COLOURS.items():
        ax1.plot([], [], color=c, lw=4, alpha=0.6, label=f"reported: {z}")
    ax1.plot([], [], "+", color="k", label="support point (footprint)")
    ax1.plot([], [], "x", color="m", label="paper's p_i")
    ax1.plot([], [], ":", color="k", label="grown by uncertainty")
    ax1.set_aspect("equal")
    ax1.set_xlim(-0.25, 1.35)
    ax1.set_ylim(-1.0, 1.0)
    ax1.grid(alpha=0.3)
    ax1.set_xlabel("x [m] (base frame)")
    ax1.set_ylabel("y [m]")
    ax1.legend(fontsize=6.5, loc="lower left", framealpha=0.85)
    ax1.set_title(f"top view; safe_to_move={rep.safe_to_move}, visible {100 * rep.workspace_visible_fraction:.0f} %",
                  fontsize=9)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
        plt.close(fig)
    return fig


def write_pictures(perception, out_dir: str | Path, scene=None) -> dict[str, Path]:
    """Write rgb.png, depth.png, masks.png and overlay.png into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {k: out / f"{k}.png" for k in ("rgb", "depth", "masks", "overlay")}
    Image.fromarray(perception.frame.rgb).save(paths["rgb"])
    Image.fromarray(depth_image(perception.frame.depth_m)).save(paths["depth"])
    Image.fromarray(mask_image(perception.instance_mask, perception.robot_mask)).save(paths["masks"])
    overlay_figure(perception, scene, paths["overlay"])
    return paths
