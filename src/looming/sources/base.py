"""The frame source interface: anything that yields frames with their time.

Every source (video file, image folder, camera, ROS bag, simulator, drone) yields :class:`Frame`
objects in time order. ``image`` is BGR ``(H, W, 3) uint8`` or grey ``(H, W) uint8``; ``None`` marks
a frame that could not be decoded (a corrupt frame): consumers skip it and count it.
"""

from __future__ import annotations

import abc
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Frame:
    """One frame.

    Attributes:
        image: BGR ``(H, W, 3) uint8`` or grey ``(H, W) uint8``; ``None`` if it was corrupt.
        t_s: capture time in seconds (from the start of the stream for files, wall-clock or
            message stamps for live sources).
        index: position in the source, 0-based (gaps are not renumbered).
    """

    image: np.ndarray | None
    t_s: float
    index: int


class Source(abc.ABC):
    """A stream of frames. Use as a context manager or call :meth:`close` (idempotent)."""

    #: nominal frame rate in Hz if the source knows it, else ``None``.
    fps: float | None = None
    #: total number of frames if known (files), else ``None``.
    length: int | None = None
    #: a short human-readable name for logs and progress bars.
    name: str = "source"
    #: True for live sources (cameras, drones): frames arrive in real time and may be dropped.
    live: bool = False
    #: why the frames that could not be read were not (``permission denied``, ...), or ``""``.
    why_unreadable: str = ""

    @abc.abstractmethod
    def frames(self) -> Iterator[Frame]:
        """Yield frames in time order until the source ends."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the underlying resources."""

    def __enter__(self) -> Source:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()
