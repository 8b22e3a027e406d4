"""Depth decimation (the RealSense "decimation filter"): 2 x 2 blocks -> one pixel.

With ``robonav.perception.pipeline.DECIMATION`` = 2 perception processes the 640 x 480 frame at
320 x 240: four times fewer points for the floor fit, the clustering and the fits, with averaged
(less noisy) depth. (The benchmark found that this costs precision and coverage, so the default
processes the full frame; the filter stays available.) Each output pixel combines the
valid depths of its block without mixing surfaces: the values within ``jump_m`` (3 cm) of the
block's nearest valid depth are averaged (a block straddling an object edge takes the nearer
surface, so no "flying pixels" appear between an object and the background); a block with no
valid depth has none. The decimated image is an ordinary pinhole image with the intrinsics of
``decimated_intrinsics``.
"""

from __future__ import annotations

import numpy as np

from robonav.sensing.camera import CameraIntrinsics

JUMP_M = 0.03


def decimated_intrinsics(intr: CameraIntrinsics, factor: int) -> CameraIntrinsics:
    """Pinhole intrinsics of an image decimated by ``factor`` (pixel centres of the blocks)."""
    if factor == 1:
        return intr
    return CameraIntrinsics(width=intr.width // factor, height=intr.height // factor, fx=intr.fx / factor,
                            fy=intr.fy / factor, cx=(intr.cx + 0.5) / factor - 0.5, cy=(intr.cy + 0.5) / factor - 0.5)


def decimate_depth(depth_m: np.ndarray, factor: int, jump_m: float = JUMP_M) -> np.ndarray:
    """(H / factor, W / factor) float32 depth [m] (0 = none) from (H, W) depth (0 = none)."""
    if factor == 1:
        return np.asarray(depth_m, dtype=np.float32)
    h, w = depth_m.shape
    hh, ww = h // factor, w // factor
    blocks = np.asarray(depth_m[:hh * factor, :ww * factor], dtype=np.float32)
    blocks = blocks.reshape(hh, factor, ww, factor).transpose(0, 2, 1, 3).reshape(hh, ww, factor * factor)
    valid = blocks > 0
    zmin = np.where(valid, blocks, np.inf).min(axis=2)
    near = valid & (blocks <= zmin[..., None] + np.float32(jump_m))
    n = near.sum(axis=2)
    s = np.where(near, blocks, 0.0).sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n > 0, s / np.maximum(n, 1), 0.0)
    return out.astype(np.float32)


def decimate_nearest(image: np.ndarray, factor: int) -> np.ndarray:
    """Top-left pixel of every block (for labels / colour)."""
    return image if factor == 1 else image[::factor, ::factor][: image.shape[0] // factor, : image.shape[1] // factor]


def upsample_nearest(image: np.ndarray, factor: int, shape: tuple[int, int]) -> np.ndarray:
    """Back to full resolution by repetition, cropped / padded to ``shape``."""
    if factor == 1:
        return image
    up = np.repeat(np.repeat(image, factor, axis=0), factor, axis=1)
    out = np.zeros(shape + up.shape[2:], dtype=up.dtype) if up.shape[:2] != shape else up
    if out is not up:
        out[: up.shape[0], : up.shape[1]] = up[: shape[0], : shape[1]]
    return out
