"""ROS 2 bags in (robonav.sensing.bag): encodings, frames, pairing, bad bags; the record -> perceive round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bag_helpers import SMALL, small_frame, write_custom_bag
from hostile_inputs import assert_refused, cli

from robonav.sensing import rosbag_io as rio
from robonav.sensing.bag import R_LINK_OPTICAL, BagTopics, read_bag, write_bag
from robonav.sensing.camera import CAMERA_PITCH_RAD, T_base_optical


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
@pytest.mark.parametrize("depth_encoding", ["16UC1", "32FC1"])
@pytest.mark.parametrize("rgb_encoding", ["rgb8", "bgr8"])
def test_write_then_read_gives_the_frames_back(tmp_path, storage, depth_encoding, rgb_encoding):
    frames = [small_frame(i) for i in range(3)]
    write_bag(tmp_path / "b", frames, storage=storage, depth_encoding=depth_encoding, rgb_encoding=rgb_encoding)
    rec = read_bag(tmp_path / "b")
    assert len(rec.frames) == 3 and rec.skipped_rgb == 0
    for a, b in zip(frames, rec.frames):
        assert np.array_equal(a.rgb, b.rgb)                     # channel order restored for bgr8
        assert b.depth_m.dtype == np.float32
        tol = 0.0005 if depth_encoding == "16UC1" else 0.0      # 16UC1 is whole millimetres
        assert np.max(np.abs(a.depth_m - b.depth_m)) <= tol + 1e-7
        assert np.array_equal(a.depth_m == 0, b.depth_m == 0)
        assert np.allclose(a.T_base_cam, b.T_base_cam, atol=1e-12)
        assert np.array_equal(a.q, b.q) and b.intrinsics == SMALL and b.stamp_s == pytest.approx(a.stamp_s, abs=1e-9)
    storage_file = next((tmp_path / "b").glob("*.mcap" if storage == "mcap" else "*.db3"))
    assert len(read_bag(storage_file).frames) == 3               # the storage file alone reads too


def test_static_transform_follows_the_ros_optical_convention(tmp_path):
    """base_link -> camera_link (x forward, y left, z up) -> optical (z forward, x right, y down);
    composed, it is T_base_cam, whose z axis looks over the robot, pitched down by the camera's pitch."""
    write_bag(tmp_path / "b", [small_frame()])
    with rio.open_reader(tmp_path / "b") as r:
        (_, tf), = rio.read_messages(r, "/tf_static", "tf2_msgs/msg/TFMessage", "--bag")
    (base_link, link_opt) = tf.transforms
    assert (base_link.header.frame_id, base_link.child_frame_id) == ("base_link", "camera_link")
    assert (link_opt.header.frame_id, link_opt.child_frame_id) == ("camera_link", "camera_color_optical_frame")
    T_bl, T_lo = rio.transform_matrix(base_link.transform), rio.transform_matrix(link_opt.transform)
    assert np.allclose(T_lo[:3, :3], R_LINK_OPTICAL, atol=1e-12)
    assert np.allclose(T_bl @ T_lo, T_base_optical(), atol=1e-12)
    c, s = np.cos(CAMERA_PITCH_RAD), np.sin(CAMERA_PITCH_RAD)
    assert np.allclose(T_bl[:3, 0], [c, 0, -s], atol=1e-9)       # camera_link x = viewing direction
    assert np.allclose(T_bl[:3, 1], [0, 1, 0], atol=1e-9)        # camera_link y = image left = base y
    assert np.allclose((T_bl @ T_lo)[:3, 2], T_bl[:3, 0], atol=1e-12)


def test_pairing_respects_the_tolerance(tmp_path):
    """A colour image whose depth is 50 ms away is skipped at 20 ms and paired at 60 ms."""
    frames = [small_frame(0), small_frame(1)]
    calls = []

    def late_depth(msgs):
        calls.append(1)
        if len(calls) == 2:
            d = msgs[BagTopics().depth]
            d.header.stamp = rio.to_ros_time(frames[1].stamp_s + 0.05)
        return msgs

    write_custom_bag(tmp_path / "b", frames, mutate=late_depth)
    assert len(read_bag(tmp_path / "b").frames) == 1 and read_bag(tmp_path / "b").skipped_rgb == 1
    assert len(read_bag(tmp_path / "b", tolerance_s=0.06).frames) == 2


def test_topics_and_frame_ids_are_options(tmp_path):
    names = {"rgb": "/cam/rgb", "depth": "/cam/depth", "camera_info": "/cam/info", "joint_states": "/arm/joints",
             "base_frame": "world", "camera_frame": "cam_optical"}
    opts = [a for k, v in names.items() for a in ("--bag-topic", f"{k}={v}")]
    code, _, err = cli("record", "--scenario", "S3", "--seed", "2", "--out", tmp_path / "b", *opts)
    assert code == 0, err
    with pytest.raises(Exception, match="no topic /camera/camera/color/image_raw"):
        read_bag(tmp_path / "b")
    assert len(read_bag(tmp_path / "b", BagTopics(**names)).frames) == 1
    out = tmp_path / "o"
    code, _, err = cli("perceive", "--bag", tmp_path / "b", *opts, "--goal", "0.4", "0.3", "0.2", "--out", out)
    assert code == 0, err
    rep = json.loads((out / "scene_report.json").read_text())
    assert rep["format"] == "robonav-report/1" and rep["obstacle_count"] >= 1


def _img(msgs, key="rgb"):
    t = BagTopics()
    return msgs[{"rgb": t.rgb, "depth": t.depth}[key]]


def _set_encoding(msgs):
    _img(msgs).encoding = "yuv422"
    return msgs


def _shrink_info(msgs):
    msgs[BagTopics().camera_info].width = SMALL.width - 2
    return msgs


def _gripper_only(msgs):
    js = msgs[BagTopics().joint_states]
    js.name, js.position = ["finger_joint"], np.zeros(1)
    return msgs


def _drop_depth(msgs):
    msgs[BagTopics().depth] = None
    return msgs


def _short_data(msgs):
    d = _img(msgs, "depth")
    d.data = d.data[:-10]
    return msgs


def _distorted(msgs):
    msgs[BagTopics().camera_info].d = np.array([0.1, 0, 0, 0, 0])
    return msgs


@pytest.mark.parametrize("make, words", [
    (lambda p: p, ["--bag", "does not exist"]),
    (lambda p: (p.write_text("hello"), p)[1], ["--bag", "not a ROS 2 bag"]),
    (lambda p: (p.mkdir(), p)[1], ["--bag", "not a ROS 2 bag", "metadata.yaml"]),
    (lambda p: ((p.with_suffix(".mcap")).write_bytes(b"\x89MCAP0\r\n garbage"), p.with_suffix(".mcap"))[1],
     ["--bag", "not a readable ROS 2 bag"]),
    (lambda p: write_custom_bag(p, [small_frame()], mutate=_drop_depth),
     ["--bag", "no topic /camera/camera/aligned_depth_to_color/image_raw"]),
    (lambda p: write_custom_bag(p, [small_frame()], mutate=_set_encoding),
     ["--bag", "/camera/camera/color/image_raw", "unsupported encoding 'yuv422'"]),
    (lambda p: write_custom_bag(p, [small_frame()], mutate=_shrink_info), ["--bag", "size mismatch", "30 x 24"]),
    (lambda p: write_custom_bag(p, [small_frame()], mutate=_short_data), ["--bag", "does not match", "data bytes"]),
    (lambda p: write_custom_bag(p, [small_frame()], mutate=_gripper_only), ["--bag", "/joint_states", "joint_1"]),
    (lambda p: write_custom_bag(p, [small_frame()], tf=False), ["--bag", "no topic /tf_static"]),
    (lambda p: write_custom_bag(p, [small_frame()], topics=BagTopics(camera_link_frame="x", camera_frame="elsewhere")),
     ["--bag", "no static transform from base_link to camera_color_optical_frame"]),
    (lambda p: write_custom_bag(p, [small_frame()], mutate=_distorted), ["--bag", "distortion"]),
])
@pytest.mark.parametrize("command", ["perceive", "run"])
def test_bad_bags_exit_2_naming_the_problem(tmp_path, make, words, command):
    bag = make(tmp_path / "bag")
    code, out, err = cli(command, "--bag", bag, "--goal", "0.4", "0.0", "0.3", "--out", tmp_path / "o")
    assert_refused(code, out, err, *words)
    assert not (tmp_path / "o").exists()      # refused before the output directory was made


@pytest.mark.parametrize("args, words", [
    (["perceive", "--bag", "{bag}", "--detector", "oracle"], ["--detector oracle", "segmentation"]),
    (["perceive", "--bag", "{bag}", "--bag-topic", "colour=/x"], ["--bag-topic", "NAME=VALUE"]),
    (["perceive", "--bag", "{bag}", "--bag-topic", "rgb=a b"], ["--bag-topic rgb"]),
    (["perceive", "--bag", "{bag}", "--bag-frame", "7"], ["--bag-frame 7", "1 frame"]),
    (["perceive", "--bag", "{bag}", "--bag-tolerance", "-1"], ["--bag-tolerance"]),
    (["perceive", "--bag", "{bag}", "--goal-index", "0"], ["--goal-index", "--goal X Y Z"]),
    (["perceive", "--scenario", "S1", "--bag-topic", "rgb=/x"], ["--bag-topic needs --bag"]),
    (["run", "--bag", "{bag}"], ["--goal X Y Z"]),
    (["run", "--scenario", "S1", "--trajectory-out", "{bag}"], ["--trajectory-out", "exists"]),
    (["run", "--scenario", "S1", "--trajectory-out", "{tmp}/t", "--trajectory-storage", "zip"], ["--trajectory-storage"]),
    (["record", "--scenario", "S1", "--out", "{bag}"], ["--out", "exists"]),
    (["record", "--scenario", "S1", "--out", "{tmp}/r", "--depth-encoding", "8UC1"], ["--depth-encoding"]),
    (["record", "--scenario", "S1", "--out", "{tmp}/r", "--rgb-encoding", "mono8"], ["--rgb-encoding"]),
    (["record", "--scenario", "S1", "--out", "{tmp}/r", "--storage", "rosbag1"], ["--storage"]),
    (["record", "--scenario", "S1", "--out", "{tmp}/r", "--frames", "0"], ["--frames"]),
    (["record", "--scenario", "S9", "--out", "{tmp}/r"], ["S9"]),
])
def test_bad_bag_options_exit_2(tmp_path, args, words):
    bag = write_bag(tmp_path / "bag", [small_frame()])
    code, out, err = cli(*[a.replace("{bag}", str(bag)).replace("{tmp}", str(tmp_path)) for a in args],
                         *([] if args[0] == "record" else ["--out", tmp_path / "o"]))
    assert_refused(code, out, err, *words)
    assert not (tmp_path / "o").exists() and not (tmp_path / "r").exists() and not (tmp_path / "t").exists()


# ---------------------------------------------------------------- record -> perceive --bag round trip
@pytest.fixture(scope="module")
def live_s4(tmp_path_factory):
    out = tmp_path_factory.mktemp("live")
    code, _, err = cli("perceive", "--scenario", "S4", "--seed", "3", "--out", out)
    assert code == 0, err
    return json.loads((out / "scene_report.json").read_text())


def _matched(live: dict, bag: dict, tol_m: float, size_tol_m: float) -> None:
    lo, bo = live["objects"], bag["objects"]
    assert len(lo) == len(bo) >= 3 and live["obstacle_count"] == bag["obstacle_count"]
    for a in lo:
        d = [np.linalg.norm(np.subtract(a["position"], b["position"])) for b in bo]
        b = bo[int(np.argmin(d))]
        assert min(d) <= tol_m and a["shape"] == b["shape"] and a["zone"] == b["zone"], (a, b)
        for k in ("size", "radius", "height"):
            if a.get(k) is not None:
                assert np.allclose(a[k], b[k], atol=size_tol_m), (k, a, b)
    assert live["safe_to_move"] == bag["safe_to_move"]


@pytest.mark.parametrize("storage, depth_encoding", [("mcap", "16UC1"), ("mcap", "32FC1"), ("sqlite3", "16UC1"),
                                                     ("sqlite3", "32FC1")])
def test_record_then_perceive_bag_gives_the_live_report(tmp_path, live_s4, storage, depth_encoding):
    bag = tmp_path / "s4"
    code, out, err = cli("record", "--scenario", "S4", "--seed", "3", "--out", bag, "--storage", storage,
                         "--depth-encoding", depth_encoding, "--rgb-encoding", "bgr8" if storage == "sqlite3" else "rgb8")
    assert code == 0, err
    assert (bag / "metadata.yaml").is_file() and "recorded 1 frame" in out
    code, _, err = cli("perceive", "--bag", bag, "--scenario", "S4", "--seed", "3", "--out", tmp_path / "p")
    assert code == 0, err
    rep = json.loads((tmp_path / "p" / "scene_report.json").read_text())
    assert rep["noise"] is True and rep["goal"] == live_s4["goal"]
    # the same frame and perception's own seeded generator: only 16UC1's 1 mm depth rounding differs
    _matched(live_s4, rep, tol_m=0.002, size_tol_m=0.002)


def test_recorded_frames_are_the_live_frames_and_stamped_at_30_hz(tmp_path):
    """Frame i of ``record --seed S`` is what ``perceive --seed S+i`` captures live."""
    from robonav.robot import load_robot
    from robonav.sensing.sim_camera import sim_camera
    from robonav.world.scenarios import generate_scenario
    from robonav.world.simulator import SimWorld

    code, _, err = cli("record", "--scenario", "S2", "--seed", "1", "--frames", "2", "--depth-encoding", "32FC1",
                       "--out", tmp_path / "b")
    assert code == 0, err
    rec = read_bag(tmp_path / "b")
    sc = generate_scenario("S2", 1)
    world = SimWorld(sc)
    world.reset(sc.start_q(load_robot()))
    for i, f in enumerate(rec.frames):
        live = sim_camera(world).capture(np.random.default_rng([1 + i, 3]))
        assert np.array_equal(live.rgb, f.rgb) and np.array_equal(live.depth_m, f.depth_m)
        assert np.allclose(live.T_base_cam, f.T_base_cam, atol=1e-9) and np.allclose(live.q, f.q, atol=0)
        assert f.stamp_s == pytest.approx(live.stamp_s + i / 30.0, abs=1e-9)
        assert f.intrinsics == live.intrinsics
