"""Live H.264 video from a vehicle: a PyAV decoder and a latest-frame :class:`Source`."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from looming.errors import require
from looming.sources.base import Frame, Source
from looming.sources.mailbox import LatestFrame

log = logging.getLogger(__name__)


class H264Decoder:
    """Raw H.264 bytes in (any chunking: NAL units may span datagrams), BGR frames out.

    PyAV is asked for ``bgr24`` directly, so frames leave the decoder in looming's BGR order
    (djitellopy hands out RGB; we do not use it, see :mod:`looming.vehicles.tello`).
    """

    def __init__(self, extra: str, purpose: str) -> None:
        av = require("av", "av", extra, purpose)
        self._av = av
        self._codec: Any = av.CodecContext.create("h264", "r")
        self.errors = 0

    def feed(self, data: bytes) -> list[np.ndarray]:
        """Decode what ``data`` completes; ``(H, W, 3) uint8`` BGR images."""
        out: list[np.ndarray] = []
        try:
            packets = self._codec.parse(data)
        except self._av.error.FFmpegError:
            self.errors += 1
            return out
        for packet in packets:
            out.extend(self.decode_packet(packet))
        return out

    def decode_packet(self, packet: Any) -> list[np.ndarray]:
        """Decode one packet (``bytes`` or an ``av.Packet``: a whole access unit)."""
        if isinstance(packet, (bytes, bytearray, memoryview)):
            packet = self._av.Packet(bytes(packet))
        try:
            return [f.to_ndarray(format="bgr24") for f in self._codec.decode(packet)]
        except self._av.error.FFmpegError:  # a broken or incomplete unit: skip, count
            self.errors += 1
            return []


class LiveVideo(Source):
    """Frames pushed by a vehicle's video thread, read with latest-frame semantics.

    ``frames()`` waits for frames as long as the video is open; a stalled stream does not end
    the source (the fail-safe's stale-frame rule handles it); :meth:`close` ends it.
    """

    live = True
    #: ``frames()`` wakes up this often to notice a close, s.
    POLL_S = 0.2

    def __init__(self, name: str) -> None:
        self.name = name
        self.latest = LatestFrame()
        self._index = 0
        self._t0: float | None = None
        self._closed = False
        self.received = 0

    def put(self, image: np.ndarray) -> None:
        """A decoded BGR frame arrived (called from the video thread); its time is its arrival
        time, s since the first frame."""
        now = time.monotonic()
        if self._t0 is None:
            self._t0 = now
        self.latest.put(Frame(image, now - self._t0, self._index))
        self._index += 1
        self.received += 1

    def frames(self) -> Iterator[Frame]:
        while not self._closed:
            frame = self.latest.get(timeout_s=self.POLL_S)
            if frame is not None:
                yield frame

    def close(self) -> None:
        self._closed = True
        self.latest.close()
