"""Foxglove MCAP files as frame sources: a recording of ``looming run --record`` (or any MCAP
whose images are ``foxglove.CompressedImage`` or ``foxglove.RawImage`` in protobuf), read through
the ``mcap`` reader and ``mcap-protobuf-support`` (extra ``foxglove``).

``looming run flight.mcap`` runs the pipeline again on the camera frames of a recorded flight
(``/camera/image`` by default): to try other parameters on what the drone saw. The frames were
stored as JPEG (quality 80 in looming's recordings), so the results are close to the flight's,
not identical. ROS 1 / ROS 2 MCAP files (profile ``ros1`` / ``ros2``) are read by
:class:`looming.sources.bag.BagSource` instead.

Time: ``Frame.t_s`` is seconds since the first image, from the messages' log times.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from looming.errors import SourceError, require
from looming.sources.base import Frame, Source

log = logging.getLogger(__name__)

#: the schemas read as images, and the topic looming records its camera on.
IMAGE_SCHEMAS = ("foxglove.CompressedImage", "foxglove.RawImage")
DEFAULT_TOPIC = "/camera/image"
#: MCAP profiles that mean a ROS bag (read by the bag source).
ROS_PROFILES = ("ros1", "ros2")


def _reader_module() -> Any:
    return require("mcap.reader", "mcap", "foxglove", "Reading Foxglove MCAP files")


def mcap_profile(path: str | Path) -> str | None:
    """The profile in an MCAP file's header (``ros2``, ``ros1``, ``""``), or ``None`` when the
    ``mcap`` package is not installed."""
    try:
        from mcap.reader import make_reader
    except ImportError:
        return None
    try:
        with open(path, "rb") as f:
            return str(make_reader(f).get_header().profile)
    except Exception as exc:  # the reader raises several types for a file that is not MCAP
        raise SourceError(f"cannot read {path} as MCAP: {exc}") from None


def _image(schema_name: str, msg: Any) -> np.ndarray | None:
    if schema_name == "foxglove.CompressedImage":
        data = np.frombuffer(bytes(msg.data), np.uint8)
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
        if image is not None and image.ndim == 3 and image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        return image
    from looming.sources.ros_image import decode_image

    return decode_image(str(msg.encoding), int(msg.height), int(msg.width), int(msg.step),
                        bytes(msg.data), False)


class McapImageSource(Source):
    """The images of one topic of a Foxglove MCAP file.

    Args:
        path: the ``.mcap`` file.
        topic: the image topic; ``None``: ``/camera/image`` if present, else the only image topic.

    Raises:
        SourceError: a missing or unreadable file, an unknown topic, no image topic.
    """

    def __init__(self, path: str | Path, topic: str | None = None) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise SourceError(f"MCAP file not found: {self.path}")
        reader_mod = _reader_module()
        try:
            with self.path.open("rb") as f:
                summary = reader_mod.make_reader(f).get_summary()
        except Exception as exc:
            raise SourceError(f"cannot read {self.path} as MCAP: {exc}") from None
        if summary is None:
            raise SourceError(f"{self.path} has no summary section (was it closed?): "
                              "it cannot be read as a source")
        schemas = {sid: s.name for sid, s in summary.schemas.items()}
        topics = {c.topic: schemas.get(c.schema_id, "") for c in summary.channels.values()}
        images = sorted(t for t, s in topics.items() if s in IMAGE_SCHEMAS)
        if topic is None:
            if DEFAULT_TOPIC in images:
                topic = DEFAULT_TOPIC
            elif len(images) == 1:
                topic = images[0]
            elif not images:
                raise SourceError(f"{self.path} holds no foxglove.CompressedImage or RawImage "
                                  f"topic (topics: {', '.join(sorted(topics)) or 'none'})")
            else:
                raise SourceError(f"{self.path} has {len(images)} image topics "
                                  f"({', '.join(images)}): choose one with --topic")
        elif topic not in topics:
            raise SourceError(f"{self.path} has no topic {topic} "
                              f"(image topics: {', '.join(images) or 'none'})")
        elif topic not in images:
            raise SourceError(f"topic {topic} in {self.path} carries {topics[topic]}, not "
                              f"images (image topics: {', '.join(images) or 'none'})")
        self.topic = topic
        self.schema_name = topics[topic]
        self.name = f"{self.path.name}:{topic}"
        ids = [cid for cid, c in summary.channels.items() if c.topic == topic]
        stats = summary.statistics
        if stats is not None:
            self.length = sum(stats.channel_message_counts.get(cid, 0) for cid in ids) or None
            if self.length and self.length > 1 and stats.message_end_time > stats.message_start_time:
                # the file's time span covers every channel: an estimate of the frame rate
                span_s = (stats.message_end_time - stats.message_start_time) / 1e9
                self.fps = (self.length - 1) / span_s

    def frames(self) -> Iterator[Frame]:
        reader_mod = _reader_module()
        decoder = require("mcap_protobuf.decoder", "mcap-protobuf-support", "foxglove",
                          "Reading Foxglove MCAP files")
        with self.path.open("rb") as f:
            reader = reader_mod.make_reader(f, decoder_factories=[decoder.DecoderFactory()])
            t0_ns: int | None = None
            stream = reader.iter_decoded_messages(topics=[self.topic], log_time_order=True)
            for index, (_schema, _channel, message, msg) in enumerate(stream):
                try:
                    image = _image(self.schema_name, msg)
                except Exception as exc:  # a corrupt message: skip it, keep the stream
                    log.warning("frame %d of %s cannot be decoded: %s", index, self.name, exc)
                    image = None
                if t0_ns is None:
                    t0_ns = int(message.log_time)
                yield Frame(image, (int(message.log_time) - t0_ns) / 1e9, index)
