"""ROS bags as frame sources, through the pure-Python ``rosbags`` package (extra ``bag``).

Reads ROS 1 ``.bag`` files, ROS 2 bag folders (``metadata.yaml`` with sqlite3 or mcap storage), and
bare ``.mcap`` / ``.db3`` files. Image topics are ``sensor_msgs/Image`` (``mono8``, ``bgr8``,
``rgb8``, ``bgra8``, ``rgba8``, ``mono16``, 8-bit Bayer; see :mod:`looming.sources.ros_image`) and
``sensor_msgs/CompressedImage`` (decoded with ``cv2.imdecode``). Frames are BGR or grey ``uint8``.

Time: ``Frame.t_s`` is seconds since the first image of the topic, from the messages' header
stamps (exact integer nanoseconds are subtracted before the conversion to float); a message with
a zero stamp falls back to the bag's record time. :attr:`BagSource.t0_s` holds the absolute stamp
of the first image.

Attitude: with ``imu_topic`` (a ``sensor_msgs/Imu`` topic of the same bag) each frame carries
the IMU's orientation at its stamp (``Frame.attitude``: interpolated between the messages
around it, in FLU, REP 103; none without a message within
:data:`~looming.sources.attitude.MAX_GAP_S`, or for messages that say they have no orientation).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from looming.errors import SourceError, cause, require
from looming.sources.attitude import AttitudeHistory, flu_from_quaternion
from looming.sources.base import Frame, Source
from looming.sources.ros_image import decode_compressed, decode_image

log = logging.getLogger(__name__)

IMAGE_TYPES = {
    "sensor_msgs/msg/Image": "raw",
    "sensor_msgs/Image": "raw",
    "sensor_msgs/msg/CompressedImage": "compressed",
    "sensor_msgs/CompressedImage": "compressed",
}
IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")


#: how each kind of bag file starts
_MAGIC = {".bag": (b"#ROSBAG V2.0\n", "a ROS 1 bag"), ".mcap": (b"\x89MCAP0\r\n", "an MCAP file"),
          ".db3": (b"SQLite format 3\x00", "a ROS 2 SQLite bag")}


def _check_file(path: Path) -> None:
    """One sentence naming the cause when ``path`` is not the bag its suffix says."""
    if path.is_dir():
        return
    magic, what = _MAGIC.get(path.suffix.lower(), (b"", ""))
    try:
        with path.open("rb") as f:
            head = f.read(max(len(magic), 1))
    except OSError as exc:
        raise SourceError(f"cannot read {path}: {cause(exc)}") from None
    if not head:
        raise SourceError(f"{path} is empty (0 bytes)")
    if magic and not head.startswith(magic):
        raise SourceError(f"{path} is not {what} (it does not start like one): a damaged file, "
                          "or another format with that suffix")


def _open_reader(path: Path) -> Any:
    _check_file(path)
    highlevel = require("rosbags.highlevel", "rosbags", "bag", "Reading ROS bags")
    typesys = require("rosbags.typesys", "rosbags", "bag", "Reading ROS bags")
    # Bags without embedded definitions (some ROS 2 bags) are read with the standard types.
    store = typesys.Stores.ROS1_NOETIC if path.suffix == ".bag" else typesys.Stores.ROS2_HUMBLE
    reader = highlevel.AnyReader([path], default_typestore=typesys.get_typestore(store))
    try:
        reader.open()
    except Exception as exc:  # rosbags raises several types for unreadable files
        detail = ("it is damaged or truncated" if isinstance(exc, (UnicodeError, EOFError,
                                                                    ValueError, KeyError))
                  else str(exc) or type(exc).__name__)
        raise SourceError(f"cannot read {path} as a ROS bag: {detail}") from None
    return reader


def image_topics(path: str | Path) -> dict[str, str]:
    """``{topic: message type}`` of the image topics in a bag."""
    reader = _open_reader(Path(path))
    try:
        return {c.topic: c.msgtype for c in reader.connections if c.msgtype in IMAGE_TYPES}
    finally:
        reader.close()


class BagSource(Source):
    """The images of one topic of a ROS 1 / ROS 2 bag or MCAP file.

    Args:
        path: a ``.bag`` file, a ROS 2 bag folder, or a ``.mcap`` / ``.db3`` file.
        topic: the image topic; ``None`` picks the only image topic (an error lists them when
            there are several).
        imu_topic: a ``sensor_msgs/Imu`` topic whose orientation each frame carries as its
            attitude; ``None``: none.

    Raises:
        SourceError: missing or unreadable file, unknown topic, a topic that holds no images,
            an IMU topic that is not one.
    """

    def __init__(self, path: str | Path, topic: str | None = None,
                 imu_topic: str | None = None) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise SourceError(f"bag not found: {self.path}")
        self.name = self.path.name
        reader = _open_reader(self.path)
        try:
            topics = {c.topic: c.msgtype for c in reader.connections}
            images = sorted(t for t, m in topics.items() if m in IMAGE_TYPES)
            if topic is None:
                if not images:
                    raise SourceError(
                        f"{self.path} holds no sensor_msgs/Image or CompressedImage topic "
                        f"(topics: {', '.join(sorted(topics)) or 'none'})"
                    )
                if len(images) > 1:
                    raise SourceError(
                        f"{self.path} has {len(images)} image topics ({', '.join(images)}): "
                        "choose one with --topic"
                    )
                topic = images[0]
            elif topic not in topics:
                raise SourceError(
                    f"{self.path} has no topic {topic} (image topics: {', '.join(images) or 'none'})"
                )
            elif topic not in images:
                raise SourceError(
                    f"topic {topic} in {self.path} carries {topics[topic]}, not images "
                    f"(image topics: {', '.join(images) or 'none'})"
                )
            if imu_topic is not None and topics.get(imu_topic) not in IMU_TYPES:
                imus = sorted(t for t, m in topics.items() if m in IMU_TYPES)
                what = (f"carries {topics[imu_topic]}, not sensor_msgs/Imu" if imu_topic in topics
                        else "is not in it")
                raise SourceError(f"IMU topic {imu_topic} of {self.path} {what} (IMU topics: "
                                  f"{', '.join(imus) or 'none'})")
            self.topic = topic
            self.imu_topic = imu_topic
            self.msgtype = topics[topic]
            conns = [c for c in reader.connections if c.topic == topic]
            self.length = sum(c.msgcount for c in conns) or None
            stamps = [t for _, t, _ in reader.messages(connections=conns)] if self.length else []
        finally:
            reader.close()
        self.name = f"{self.path.name}:{topic}"
        if len(stamps) >= 2 and stamps[-1] > stamps[0]:
            self.fps = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
        self.t0_s: float | None = None

    def _attitudes(self, reader: Any) -> AttitudeHistory | None:
        """The IMU topic's orientations on the bag's clock (absolute stamps, s)."""
        if self.imu_topic is None:
            return None
        history = AttitudeHistory(samples=None)
        conns = [c for c in reader.connections if c.topic == self.imu_topic]
        dropped = 0
        for conn, record_ns, raw in _messages(reader, conns, self.path):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                if msg.orientation_covariance[0] == -1.0:
                    continue  # "no orientation"
                stamp_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                o = msg.orientation
                yaw, pitch, roll = flu_from_quaternion(o.x, o.y, o.z, o.w)
            except Exception:  # a corrupt message or an all-zero orientation: no sample
                dropped += 1
                continue
            history.add((stamp_ns or int(record_ns)) * 1e-9, yaw, pitch, roll)
        if dropped:
            log.warning("%d messages of %s in %s have no usable orientation", dropped,
                        self.imu_topic, self.path.name)
        if not len(history):
            log.warning("%s in %s has no orientation: the frames carry no attitude",
                        self.imu_topic, self.path.name)
        return history

    def frames(self) -> Iterator[Frame]:
        reader = _open_reader(self.path)
        try:
            attitudes = self._attitudes(reader)
            conns = [c for c in reader.connections if c.topic == self.topic]
            kind = IMAGE_TYPES[self.msgtype]
            t0_ns: int | None = None
            for index, (conn, record_ns, raw) in enumerate(_messages(reader, conns, self.path)):
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                    stamp = msg.header.stamp
                    stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
                    if stamp_ns == 0:
                        stamp_ns = int(record_ns)
                    if kind == "raw":
                        image = decode_image(msg.encoding, int(msg.height), int(msg.width),
                                             int(msg.step), msg.data, bool(msg.is_bigendian))
                    else:
                        image = decode_compressed(msg.data)
                except SourceError as exc:
                    log.warning("frame %d of %s: %s", index, self.name, exc)
                    image, stamp_ns = None, int(record_ns)
                except Exception as exc:  # a corrupt message: skip it, keep the stream
                    log.warning("frame %d of %s cannot be decoded: %s", index, self.name, exc)
                    image, stamp_ns = None, int(record_ns)
                if t0_ns is None:
                    t0_ns = stamp_ns
                    self.t0_s = t0_ns * 1e-9
                attitude = attitudes.at(stamp_ns * 1e-9) if attitudes is not None else None
                yield Frame(image, (stamp_ns - t0_ns) / 1e9, index, attitude)
        finally:
            reader.close()


def _messages(reader: Any, conns: list[Any], path: Path) -> Iterator[Any]:
    """The reader's messages; a bag damaged part of the way ends with a :class:`SourceError`
    after the frames before the damage."""
    it = iter(reader.messages(connections=conns))
    n = 0
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except Exception as exc:
            raise SourceError(f"{path} is damaged after message {n} of the topic "
                              f"({type(exc).__name__}: {exc})") from None
        n += 1
        yield item


STORAGES = ("ros1", "sqlite3", "mcap")


def write_bag(path: str | Path, frames: Iterator[Frame] | list[Frame], topic: str = "/camera/image_raw",
              storage: str = "ros1", compressed: bool = False, t0_s: float = 0.0,
              frame_id: str = "camera",
              imu: list[tuple[float, tuple[float, float, float, float]]] | None = None,
              imu_topic: str = "/imu") -> int:
    """Write frames as an image topic of a new bag; returns the number of messages written.

    Args:
        path: the new bag: a ``.bag`` file for ``ros1``, a folder for ``sqlite3`` / ``mcap``.
        frames: BGR or grey ``uint8`` frames (``image=None`` frames are skipped).
        topic: the topic name.
        storage: ``ros1``, ``sqlite3`` (ROS 2) or ``mcap`` (ROS 2).
        compressed: write ``sensor_msgs/CompressedImage`` (JPEG, quality 95) instead of raw
            ``sensor_msgs/Image`` (``bgr8`` / ``mono8``).
        t0_s: stamp of a frame at ``t_s = 0``; header stamp and record time are ``t0_s + t_s``.
        frame_id: the header's frame id.
        imu: ``(t_s, (x, y, z, w))`` orientations (REP 103) written as ``sensor_msgs/Imu`` on
            ``imu_topic``, stamped ``t0_s + t_s`` like the frames (their covariances zero).
        imu_topic: the IMU's topic.

    Raises:
        SourceError: an unknown storage, or a path that exists already.
    """
    import cv2
    import numpy as np

    from looming.sources.ros_image import encode_image

    if storage not in STORAGES:
        raise SourceError(f"unknown bag storage '{storage}': choose one of {', '.join(STORAGES)}")
    path = Path(path)
    if path.exists():
        raise SourceError(f"{path} exists already; bags are never overwritten")
    typesys = require("rosbags.typesys", "rosbags", "bag", "Writing ROS bags")
    ros1 = storage == "ros1"
    store = typesys.get_typestore(typesys.Stores.ROS1_NOETIC if ros1 else typesys.Stores.ROS2_HUMBLE)
    msgtype = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    image_cls = store.types[msgtype]
    header_cls = store.types["std_msgs/msg/Header"]
    time_cls = store.types["builtin_interfaces/msg/Time"]
    t0_ns = int(round(t0_s * 1e9))
    if ros1:
        rosbag1 = require("rosbags.rosbag1", "rosbags", "bag", "Writing ROS bags")
        writer = rosbag1.Writer(path)
    else:
        rosbag2 = require("rosbags.rosbag2", "rosbags", "bag", "Writing ROS bags")
        plugin = rosbag2.StoragePlugin.MCAP if storage == "mcap" else rosbag2.StoragePlugin.SQLITE3
        writer = rosbag2.Writer(path, version=9, storage_plugin=plugin)
    count = 0
    with writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        if imu:
            imu_type = "sensor_msgs/msg/Imu"
            imu_conn = writer.add_connection(imu_topic, imu_type, typestore=store)
            imu_cls, quat_cls = store.types[imu_type], store.types["geometry_msgs/msg/Quaternion"]
            vec_cls = store.types["geometry_msgs/msg/Vector3"]
            for seq, (t_s, (x, y, z, w)) in enumerate(imu):
                stamp_ns = t0_ns + int(round(t_s * 1e9))
                stamp = time_cls(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
                header = (header_cls(seq=seq, stamp=stamp, frame_id="imu") if ros1
                          else header_cls(stamp=stamp, frame_id="imu"))
                zeros = np.zeros(9, np.float64)
                msg = imu_cls(header=header, orientation=quat_cls(x=x, y=y, z=z, w=w),
                              orientation_covariance=zeros,
                              angular_velocity=vec_cls(x=0.0, y=0.0, z=0.0),
                              angular_velocity_covariance=zeros,
                              linear_acceleration=vec_cls(x=0.0, y=0.0, z=0.0),
                              linear_acceleration_covariance=zeros)
                raw = (store.serialize_ros1(msg, imu_type) if ros1
                       else store.serialize_cdr(msg, imu_type))
                writer.write(imu_conn, stamp_ns, raw)
        for seq, frame in enumerate(frames):
            if frame.image is None:
                continue
            stamp_ns = t0_ns + int(round(frame.t_s * 1e9))
            stamp = time_cls(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
            header = (header_cls(seq=seq, stamp=stamp, frame_id=frame_id) if ros1
                      else header_cls(stamp=stamp, frame_id=frame_id))
            if compressed:
                ok, jpeg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, 95])
                if not ok:
                    raise SourceError(f"frame {frame.index} cannot be encoded as JPEG")
                msg = image_cls(header=header, format="jpeg", data=jpeg.reshape(-1))
            else:
                enc, h, w, step, data = encode_image(frame.image)
                msg = image_cls(header=header, height=h, width=w, encoding=enc, is_bigendian=0,
                                step=step, data=np.frombuffer(data, np.uint8))
            raw = store.serialize_ros1(msg, msgtype) if ros1 else store.serialize_cdr(msg, msgtype)
            writer.write(conn, stamp_ns, raw)
            count += 1
    return count
