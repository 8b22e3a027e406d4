"""Self filter: which measured pixels are the robot itself. A pixel is the robot only if the robot
model explains it; a surface the model does not explain is kept, however close to the arm it is.

The robot knows its joint state, so it renders *itself*: a robot-only world (``SimWorld(None)``:
robot and floor, no objects) is put at the same ``q`` and rendered from the same camera, giving
the robot's depth ``z_robot`` per pixel (``robot``: where the robot is nearer than the robot-free
background). A measured pixel with depth ``z`` is **explained by the robot** when

    min_N(z_robot) - tol(z) <= z <= max_N(z_robot) + tol(z),   tol(z) = K_SIGMA sigma(z) + DEPTH_TOL_M

over the robot pixels of its ``(2 DILATE_PX + 1)``-pixel neighbourhood ``N`` (image padding for
calibration error and edge pixels, as MoveIt's ``padding_offset``), ``sigma(z)`` the sensor's
depth noise (``Frame.sensor``; 1 mm for ideal depth). Only those pixels are removed
(``SelfMask.removed``). Everything else stays a measurement: an object in front of the arm, a
surface behind it seen beside its silhouette, an object touching it -- a surface in contact with
the arm or inside its padding that the model does not explain is an obstacle (the previous
filter removed every pixel of the padded silhouette that was not clearly in front of the arm, so
an object resting against the gripper vanished).

The robot may be rendered at a fraction of the processing resolution (``RENDER_DECIMATION``); it
renders at full resolution (1). The measured depth is never compared with the simulator's
segmentation of the real world. The robot-only world doubles as the robot's model for the
report: the TCP position and the robot's collision geoms at ``q``.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy import ndimage

from robonav.perception.cloud import rays_base
from robonav.perception.decimate import decimated_intrinsics, upsample_nearest
from robonav.robot.model import TCP_SITE
from robonav.sensing.camera import DEPTH_MAX_M, CameraIntrinsics
from robonav.sensing.noise import DepthNoiseModel
from robonav.sensing.render import CameraRenderer
from robonav.world.simulator import SimWorld

#: Image neighbourhood of the depth comparison [px at 640 x 480] (MoveIt: padding_offset).
DILATE_PX = 2
#: Depth tolerance: K_SIGMA noise sigmas plus DEPTH_TOL_M (quantisation, rendering) [m].
K_SIGMA = 4.0
DEPTH_TOL_M = 0.003
#: Noise sigma assumed for ideal depth [m].
IDEAL_SIGMA_M = 0.001
#: The robot-only view is rendered at 1 / RENDER_DECIMATION of the processing resolution.
RENDER_DECIMATION = 1


@dataclass(frozen=True)
class SelfMask:
    """``robot`` (H, W) bool: pixels where the rendered robot is (unpadded); ``removed`` (H, W)
    bool: the measured pixels the robot model explains (taken out of the measurement);
    ``robot_depth_m`` the rendered robot depth (0 elsewhere); ``tcp_position`` (3,) [m] at ``q``;
    ``render_s``: wall time of the robot model's render [s]."""

    robot: np.ndarray
    removed: np.ndarray
    robot_depth_m: np.ndarray
    tcp_position: np.ndarray
    render_s: float = 0.0


class SelfFilter:
    """A robot-only world and its camera renderer at the processing resolution ``intrinsics``
    (one per process and resolution; the renderer is not thread-safe). ``dilate_px`` is given at
    640 x 480 and scaled to the resolution."""

    def __init__(self, intrinsics: CameraIntrinsics = CameraIntrinsics(), dilate_px: int = DILATE_PX):
        self.world = SimWorld(None)
        self.intrinsics = intrinsics
        self.render_factor = RENDER_DECIMATION if intrinsics.width % RENDER_DECIMATION == 0 else 1
        self.renderer = CameraRenderer(self.world.model, decimated_intrinsics(intrinsics, self.render_factor))
        self.dilate_px = max(1, int(round(dilate_px * intrinsics.width / CameraIntrinsics().width)))
        self._tcp = mujoco.mj_name2id(self.world.model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self._background: np.ndarray | None = None
        self._pose = self.renderer.T_base_cam(self.world.data)

    def _background_depth(self, frame) -> np.ndarray:
        """Depth [m] of the robot-free background per pixel: the z = 0 floor plane, or inf."""
        if self._background is None:
            rays = rays_base(frame.intrinsics, frame.T_base_cam)
            cz = frame.T_base_cam[2, 3]
            with np.errstate(divide="ignore", invalid="ignore"):
                z = np.where(rays[..., 2] < -1e-9, -cz / rays[..., 2], np.inf)
            self._background = np.minimum(z, np.inf)
        return self._background

    def mask(self, q: np.ndarray, depth_m: np.ndarray, T_base_cam: np.ndarray | None = None,
             sensor: DepthNoiseModel | None = None) -> SelfMask:
        """The self mask for measured ``depth_m`` (H, W) [m] taken with the arm at ``q`` (7,) [rad]
        from the camera pose ``T_base_cam`` (4, 4) (default: the model's fixed camera); ``sensor``
        the depth noise model of the measurement (None: ideal depth)."""
        if T_base_cam is not None and not np.allclose(T_base_cam, self._pose, atol=1e-9):
            self.renderer.set_pose(T_base_cam)
            self._pose = np.array(T_base_cam, dtype=float)
            self._background = None
        self.world.reset(np.asarray(q, dtype=float))
        t0 = time.perf_counter()
        frame = self.renderer.render(self.world.data, rgb=False, depth=True, segmentation=False)
        render_s = time.perf_counter() - t0
        zr = frame.depth_m.astype(np.float64)
        background = self._background_depth(frame)
        robot = (zr < np.minimum(background, DEPTH_MAX_M * 20) - 0.005) & (zr > 0)
        shape = (self.intrinsics.height, self.intrinsics.width)
        robot = upsample_nearest(robot, self.render_factor, shape)
        zr = upsample_nearest(zr, self.render_factor, shape)
        k = 2 * self.dilate_px + 1
        removed = np.zeros(robot.shape, bool)
        vv, uu = np.nonzero(robot)
        if len(vv):
            p = self.dilate_px + 1
            v0, v1 = max(vv.min() - p, 0), min(vv.max() + p + 1, robot.shape[0])
            u0, u1 = max(uu.min() - p, 0), min(uu.max() + p + 1, robot.shape[1])
            rob = robot[v0:v1, u0:u1]
            sub = zr[v0:v1, u0:u1]
            z_near = ndimage.minimum_filter(np.where(rob, sub, np.inf), size=k, mode="nearest")
            z_far = ndimage.maximum_filter(np.where(rob, sub, -np.inf), size=k, mode="nearest")
            d = depth_m[v0:v1, u0:u1].astype(np.float64)
            sigma = sensor.sigma_m(d) if sensor is not None else np.full(d.shape, IDEAL_SIGMA_M)
            tol = K_SIGMA * sigma + DEPTH_TOL_M
            removed[v0:v1, u0:u1] = (d > 0) & np.isfinite(z_near) & (d >= z_near - tol) & (d <= z_far + tol)
        return SelfMask(robot=robot, removed=removed, robot_depth_m=np.where(robot, zr, 0.0),
                        tcp_position=self.world.data.site_xpos[self._tcp].copy(), render_s=render_s)


#: Per thread: resolution -> its self filter. A renderer's EGL context is current in the thread
#: that renders with it, so runs on several threads at once (the GUI's tabs) each need their own.
_FILTERS = threading.local()


def self_filter(intrinsics: CameraIntrinsics = CameraIntrinsics()) -> SelfFilter:
    """This thread's self filter for a resolution (created on first use: a renderer costs ~0.4 s)."""
    filters = getattr(_FILTERS, "by_intrinsics", None)
    if filters is None:
        filters = _FILTERS.by_intrinsics = {}
    f = filters.get(intrinsics)
    if f is None:
        f = filters[intrinsics] = SelfFilter(intrinsics)
    return f
