"""The paper's fixed RGB-D camera: pose, intrinsics and MuJoCo rendering.

Pose (base frame): position (-0.55, 0, 0.85) m, orientation roll/pitch/yaw = (0, 0.698, 0) rad:
behind the robot, pitched 40 deg down, looking along +x over the robot at its workspace.

Intrinsics: a RealSense D435-like depth stream at 640 x 480: fx = fy = 385.0 px, cx = 319.5,
cy = 239.5 (vertical field of view 63.9 deg, horizontal 79.4 deg), range 0.2 .. 4.0 m.

Optical frame convention (OpenCV): x right, y down, z forward along the viewing ray; pixel
(u, v) with depth z [m] back-projects to ((u - cx) z / fx, (v - cy) z / fy, z) in that frame, and
``T_base_optical`` maps it to the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CAMERA_NAME = "rgbd"
CAMERA_POSITION_M = np.array([-0.55, 0.0, 0.85])
CAMERA_PITCH_RAD = 0.698
WIDTH, HEIGHT = 640, 480
FX = FY = 385.0
DEPTH_MIN_M, DEPTH_MAX_M = 0.2, 4.0


@dataclass(frozen=True)
class CameraIntrinsics:
    width: int = WIDTH
    height: int = HEIGHT
    fx: float = FX
    fy: float = FY
    cx: float = (WIDTH - 1) / 2.0
    cy: float = (HEIGHT - 1) / 2.0

    @property
    def fovy_deg(self) -> float:
        return math.degrees(2.0 * math.atan(self.height / (2.0 * self.fy)))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


def T_base_optical(position=CAMERA_POSITION_M, pitch: float = CAMERA_PITCH_RAD) -> np.ndarray:
    """4x4 pose of the camera's optical frame (x right, y down, z forward) in the base frame."""
    c, s = math.cos(pitch), math.sin(pitch)
    forward = np.array([c, 0.0, -s])
    right = np.array([0.0, -1.0, 0.0])
    down = np.cross(forward, right)  # completes x right, y down, z forward
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = right, down, forward
    T[:3, 3] = position
    return T


def mjcf_camera_element(intr: CameraIntrinsics = CameraIntrinsics(), position=CAMERA_POSITION_M,
                        pitch: float = CAMERA_PITCH_RAD) -> str:
    """The ``<camera>`` element for the world MJCF (MuJoCo cameras look along their -z, y up)."""
    c, s = math.cos(pitch), math.sin(pitch)
    # camera x = image right = -y_base; camera y = image up
    xyaxes = f"0 -1 0 {s:.9f} 0 {c:.9f}"
    p = " ".join(f"{v:.6f}" for v in position)
    return f'<camera name="{CAMERA_NAME}" pos="{p}" xyaxes="{xyaxes}" fovy="{intr.fovy_deg:.6f}"/>'


def backproject(depth_m: np.ndarray, intr: CameraIntrinsics, T_base_cam: np.ndarray,
                mask: np.ndarray | None = None) -> np.ndarray:
    """Points (N, 3) [m] in the base frame for the valid (finite, > 0) pixels of ``depth_m``."""
    valid = np.isfinite(depth_m) & (depth_m > 0)
    if mask is not None:
        valid &= mask
    v, u = np.nonzero(valid)
    z = depth_m[v, u]
    pts_cam = np.stack([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z], axis=1)
    return pts_cam @ T_base_cam[:3, :3].T + T_base_cam[:3, 3]
