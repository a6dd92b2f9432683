"""The latest-frame mailbox between a thread that reads a source and the one that uses the
frames: a slow consumer skips frames instead of building a queue (live flight never acts on an old
frame)."""

from __future__ import annotations

import threading

from looming.sources.base import Frame


class LatestFrame:
    """A one-slot mailbox: ``put`` replaces, ``get`` waits for a frame newer than the last one
    taken. Counts the frames that were replaced before anyone took them (``dropped``)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: Frame | None = None
        self._closed = False
        self.dropped = 0

    def put(self, frame: Frame) -> None:
        with self._cond:
            if self._frame is not None:
                self.dropped += 1
            self._frame = frame
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def closed(self) -> bool:
        """No more frames will be put (frames already in it can still be taken)."""
        return self._closed

    def get(self, timeout_s: float | None = None) -> Frame | None:
        """The newest frame not yet taken; ``None`` when closed (and empty) or on time-out."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._frame is not None or self._closed,
                                       timeout=timeout_s):
                return None
            frame, self._frame = self._frame, None
            return frame
