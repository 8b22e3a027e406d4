"""Recorded RGB-D frames: ROS 2 bags <-> :class:`robonav.sensing.frame.Frame`.

    frames = read_bag(path, BagTopics(), tolerance_s=0.02)          # -> BagRecording
    write_bag(path, frames, storage="mcap", depth_encoding="16UC1")  # what `robonav record` does

Messages (topic defaults = the RealSense ROS 2 driver's with camera name and namespace ``camera``,
and ``ros2_kortex``'s joint states; every one is an option of :class:`BagTopics`):

| topic | type | content |
|---|---|---|
| ``/camera/camera/color/image_raw`` | ``sensor_msgs/msg/Image`` | colour, ``rgb8`` or ``bgr8`` |
| ``/camera/camera/aligned_depth_to_color/image_raw`` | ``sensor_msgs/msg/Image`` | depth registered to the colour image: ``16UC1`` (or ``mono16``) in mm, or ``32FC1`` in m; 0 (or NaN) = no return |
| ``/camera/camera/color/camera_info`` | ``sensor_msgs/msg/CameraInfo`` | ``width``, ``height``, ``k`` (fx, fy, cx, cy [px]); distortion must be zero (perception uses the pinhole model) |
| ``/joint_states`` | ``sensor_msgs/msg/JointState`` | the arm's ``joint_1`` .. ``joint_7`` [rad] by name (other joints, e.g. the gripper's, ignored) |
| ``/tf_static`` | ``tf2_msgs/msg/TFMessage`` | the static transforms from ``base_link`` to ``camera_color_optical_frame`` (a chain is composed) |

Frames. ``base_link`` is the project's base frame (x forward, y left, z up). The camera's optical
frame follows ROS REP 103 / OpenCV: z forward along the viewing ray, x right, y down in the image
-- the project's ``Frame.T_base_cam`` convention, so the static transform base -> optical frame
*is* ``T_base_cam``. (MuJoCo's camera looks along its -z with y up: ``sensing.render`` converts
by diag(1, -1, -1); ``camera_link`` in ROS is x forward, y left, z up: R_link_optical has
columns (0, -1, 0), (0, 0, -1), (1, 0, 0).) ``write_bag`` writes base_link -> camera_link ->
optical frame, as the driver does; ``read_bag`` composes any chain (or two chains from a common
root) between the two frames.

Pairing: every colour image with the depth image nearest in header stamp and the nearest joint
state, each within ``tolerance_s``; the nearest camera info (intrinsics do not change). Colour
images without a partner are skipped; none paired is an error. Stamps are the messages' header
stamps [s]; a frame's ``stamp_s`` is its colour image's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonav.errors import InputError
from robonav.robot.model import ARM_JOINTS
from robonav.sensing import rosbag_io as rio
from robonav.sensing.camera import CameraIntrinsics
from robonav.sensing.frame import Frame
from robonav.sensing.noise import D435, DepthNoiseModel

RGB_ENCODINGS = ("rgb8", "bgr8")
DEPTH_ENCODINGS = ("16UC1", "32FC1")
#: Read as 16UC1 too (the same millimetre image under another name).
_DEPTH_MM = ("16UC1", "mono16")
#: Default pairing tolerance [s] (a 30 Hz stream's frames are 33 ms apart).
TOLERANCE_S = 0.02
#: Frames read from one bag at most (each 640 x 480 frame holds about 2 MB).
MAX_FRAMES = 300
#: Rate the recorded frames are stamped at [Hz].
RECORD_RATE_HZ = 30.0
#: camera_link (x forward, y left, z up) -> optical frame (x right, y down, z forward).
R_LINK_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

_IMAGE, _INFO = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
_JOINTS, _TF = "sensor_msgs/msg/JointState", "tf2_msgs/msg/TFMessage"


@dataclass(frozen=True)
class BagTopics:
    """Topic names and frame ids of a recording (defaults: the RealSense ROS 2 driver's)."""

    rgb: str = "/camera/camera/color/image_raw"
    depth: str = "/camera/camera/aligned_depth_to_color/image_raw"
    camera_info: str = "/camera/camera/color/camera_info"
    joint_states: str = "/joint_states"
    tf_static: str = "/tf_static"
    base_frame: str = "base_link"
    camera_link_frame: str = "camera_link"
    camera_frame: str = "camera_color_optical_frame"


@dataclass(frozen=True)
class BagRecording:
    """The frames of a bag (in stamp order) and what was skipped while pairing."""

    frames: tuple[Frame, ...]
    skipped_rgb: int
    path: str


# ---------------------------------------------------------------------------------- writing
def _image_msg(stamp_s: float, frame_id: str, array: np.ndarray, encoding: str):
    h, w = array.shape[:2]
    data = np.ascontiguousarray(array)
    return rio.T[_IMAGE](header=rio.header(stamp_s, frame_id), height=h, width=w, encoding=encoding,
                         is_bigendian=0, step=int(data.strides[0]), data=data.reshape(-1).view(np.uint8))


def depth_array(depth_m: np.ndarray, encoding: str) -> np.ndarray:
    """The depth image of ``depth_m`` [m] (0 = no return) in ``encoding``: 16UC1 mm or 32FC1 m."""
    if encoding == "16UC1":
        return np.clip(np.round(np.asarray(depth_m, dtype=np.float64) * 1000.0), 0, 65535).astype("<u2")
    if encoding == "32FC1":
        return np.asarray(depth_m, dtype="<f4")
    raise InputError(f"--depth-encoding: unknown {encoding!r} (valid: {', '.join(DEPTH_ENCODINGS)})")


def frame_messages(frame: Frame, topics: BagTopics, depth_encoding: str = "16UC1", rgb_encoding: str = "rgb8") -> dict:
    """topic -> message of one frame (colour, depth, camera info, joint state), stamped ``frame.stamp_s``."""
    if rgb_encoding not in RGB_ENCODINGS:
        raise InputError(f"--rgb-encoding: unknown {rgb_encoding!r} (valid: {', '.join(RGB_ENCODINGS)})")
    t, cam, intr = frame.stamp_s, topics.camera_frame, frame.intrinsics
    rgb = frame.rgb if rgb_encoding == "rgb8" else frame.rgb[..., ::-1]
    info = rio.T[_INFO](
        header=rio.header(t, cam), height=intr.height, width=intr.width, distortion_model="plumb_bob",
        d=np.zeros(5), k=intr.K.reshape(-1).astype(float), r=np.eye(3).reshape(-1),
        p=np.hstack([intr.K, np.zeros((3, 1))]).reshape(-1), binning_x=0, binning_y=0,
        roi=rio.T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
    joints = rio.T[_JOINTS](header=rio.header(t, topics.base_frame), name=list(ARM_JOINTS),
                            position=np.asarray(frame.q, dtype=float), velocity=np.zeros(0), effort=np.zeros(0))
    return {topics.rgb: _image_msg(t, cam, rgb, rgb_encoding),
            topics.depth: _image_msg(t, cam, depth_array(frame.depth_m, depth_encoding), depth_encoding),
            topics.camera_info: info, topics.joint_states: joints}


def tf_static_message(T_base_cam: np.ndarray, topics: BagTopics, stamp_s: float = 0.0):
    """base_link -> camera_link -> optical frame (camera_link at the optical frame's origin)."""
    T_link_opt = np.eye(4)
    T_link_opt[:3, :3] = R_LINK_OPTICAL
    T_base_link = np.asarray(T_base_cam, dtype=float) @ np.linalg.inv(T_link_opt)
    stamped = rio.T["geometry_msgs/msg/TransformStamped"]
    return rio.T[_TF](transforms=[
        stamped(header=rio.header(stamp_s, topics.base_frame), child_frame_id=topics.camera_link_frame,
                transform=rio.transform_msg(T_base_link)),
        stamped(header=rio.header(stamp_s, topics.camera_link_frame), child_frame_id=topics.camera_frame,
                transform=rio.transform_msg(T_link_opt))])


def write_bag(path: Path, frames, *, storage: str = "mcap", depth_encoding: str = "16UC1", rgb_encoding: str = "rgb8",
              topics: BagTopics = BagTopics()) -> Path:
    """Write ``frames`` (one camera pose: the first frame's) as a new bag directory ``path``."""
    frames = list(frames)
    if not frames:
        raise ValueError("write_bag: no frames")
    msgs = [frame_messages(f, topics, depth_encoding, rgb_encoding) for f in frames]   # options checked first
    with rio.open_writer(path, storage) as w:
        tf_conn = w.add_connection(topics.tf_static, _TF, typestore=rio.TYPESTORE)
        conns = {topic: w.add_connection(topic, m.__msgtype__, typestore=rio.TYPESTORE) for topic, m in msgs[0].items()}
        rio.write_message(w, tf_conn, tf_static_message(frames[0].T_base_cam, topics, frames[0].stamp_s),
                          frames[0].stamp_s)
        for f, m in zip(frames, msgs):
            for topic, msg in m.items():
                rio.write_message(w, conns[topic], msg, f.stamp_s)
    return Path(path)


# ---------------------------------------------------------------------------------- reading
def _image_array(msg, topic: str, encodings: tuple[str, ...], option: str) -> np.ndarray:
    enc = str(msg.encoding)
    if enc not in encodings:
        raise InputError(f"{option}: topic {topic}: unsupported encoding {enc!r} (supported: {', '.join(encodings)})")
    ch, dt = {"rgb8": (3, "u1"), "bgr8": (3, "u1"), "16UC1": (1, "u2"), "mono16": (1, "u2"), "32FC1": (1, "f4")}[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    bpp = ch * np.dtype(dt).itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if h < 1 or w < 1 or step < w * bpp or data.size < step * h:
        raise InputError(f"{option}: topic {topic}: image {w} x {h} ({enc}, step {step}) does not match its "
                         f"{data.size} data bytes")
    rows = data[: step * h].reshape(h, step)[:, : w * bpp]
    arr = rows.copy().view(np.dtype(dt).newbyteorder(">" if msg.is_bigendian else "<"))
    return arr.reshape(h, w, ch) if ch == 3 else arr.reshape(h, w)


def _rgb(msg, topic, option) -> np.ndarray:
    a = _image_array(msg, topic, RGB_ENCODINGS, option)
    return np.ascontiguousarray(a[..., ::-1] if msg.encoding == "bgr8" else a)


def _depth_m(msg, topic, option) -> np.ndarray:
    a = _image_array(msg, topic, _DEPTH_MM + ("32FC1",), option)
    z = a.astype(np.float32) * np.float32(0.001) if msg.encoding in _DEPTH_MM else a.astype(np.float32)
    return np.where(np.isfinite(z) & (z > 0), z, np.float32(0.0)).astype(np.float32)


def _intrinsics(msg, topic, option) -> CameraIntrinsics:
    k = np.asarray(msg.k, dtype=float).reshape(-1)
    d = np.asarray(msg.d, dtype=float).reshape(-1)
    if k.size != 9 or not np.all(np.isfinite(k)) or not (k[0] > 0 and k[4] > 0):
        raise InputError(f"{option}: topic {topic}: k must be 9 finite numbers with fx, fy > 0")
    if d.size and (not np.all(np.isfinite(d)) or np.max(np.abs(d)) > 1e-9):
        raise InputError(f"{option}: topic {topic}: non-zero distortion d={d.tolist()} is not supported "
                         "(give rectified images)")
    if int(msg.width) < 1 or int(msg.height) < 1:
        raise InputError(f"{option}: topic {topic}: width and height must be >= 1")
    return CameraIntrinsics(width=int(msg.width), height=int(msg.height), fx=float(k[0]), fy=float(k[4]),
                            cx=float(k[2]), cy=float(k[5]))


def _arm_q(msg, topic, option) -> np.ndarray | None:
    """The 7 arm joints of a JointState by name, or None when one is missing."""
    names = [str(n) for n in msg.name]
    pos = np.asarray(msg.position, dtype=float).reshape(-1)
    if len(pos) != len(names):
        raise InputError(f"{option}: topic {topic}: {len(names)} names but {len(pos)} positions")
    idx = {n: i for i, n in enumerate(names)}
    if any(j not in idx for j in ARM_JOINTS):
        return None
    q = pos[[idx[j] for j in ARM_JOINTS]]
    if not np.all(np.isfinite(q)):
        raise InputError(f"{option}: topic {topic}: non-finite joint positions")
    return q


def _root_pose(tree: dict, frame: str) -> tuple[str, np.ndarray]:
    """(root frame, pose of ``frame`` in it) walking child -> parent links of ``tree``."""
    M, seen = np.eye(4), {frame}
    while frame in tree:
        parent, T = tree[frame]
        M, frame = T @ M, parent
        if frame in seen:
            break   # a cycle: stop at a repeated frame
        seen.add(frame)
    return frame, M


def _T_base_cam(tf_msgs, topics: BagTopics, option) -> np.ndarray:
    tree: dict[str, tuple[str, np.ndarray]] = {}
    for _, m in tf_msgs:
        for ts in m.transforms:
            try:
                tree[str(ts.child_frame_id).lstrip("/")] = (str(ts.header.frame_id).lstrip("/"),
                                                            rio.transform_matrix(ts.transform))
            except ValueError as e:
                raise InputError(f"{option}: topic {topics.tf_static}: transform to {ts.child_frame_id}: {e}") from None
    rb, T_rb = _root_pose(tree, topics.base_frame)
    rc, T_rc = _root_pose(tree, topics.camera_frame)
    if rb != rc:
        raise InputError(f"{option}: topic {topics.tf_static}: no static transform from {topics.base_frame} to "
                         f"{topics.camera_frame} (frames: {', '.join(sorted(set(tree) | {p for p, _ in tree.values()}))})")
    return np.linalg.inv(T_rb) @ T_rc


def _stamp(msg) -> float:
    return rio.from_ros_time(msg.header.stamp)


def _nearest(stamps: np.ndarray, t: float) -> int:
    return int(np.argmin(np.abs(stamps - t)))


def read_bag(path: Path, topics: BagTopics = BagTopics(), *, tolerance_s: float = TOLERANCE_S,
             max_frames: int = MAX_FRAMES, sensor: DepthNoiseModel | None = D435, option: str = "--bag") -> BagRecording:
    """The frames of the bag at ``path`` (see the module docstring). ``sensor``: the depth noise
    model the frames are declared to have (default: the D435's; ``None`` = ideal depth).
    Bad bags raise :class:`InputError` naming the topic and the problem."""
    if not (tolerance_s >= 0 and np.isfinite(tolerance_s)):
        raise InputError(f"--bag-tolerance must be a finite number >= 0 [s], got {tolerance_s}")
    if max_frames < 1:
        raise InputError(f"--bag-frames must be >= 1, got {max_frames}")
    with rio.open_reader(path, option) as r:
        rgbs = rio.read_messages(r, topics.rgb, _IMAGE, option)
        depths = rio.read_messages(r, topics.depth, _IMAGE, option)
        infos = rio.read_messages(r, topics.camera_info, _INFO, option)
        joints = rio.read_messages(r, topics.joint_states, _JOINTS, option)
        tfs = rio.read_messages(r, topics.tf_static, _TF, option)
    T_base_cam = _T_base_cam(tfs, topics, option)
    arm = [(_stamp(m), q) for _, m in joints if (q := _arm_q(m, topics.joint_states, option)) is not None]
    if not arm:
        raise InputError(f"{option}: topic {topics.joint_states}: no joint state names all of the arm's joints "
                         f"({', '.join(ARM_JOINTS)})")
    t_arm = np.array([t for t, _ in arm])
    t_depth = np.array([_stamp(m) for _, m in depths])
    t_info = np.array([_stamp(m) for _, m in infos])
    frames, skipped = [], 0
    for _, m in sorted(rgbs, key=lambda tm: _stamp(tm[1])):
        t = _stamp(m)
        i_d, i_j = _nearest(t_depth, t), _nearest(t_arm, t)
        if abs(t_depth[i_d] - t) > tolerance_s or abs(t_arm[i_j] - t) > tolerance_s:
            skipped += 1
            continue
        if len(frames) >= max_frames:
            break
        intr = _intrinsics(infos[_nearest(t_info, t)][1], topics.camera_info, option)
        rgb = _rgb(m, topics.rgb, option)
        depth = _depth_m(depths[i_d][1], topics.depth, option)
        want = (intr.height, intr.width)
        if rgb.shape[:2] != want or depth.shape != want:
            raise InputError(f"{option}: size mismatch: camera info {intr.width} x {intr.height}, colour "
                             f"{rgb.shape[1]} x {rgb.shape[0]} ({topics.rgb}), depth {depth.shape[1]} x "
                             f"{depth.shape[0]} ({topics.depth})")
        frames.append(Frame(rgb=rgb, depth_m=depth, intrinsics=intr, T_base_cam=T_base_cam, q=arm[i_j][1],
                            stamp_s=t, sensor=sensor))
    if not frames:
        raise InputError(f"{option}: no colour image has a depth image and a joint state within "
                         f"{tolerance_s} s of its stamp ({len(rgbs)} colour, {len(depths)} depth, {len(arm)} joint states)")
    return BagRecording(frames=tuple(frames), skipped_rgb=skipped, path=str(path))
