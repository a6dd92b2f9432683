"""Live streams with latest-frame semantics.

:class:`LiveSource` wraps any source in a capture thread that keeps only the newest frame
(:class:`~looming.sources.mailbox.LatestFrame`), so a slow consumer skips frames instead of building
a backlog: the frame it gets is never older than one capture period plus its own processing time.
:class:`PacedSource` releases frames at a fixed rate, like a camera (for benchmarks and tests).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Iterable, Iterator

from looming.sources.base import Frame, Source
from looming.sources.mailbox import LatestFrame

log = logging.getLogger(__name__)


class PacedSource(Source):
    """Frames of ``frames`` released at ``rate_hz``, on the wall clock (the k-th frame at
    ``start + k / rate_hz``; a late consumer does not slow the clock down, it gets frames late).

    Args:
        frames: the frames to release, in order.
        rate_hz: release rate, Hz.
        n_frames: their number, if known (``length``).
    """

    live = True

    def __init__(self, frames: Iterable[Frame], rate_hz: float = 30.0,
                 n_frames: int | None = None) -> None:
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self._frames = frames
        self.rate_hz = float(rate_hz)
        self.fps = self.rate_hz
        self.length = n_frames
        self.name = f"paced@{rate_hz:g}Hz"

    def frames(self) -> Iterator[Frame]:
        period = 1.0 / self.rate_hz
        start = time.monotonic()
        for k, frame in enumerate(self._frames):
            delay = start + k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            yield frame


class LiveSource(Source):
    """Any source behind a capture thread with a one-frame mailbox.

    Each frame is stamped with its arrival time (``time.monotonic()``, s) as ``t_s`` when
    ``stamp_arrival`` is set (the default, as for cameras), so ``time.monotonic() - frame.t_s``
    is the frame's age. ``released`` counts the frames the inner source produced, ``dropped``
    those replaced in the mailbox before anyone took them.

    Args:
        source: the inner source (a camera, a paced file, a simulator).
        timeout_s: :meth:`frames` ends when no frame arrives for this long.
        stamp_arrival: replace the inner ``t_s`` by the arrival time.
    """

    live = True

    def __init__(self, source: Source, timeout_s: float = 5.0, stamp_arrival: bool = True) -> None:
        self.source = source
        self.fps = source.fps
        self.length = source.length
        self.name = f"live:{source.name}"
        self.timeout_s = timeout_s
        self.stamp_arrival = stamp_arrival
        self.latest = LatestFrame()
        self.released = 0
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"capture-{source.name}",
                                        daemon=True)
        self._started = False

    @property
    def dropped(self) -> int:
        return self.latest.dropped

    def start(self) -> None:
        """Start the capture thread (done by :meth:`frames` if needed)."""
        if not self._started:
            self._started = True
            self._thread.start()

    def _run(self) -> None:
        try:
            for frame in self.source.frames():
                if self._stop.is_set():
                    break
                if self.stamp_arrival:
                    frame = dataclasses.replace(frame, t_s=time.monotonic())
                self.latest.put(frame)
                self.released += 1
        except Exception as exc:  # the consumer sees the end of the stream; the error is kept
            log.error("capture thread of %s failed: %s", self.source.name, exc)
            self.error = exc
        finally:
            self.latest.close()

    def frames(self) -> Iterator[Frame]:
        self.start()
        while True:
            frame = self.latest.get(timeout_s=self.timeout_s)
            if frame is None:
                if not self._thread.is_alive() or self._stop.is_set():
                    return
                log.warning("%s: no frame for %.1f s", self.name, self.timeout_s)
                return
            yield frame

    def close(self) -> None:
        self._stop.set()
        if self._started and self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.source.close()
