"""Small synthetic frames and hand-made (possibly broken) bags for the bag tests."""

from __future__ import annotations

import numpy as np

from robonav.sensing import rosbag_io as rio
from robonav.sensing.bag import BagTopics, frame_messages, tf_static_message
from robonav.sensing.camera import CameraIntrinsics, T_base_optical
from robonav.sensing.frame import Frame

SMALL = CameraIntrinsics(width=32, height=24, fx=20.0, fy=21.0, cx=15.5, cy=11.5)
Q = np.array([0.1, 0.2618, 3.1416, -2.2689, -0.2, 0.9599, 1.5708])


def small_frame(i: int = 0, stamp_s: float | None = None) -> Frame:
    rng = np.random.default_rng(i)
    depth = np.round(rng.uniform(0.3, 2.5, (SMALL.height, SMALL.width)), 3).astype(np.float32)
    depth[0, :5] = 0.0   # no returns
    return Frame(rgb=rng.integers(0, 256, (SMALL.height, SMALL.width, 3), dtype=np.uint8), depth_m=depth,
                 intrinsics=SMALL, T_base_cam=T_base_optical(), q=Q + 0.01 * i,
                 stamp_s=i / 30.0 if stamp_s is None else stamp_s)


def write_custom_bag(path, frames, *, topics: BagTopics = BagTopics(), mutate=None, tf=True, storage="mcap"):
    """A bag of ``frames`` whose per-frame messages ``mutate(topic_to_msg)`` may change (return a
    dict topic -> message or None to drop); ``tf=False`` leaves out /tf_static."""
    with rio.open_writer(path, storage) as w:
        conns = {}

        def put(topic, msg, t):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=rio.TYPESTORE)
            rio.write_message(w, conns[topic], msg, t)

        if tf:
            put(topics.tf_static, tf_static_message(frames[0].T_base_cam, topics), 0.0)
        for f in frames:
            msgs = frame_messages(f, topics)
            if mutate is not None:
                msgs = mutate(msgs)
            for topic, msg in msgs.items():
                if msg is not None:
                    put(topic, msg, f.stamp_s)
    return path
