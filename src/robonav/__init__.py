"""RoboNav-Arm: agentic, safety-aware obstacle avoidance for a Kinova Gen3 + Robotiq 2F-85.

Frames: the robot base frame (origin at the centre of the base on the ground plane z = 0,
x forward, y left, z up). Units: metres, radians, seconds. Quaternions are ``wxyz``.
"""

import os as _os

# Headless CPU rendering (Mesa EGL) unless the user chose another MuJoCo GL backend.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
