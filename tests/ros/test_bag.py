"""Bags as frame sources: written with rosbags in fixtures, read back through the library."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from looming._cli.main import main
from looming.errors import SourceError
from looming.sources.base import Frame

pytest.importorskip("rosbags", reason="rosbags is not installed: pip install 'looming[bag]'")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from looming.sources.bag import BagSource, image_topics, write_bag  # noqa: E402
from looming.sources.files import open_source  # noqa: E402

from .rosutil import MODE, decisions  # noqa: E402

T0_S = 1_700_000_000.25  # an epoch stamp, as a real recording has


def synthetic_frames(n: int = 6, grey: bool = False) -> list[Frame]:
    rng = np.random.default_rng(7)
    shape = (48, 64) if grey else (48, 64, 3)
    return [Frame(rng.integers(0, 256, shape, dtype=np.uint8), i / 15.0, i) for i in range(n)]


def bag_path(tmp_path, storage: str):
    return tmp_path / ("flight.bag" if storage == "ros1" else f"flight_{storage}")


@pytest.mark.parametrize("storage", ["ros1", "sqlite3", "mcap"])
@pytest.mark.parametrize("grey", [False, True], ids=["bgr8", "mono8"])
def test_bag_round_trip(tmp_path, storage, grey):
    frames = synthetic_frames(grey=grey)
    path = bag_path(tmp_path, storage)
    assert write_bag(path, frames, "/camera/image_raw", storage=storage, t0_s=T0_S) == 6
    src = open_source(str(path), topic="/camera/image_raw")
    assert isinstance(src, BagSource)
    got = list(src.frames())
    assert len(got) == src.length == 6
    assert src.fps == pytest.approx(15.0)
    for a, b in zip(frames, got, strict=True):
        assert b.image.shape == a.image.shape and b.image.dtype == np.uint8
        np.testing.assert_array_equal(a.image, b.image)
        assert b.t_s == pytest.approx(a.t_s, abs=1e-9)  # seconds since the first image
    assert src.t0_s == pytest.approx(T0_S, abs=1e-6)


@pytest.mark.parametrize("storage,suffix", [("mcap", ".mcap"), ("sqlite3", ".db3")])
def test_bare_ros2_storage_file(tmp_path, storage, suffix):
    path = bag_path(tmp_path, storage)
    write_bag(path, synthetic_frames(), storage=storage)
    (bare,) = path.glob(f"*{suffix}")
    src = open_source(str(bare))  # the only image topic is picked
    assert src.topic == "/camera/image_raw"
    assert len(list(src.frames())) == 6


def _write_raw(path, storage, messages, topic="/cam", msgtype="sensor_msgs/msg/Image"):
    """Write hand-made messages (``kwargs`` of the message, record time ns) with rosbags."""
    ros1 = storage == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    cls = store.types[msgtype]
    header_cls, time_cls = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    writer = Writer1(path) if ros1 else Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        for i, (fields, stamp_ns, record_ns) in enumerate(messages):
            stamp = time_cls(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
            header = header_cls(seq=i, stamp=stamp, frame_id="c") if ros1 else header_cls(
                stamp=stamp, frame_id="c")
            msg = cls(header=header, **fields)
            raw = store.serialize_ros1(msg, msgtype) if ros1 else store.serialize_cdr(msg, msgtype)
            writer.write(conn, record_ns, raw)


def _raw_fields(image: np.ndarray, encoding: str, pad: int = 0, bigendian: bool = False) -> dict:
    h, w = image.shape[:2]
    row = image.reshape(h, -1).view(np.uint8) if image.dtype != np.uint8 else image.reshape(h, -1)
    data = np.zeros((h, row.shape[1] + pad), np.uint8)
    data[:, : row.shape[1]] = row
    return {"height": h, "width": w, "encoding": encoding, "is_bigendian": int(bigendian),
            "step": data.shape[1], "data": data.reshape(-1)}


BGR = np.random.default_rng(3).integers(0, 256, (10, 12, 3), dtype=np.uint8)


@pytest.mark.parametrize("encoding,pixels,expected", [
    ("rgb8", BGR[:, :, ::-1].copy(), BGR),
    ("bgra8", np.dstack([BGR, np.full((10, 12), 255, np.uint8)]), BGR),
    ("rgba8", np.dstack([BGR[:, :, ::-1], np.full((10, 12), 9, np.uint8)]), BGR),
    ("mono16", (np.arange(120, dtype=np.uint16).reshape(10, 12) * 500),
     ((np.arange(120, dtype=np.uint16).reshape(10, 12) * 500) >> 8).astype(np.uint8)),
], ids=["rgb8", "bgra8", "rgba8", "mono16"])
@pytest.mark.parametrize("storage", ["ros1", "mcap"])
def test_encodings_become_bgr_or_grey(tmp_path, storage, encoding, pixels, expected):
    path = bag_path(tmp_path, storage)
    _write_raw(path, storage, [(_raw_fields(pixels, encoding, pad=4), 5 * 10**9, 6 * 10**9)])
    (frame,) = BagSource(path).frames()
    np.testing.assert_array_equal(frame.image, expected)


def test_big_endian_mono16(tmp_path):
    pixels = (np.arange(120).reshape(10, 12) * 400).astype(">u2")  # big-endian bytes
    path = bag_path(tmp_path, "ros1")
    _write_raw(path, "ros1", [(_raw_fields(pixels, "mono16", bigendian=True), 10**9, 10**9)])
    (frame,) = BagSource(path).frames()
    np.testing.assert_array_equal(frame.image, (pixels.astype(np.uint16) >> 8).astype(np.uint8))


@pytest.mark.parametrize("storage", ["ros1", "mcap"])
def test_compressed_images(tmp_path, storage):
    smooth = cv2.resize(BGR, (96, 80), interpolation=cv2.INTER_CUBIC)  # JPEG keeps smooth images
    png = cv2.imencode(".png", BGR)[1].reshape(-1)
    jpg = cv2.imencode(".jpg", smooth, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].reshape(-1)
    path = bag_path(tmp_path, storage)
    _write_raw(path, storage, [({"format": "png", "data": png}, 10**9, 10**9),
                               ({"format": "jpeg", "data": jpg}, 10**9 + 10**8, 2 * 10**9)],
               topic="/cam/compressed", msgtype="sensor_msgs/msg/CompressedImage")
    src = BagSource(path, topic="/cam/compressed")
    a, b = src.frames()
    np.testing.assert_array_equal(a.image, BGR)
    assert b.image.shape == smooth.shape
    assert np.abs(b.image.astype(int) - smooth.astype(int)).mean() < 4
    assert b.t_s == pytest.approx(0.1)  # from the header stamps, not the record times


def test_zero_stamp_falls_back_to_record_time(tmp_path):
    path = bag_path(tmp_path, "ros1")
    grey = BGR[:, :, 0].copy()
    _write_raw(path, "ros1", [(_raw_fields(grey, "mono8"), 0, 3 * 10**9),
                              (_raw_fields(grey, "mono8"), 0, 3 * 10**9 + 250_000_000)])
    a, b = BagSource(path).frames()
    assert (a.t_s, b.t_s) == (0.0, pytest.approx(0.25))


def test_topic_choice_and_its_errors(tmp_path):
    path = tmp_path / "two.bag"
    store = get_typestore(Stores.ROS1_NOETIC)
    frames = synthetic_frames(2)
    with Writer1(path) as w:
        img = store.types["sensor_msgs/msg/Image"]
        hdr = store.types["std_msgs/msg/Header"]
        tm = store.types["builtin_interfaces/msg/Time"]
        conns = [w.add_connection(t, "sensor_msgs/msg/Image", typestore=store)
                 for t in ("/front/image_raw", "/down/image_raw")]
        sconn = w.add_connection("/status", "std_msgs/msg/String", typestore=store)
        for i, f in enumerate(frames):
            fields = _raw_fields(f.image, "bgr8")
            msg = img(header=hdr(seq=i, stamp=tm(sec=1, nanosec=i), frame_id="c"), **fields)
            for c in conns:
                w.write(c, 10**9 + i, store.serialize_ros1(msg, "sensor_msgs/msg/Image"))
        w.write(sconn, 10**9, store.serialize_ros1(store.types["std_msgs/msg/String"](data="x"),
                                                   "std_msgs/msg/String"))
    assert image_topics(path) == {"/front/image_raw": "sensor_msgs/msg/Image",
                                  "/down/image_raw": "sensor_msgs/msg/Image"}
    with pytest.raises(SourceError, match=r"2 image topics \(/down/image_raw, /front/image_raw\)"
                                          r": choose one with --topic"):
        BagSource(path)
    with pytest.raises(SourceError, match="no topic /nope"):
        BagSource(path, topic="/nope")
    with pytest.raises(SourceError, match="carries std_msgs/msg/String, not images"):
        BagSource(path, topic="/status")
    assert len(list(BagSource(path, topic="/down/image_raw").frames())) == 2


def test_missing_and_corrupt_bags(tmp_path):
    with pytest.raises(SourceError, match="bag not found"):
        open_source(str(tmp_path / "nothing.bag"))
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(SourceError, match="junk.bag is not a ROS 1 bag"):
        open_source(str(junk))


@pytest.mark.data
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bottle_bag_gives_the_decisions_of_the_video(tmp_path, bottle_frames, bottle_decisions,
                                                     storage):
    path = bag_path(tmp_path, storage)
    write_bag(path, bottle_frames, "/camera/image_raw", storage=storage, t0_s=T0_S)
    with open_source(str(path), topic="/camera/image_raw") as src:
        frames = list(src.frames())
    got = decisions(frames)
    assert [g["command"] for g in got] == [d["command"] for d in bottle_decisions]
    assert [g["velocity"] for g in got] == [d["velocity"] for d in bottle_decisions]
    assert {"left", "right", "stop"} & {g["command"] for g in got[-40:]}, (
        f"mode {MODE} does not steer away from the bottle")


def _records(out) -> list[dict]:
    return [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]


@pytest.mark.data
def test_looming_run_on_a_bag_decides_as_on_the_video(tmp_path, bottle_clip, bottle_frames,
                                                      capsys):
    bag = tmp_path / "flight.bag"
    write_bag(bag, bottle_frames, "/camera/image_raw", storage="ros1", t0_s=T0_S)
    common = ["--no-video", "--no-progress", "--mode", MODE]
    assert main(["run", str(bottle_clip), "--out", str(tmp_path / "video"), *common]) == 0
    assert main(["run", str(bag), "--topic", "/camera/image_raw", "--out", str(tmp_path / "bag"),
                 *common]) == 0
    video, from_bag = _records(tmp_path / "video"), _records(tmp_path / "bag")
    assert len(from_bag) == len(video) == 142
    for key in ("command", "velocity", "threat"):
        assert [r[key] for r in from_bag] == [r[key] for r in video], key
    assert [r["t_s"] for r in from_bag] == pytest.approx([r["t_s"] for r in video], abs=1e-6)
    capsys.readouterr()
    assert main(["run", str(bag), "--topic", "/front/image_raw", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "has no topic /front/image_raw (image topics: /camera/image_raw)" in err


@pytest.mark.parametrize("storage", ["ros1", "sqlite3", "mcap"])
def test_looming_run_reads_every_bag_kind(tmp_path, storage, capsys):
    path = bag_path(tmp_path, storage)
    write_bag(path, synthetic_frames(8), "/camera/image_raw", storage=storage, t0_s=T0_S)
    out = tmp_path / "out"
    assert main(["run", str(path), "--topic", "/camera/image_raw", "--out", str(out),
                 "--no-video", "--no-progress"]) == 0
    recs = _records(out)
    assert [r["frame"] for r in recs] == list(range(8))
    assert [r["t_s"] for r in recs] == pytest.approx([i / 15.0 for i in range(8)], abs=1e-6)


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2)))


@pytest.mark.parametrize("storage", ["ros1", "sqlite3", "mcap"])
def test_a_bags_imu_gives_each_frame_its_attitude(tmp_path, storage):
    """The IMU at 100 Hz turning left at 0.5 rad/s (ENU, REP 103), stamped like the frames:
    each frame carries the orientation at its stamp; more than 0.1 s past the IMU's last
    message, none."""
    frames = synthetic_frames(8)  # 15 fps: 0 .. 0.467 s
    imu = [(k / 100.0, _yaw_quaternion(0.5 * k / 100.0)) for k in range(0, 31)]  # to 0.3 s
    path = bag_path(tmp_path, storage)
    write_bag(path, frames, storage=storage, t0_s=T0_S, imu=imu, imu_topic="/mavros/imu/data")
    got = list(open_source(str(path), imu_topic="/mavros/imu/data").frames())
    assert [f.attitude is not None for f in got] == [True] * 6 + [False] * 2  # 0.4 s: none
    for f in got[:5]:
        assert f.attitude.yaw_rad == pytest.approx(0.5 * f.t_s, abs=1e-6)
        assert (f.attitude.pitch_rad, f.attitude.roll_rad) == pytest.approx((0.0, 0.0))
    assert got[5].attitude.yaw_rad == pytest.approx(0.15)  # 0.33 s: the last message's, 0.3 s
    assert all(f.attitude is None for f in BagSource(path).frames())  # not asked for


def test_an_imu_topic_that_is_not_one_is_one_sentence(tmp_path, capsys):
    path = bag_path(tmp_path, "ros1")
    write_bag(path, synthetic_frames(2), t0_s=T0_S, imu=[(0.0, (0.0, 0.0, 0.0, 1.0))])
    with pytest.raises(SourceError, match=r"IMU topic /nope of .* is not in it \(IMU topics: "
                                          r"/imu\)"):
        BagSource(path, imu_topic="/nope")
    with pytest.raises(SourceError, match="carries sensor_msgs/msg/Image, not sensor_msgs/Imu"):
        BagSource(path, imu_topic="/camera/image_raw")
    assert main(["run", "synthetic", "--imu-topic", "/imu", "--out", str(tmp_path / "x")]) == 2
    assert "--imu-topic names a topic of a ROS bag; synthetic is not one" in capsys.readouterr().err


def test_looming_run_takes_the_rotation_from_a_bags_imu(tmp_path, bottle_frames,
                                                       attitudes_given):
    """``looming run BAG --imu-topic``: the pipeline gets each frame's attitude."""
    bag = tmp_path / "flight.bag"
    frames = bottle_frames[:20]
    imu = [(k / 100.0, _yaw_quaternion(0.1)) for k in range(0, 200)]
    write_bag(bag, frames, storage="ros1", t0_s=T0_S, imu=imu)
    assert main(["run", str(bag), "--imu-topic", "/imu", "--out", str(tmp_path / "out"),
                 "--no-video", "--no-progress"]) == 0
    assert len(attitudes_given) == 20
    assert all(a is not None and a.yaw_rad == pytest.approx(0.1) for a in attitudes_given)
