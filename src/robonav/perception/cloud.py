"""Organised point clouds: every depth pixel back-projected into the robot base frame.

``organised_points(depth_m, intrinsics, T_base_cam)`` returns ``points_base`` (H, W, 3) [m] (NaN
where there is no depth) so that image masks index 3D points directly. The per-pixel ray
directions are cached per camera (the fixed camera never moves).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from robonav.sensing.camera import CameraIntrinsics


@lru_cache(maxsize=4)
def _rays_cam(intr: CameraIntrinsics) -> np.ndarray:
    """(H, W, 3) rays in the optical frame with unit z: pixel (u, v) -> ((u-cx)/fx, (v-cy)/fy, 1)."""
    u = (np.arange(intr.width) - intr.cx) / intr.fx
    v = (np.arange(intr.height) - intr.cy) / intr.fy
    rays = np.empty((intr.height, intr.width, 3))
    rays[..., 0] = u[None, :]
    rays[..., 1] = v[:, None]
    rays[..., 2] = 1.0
    return rays


_RAYS_BASE: dict = {}


def rays_base(intr: CameraIntrinsics, T_base_cam: np.ndarray) -> np.ndarray:
    """(H, W, 3) ray directions in the base frame, scaled so that depth z [m] gives the point offset
    (cached per camera rotation; read-only)."""
    R = np.asarray(T_base_cam, dtype=float)[:3, :3]
    key = (intr, np.round(R, 12).tobytes())
    rays = _RAYS_BASE.get(key)
    if rays is None:
        if len(_RAYS_BASE) > 8:
            _RAYS_BASE.clear()
        rays = _rays_cam(intr) @ R.T
        rays.setflags(write=False)
        _RAYS_BASE[key] = rays
    return rays


def organised_points(depth_m: np.ndarray, intr: CameraIntrinsics, T_base_cam: np.ndarray) -> np.ndarray:
    """``points_base`` (H, W, 3) float32 [m] (sub-micrometre resolution over the camera's range);
    NaN where ``depth_m`` is 0 / not finite."""
    z = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, np.nan).astype(np.float32)
    rays = _rays_base32(intr, T_base_cam)
    out = rays * z[..., None]
    out += np.asarray(T_base_cam, dtype=np.float32)[:3, 3]
    return out


def _rays_base32(intr: CameraIntrinsics, T_base_cam: np.ndarray) -> np.ndarray:
    R = np.asarray(T_base_cam, dtype=float)[:3, :3]
    key = ("f32", intr, np.round(R, 12).tobytes())
    rays = _RAYS_BASE.get(key)
    if rays is None:
        rays = rays_base(intr, T_base_cam).astype(np.float32)
        rays.setflags(write=False)
        _RAYS_BASE[key] = rays
    return rays


def project(points_base: np.ndarray, intr: CameraIntrinsics, T_base_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel coordinates ``u``, ``v`` (N,) and depth ``z`` (N,) [m] of base-frame points (N, 3)."""
    T_cam_base = np.linalg.inv(T_base_cam)
    p = np.asarray(points_base, dtype=float) @ T_cam_base[:3, :3].T + T_cam_base[:3, 3]
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intr.fx * p[:, 0] / z + intr.cx
        v = intr.fy * p[:, 1] / z + intr.cy
    return u, v, z
