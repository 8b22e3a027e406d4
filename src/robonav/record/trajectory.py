"""The executed motion as a ROS 2 ``trajectory_msgs/msg/JointTrajectory`` in a bag (``run --trajectory-out``).

One message on ``TRAJECTORY_TOPIC`` (the ``ros2_kortex`` joint trajectory controller's command
topic), stamped at the start of the motion, ``joint_names`` = Kinova's ``joint_1`` .. ``joint_7``,
one point per executed control sample (all TPEM calls of the run, one time axis as in
``result.json``'s ``executed``): ``positions`` [rad], ``velocities`` [rad/s] (central differences
of the executed positions; one-sided at the ends), ``time_from_start`` [s] from the first sample.
A run that moved nothing writes a message with no points. Storage: mcap (default) or sqlite3.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robonav.errors import InputError
from robonav.robot.model import ARM_JOINTS
from robonav.sensing import rosbag_io as rio

TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
_MSG = "trajectory_msgs/msg/JointTrajectory"


def executed_velocities(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N, 7) [rad/s] of positions ``q`` (N, 7) sampled at times ``t`` (N,) [s]."""
    if len(t) < 2:
        return np.zeros_like(q)
    return np.gradient(q, t, axis=0)


def write_trajectory(path: Path, t, q, *, storage: str = "mcap", topic: str = TRAJECTORY_TOPIC,
                     stamp_s: float = 0.0, frame_id: str = "base_link", option: str = "--trajectory-out") -> Path:
    """Write the motion (``t`` (N,) [s] increasing, ``q`` (N, 7) [rad]) as a new bag directory ``path``."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(len(t), -1)[:, :7] if len(t) else np.zeros((0, 7))
    qd = executed_velocities(t, q)
    t0 = float(t[0]) if len(t) else 0.0
    point = rio.T["trajectory_msgs/msg/JointTrajectoryPoint"]
    pts = [point(positions=q[i].copy(), velocities=qd[i].copy(), accelerations=np.zeros(0), effort=np.zeros(0),
                 time_from_start=rio.to_ros_time(t[i] - t0, duration=True)) for i in range(len(t))]
    msg = rio.T[_MSG](header=rio.header(max(stamp_s, 0.0), frame_id), joint_names=list(ARM_JOINTS), points=pts)
    with rio.open_writer(path, storage, option) as w:
        rio.write_message(w, w.add_connection(topic, _MSG, typestore=rio.TYPESTORE), msg, max(stamp_s, 0.0))
    return Path(path)


def read_trajectory(path: Path, topic: str = TRAJECTORY_TOPIC, option: str = "--trajectory") -> dict:
    """The first JointTrajectory of ``topic``: ``joint_names``, ``t`` (N,) [s] from start,
    ``q`` (N, 7) [rad], ``qd`` (N, 7) [rad/s] in the order of ``joint_names``."""
    with rio.open_reader(path, option) as r:
        _, msg = rio.read_messages(r, topic, _MSG, option)[0]
    names = [str(n) for n in msg.joint_names]
    n = len(names)
    if any(len(p.positions) != n for p in msg.points):
        raise InputError(f"{option}: topic {topic}: a point's positions do not match the {n} joint names")
    return {"joint_names": names,
            "t": np.array([rio.from_ros_time(p.time_from_start) for p in msg.points]),
            "q": np.array([np.asarray(p.positions, dtype=float) for p in msg.points]).reshape(-1, n),
            "qd": np.array([np.asarray(p.velocities, dtype=float) for p in msg.points]).reshape(-1, n)}
