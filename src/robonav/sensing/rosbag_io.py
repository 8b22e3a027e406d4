"""ROS 2 bag files through ``rosbags`` (pure Python; no ROS install): open, write, time stamps, poses.

A rosbag2 *bag* is a directory (``metadata.yaml`` plus one ``.mcap`` or ``.db3`` storage file);
:func:`open_reader` takes the directory or the storage file itself, :func:`open_writer` creates a
new directory (never overwrites). Messages are (de)serialised as CDR with the ROS 2 Humble type
store (``sensor_msgs``, ``tf2_msgs``, ``trajectory_msgs`` are the same in every ROS 2 release
since). Problems with a user's bag raise :class:`robonav.errors.InputError` naming the option.

Times: a ``builtin_interfaces/Time`` or ``Duration`` (sec, nanosec) <-> float seconds
(:func:`to_ros_time`, :func:`from_ros_time`); poses: a ``geometry_msgs/Transform`` (translation
[m], quaternion x y z w) <-> a 4 x 4 homogeneous matrix (:func:`transform_msg`,
:func:`transform_matrix`).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from robonav.errors import InputError

#: The message definitions used to read and write (Humble's; the used types are stable since).
TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
T = TYPESTORE.types
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
#: rosbag2 metadata version written (Jazzy's; rosbags writes 8 or 9).
BAG_VERSION = 8


def check_storage(storage: str, option: str = "--storage") -> StoragePlugin:
    if storage not in STORAGES:
        raise InputError(f"{option}: unknown storage {storage!r} (valid: {', '.join(STORAGES)})")
    return STORAGES[storage]


def check_new_bag_path(path: Path, option: str = "--out") -> Path:
    """A bag directory that can be created: it must not exist, its parent must be a directory."""
    path = Path(path)
    if path.exists():
        raise InputError(f"{option}: {path} exists; a bag is a new directory (rosbag2 never overwrites)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option}: {parent} is not a directory")
    return path


@contextlib.contextmanager
def open_writer(path: Path, storage: str = "mcap", option: str = "--out"):
    """A new bag at ``path`` (a directory) in ``storage`` (mcap | sqlite3); yields the writer."""
    plugin = check_storage(storage)
    path = check_new_bag_path(path, option)
    with Writer(path, version=BAG_VERSION, storage_plugin=plugin) as w:
        yield w


def write_message(writer, connection, msg, stamp_s: float) -> None:
    """Serialise ``msg`` and write it on ``connection`` at bag time ``stamp_s`` [s]."""
    writer.write(connection, int(round(stamp_s * 1e9)), TYPESTORE.serialize_cdr(msg, msg.__msgtype__))


@contextlib.contextmanager
def open_reader(path: Path, option: str = "--bag"):
    """An open reader of the bag at ``path`` (its directory, or a ``.mcap`` / ``.db3`` file)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{option}: {path} does not exist")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise InputError(f"{option}: {path} is not a ROS 2 bag (a directory without metadata.yaml)")
    if path.is_file() and path.suffix not in (".mcap", ".db3"):
        raise InputError(f"{option}: {path} is not a ROS 2 bag (expected a bag directory, a .mcap or a .db3 file)")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as e:   # rosbags raises several types for a damaged file; all are bad input here
        raise InputError(f"{option}: {path} is not a readable ROS 2 bag ({type(e).__name__}: {e})") from None
    try:
        yield reader
    finally:
        reader.close()


def read_messages(reader, topic: str, msgtype: str, option: str):
    """[(bag time [s], message)] of ``topic`` (which must exist with type ``msgtype``)."""
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise InputError(f"{option}: the bag has no topic {topic} (topics: {have})")
    bad = {c.msgtype for c in conns} - {msgtype}
    if bad:
        raise InputError(f"{option}: topic {topic} carries {', '.join(sorted(bad))}, expected {msgtype}")
    out = []
    try:
        for _, t_ns, raw in reader.messages(connections=conns):
            out.append((t_ns * 1e-9, TYPESTORE.deserialize_cdr(raw, msgtype)))
    except Exception as e:
        raise InputError(f"{option}: topic {topic}: unreadable message ({type(e).__name__}: {e})") from None
    if not out:
        raise InputError(f"{option}: topic {topic} has no messages")
    return out


def to_ros_time(t_s: float, duration: bool = False):
    """``builtin_interfaces/Time`` (or ``Duration``) of ``t_s`` >= 0 [s]."""
    ns = int(round(float(t_s) * 1e9))
    cls = T["builtin_interfaces/msg/Duration" if duration else "builtin_interfaces/msg/Time"]
    return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_ros_time(t) -> float:
    """Seconds of a ``builtin_interfaces/Time`` or ``Duration``."""
    return float(t.sec) + 1e-9 * float(t.nanosec)


def header(stamp_s: float, frame_id: str):
    return T["std_msgs/msg/Header"](stamp=to_ros_time(stamp_s), frame_id=frame_id)


def transform_msg(T_parent_child: np.ndarray):
    """``geometry_msgs/Transform`` of the pose (4, 4) of a child frame in its parent."""
    x, y, z = (float(v) for v in T_parent_child[:3, 3])
    qx, qy, qz, qw = Rotation.from_matrix(T_parent_child[:3, :3]).as_quat()
    return T["geometry_msgs/msg/Transform"](
        translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
        rotation=T["geometry_msgs/msg/Quaternion"](x=float(qx), y=float(qy), z=float(qz), w=float(qw)))


def transform_matrix(tf) -> np.ndarray:
    """4 x 4 pose of a ``geometry_msgs/Transform`` (its quaternion normalised; zero is refused)."""
    q = np.array([tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w], dtype=float)
    p = np.array([tf.translation.x, tf.translation.y, tf.translation.z], dtype=float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(p))) or np.linalg.norm(q) < 1e-9:
        raise ValueError("non-finite translation or a zero quaternion")
    M = np.eye(4)
    M[:3, :3] = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()
    M[:3, 3] = p
    return M
