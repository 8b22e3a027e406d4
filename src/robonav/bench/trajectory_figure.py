"""The paper's trajectory figure: the robot's executed motion among the obstacles.

Rendered with MuJoCo from an oblique free camera: the final pose solid, earlier poses as ghosts,
the tool-centre-point path as a red tube and the goal as a green ball.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from robonav.robot.model import ROBOT_BODIES, TCP_SITE
from robonav.world.simulator import SimWorld

WIDTH, HEIGHT = 960, 720


def _add_geom(scene: mujoco.MjvScene, kind, size, pos, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float), np.eye(3).ravel(), np.asarray(rgba, np.float32))
    scene.ngeom += 1


def _add_segment(scene: mujoco.MjvScene, p0, p1, width, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(p0, float), np.asarray(p1, float))
    scene.ngeom += 1


def render_trajectory(scene, executed_q: np.ndarray, goal_xyz, out_path: Path, *, executed_t: np.ndarray | None = None,
                      ghosts: int = 5) -> Path:
    """Write a PNG of ``executed_q`` (N, 7) in ``scene`` (objects at their final positions)."""
    from PIL import Image

    q = np.asarray(executed_q, dtype=float)
    world = SimWorld(scene)
    m, d = world.model, world.data
    world.reset(q[0] if len(q) else world.q)
    if executed_t is not None and len(executed_t):
        world.move_obstacles(float(executed_t[-1]))
    robot_bodies = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ROBOT_BODIES}
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
    tcp = []
    for qk in q[:: max(1, len(q) // 150)] if len(q) else []:
        d.qpos[world.qadr] = qk
        mujoco.mj_kinematics(m, d)
        tcp.append(d.site_xpos[site].copy())
    if len(q):
        d.qpos[world.qadr] = q[-1]
        mujoco.mj_kinematics(m, d)
        tcp.append(d.site_xpos[site].copy())

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [0.30, 0.05, 0.20]
    cam.distance, cam.azimuth, cam.elevation = 2.1, -140.0, -30.0
    opt = mujoco.MjvOption()
    opt.geomgroup[3] = 0
    opt.sitegroup[:] = 0
    renderer = mujoco.Renderer(m, HEIGHT, WIDTH)
    try:
        def shot(qk, overlay: bool):
            d.qpos[world.qadr] = qk
            mujoco.mj_forward(m, d)
            # segmentation first, from the model's own geoms only (the Renderer cannot map the
            # ids of user geoms added to the scene)
            renderer.update_scene(d, camera=cam, scene_option=opt)
            renderer.enable_segmentation_rendering()
            seg = renderer.render()
            renderer.disable_segmentation_rendering()
            renderer.update_scene(d, camera=cam, scene_option=opt)
            if overlay:
                for a, b in zip(tcp[:-1], tcp[1:]):
                    _add_segment(renderer.scene, a, b, 0.006, (0.9, 0.1, 0.1, 1.0))
                _add_geom(renderer.scene, mujoco.mjtGeom.mjGEOM_SPHERE, (0.018, 0, 0), goal_xyz, (0.1, 0.8, 0.2, 0.9))
            rgb = renderer.render().copy()
            is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
            ids = np.where(is_geom, seg[..., 0], -1)
            robot_mask = np.isin(ids, [g for g in range(m.ngeom) if m.geom_bodyid[g] in robot_bodies])
            return rgb, robot_mask

        if not len(q):
            final, _ = shot(world.q, True)
        else:
            final, final_mask = shot(q[-1], True)
            out = final.astype(float)
            for k in np.linspace(0, len(q) - 1, ghosts + 2)[1:-1].astype(int) if ghosts else []:
                ghost, mask = shot(q[k], False)
                sel = mask & ~final_mask
                out[sel] = 0.55 * out[sel] + 0.45 * ghost[sel]
            final = out.clip(0, 255).astype(np.uint8)
        out_path = Path(out_path)
        out_path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(final).save(out_path)
        return out_path
    finally:
        renderer.close()
