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

from looming.types import Attitude

#: frame sides looming takes, px: smaller frames hold nothing to track (and no video can be
#: written of them); larger ones cost gigabytes (8000 x 6000 took 2.9 GB).
MIN_SIDE_PX, MAX_SIDE_PX = 16, 4096


def size_problem(image: np.ndarray) -> str:
    """``""`` for a frame of a size looming takes, else why not (``1x1 px: smaller than 16x16
    px``)."""
    h, w = image.shape[:2]
    if w < MIN_SIDE_PX or h < MIN_SIDE_PX:
        return f"{w}x{h} px, smaller than {MIN_SIDE_PX}x{MIN_SIDE_PX} px"
    if w > MAX_SIDE_PX or h > MAX_SIDE_PX:
        return (f"{w}x{h} px, larger than looming takes ({MAX_SIDE_PX} px a side): resize the "
                f"input first, e.g. ffmpeg -i IN -vf scale=1280:-2 OUT")
    return ""


@dataclass(frozen=True)
class Frame:
    """One frame.

    Attributes:
        image: BGR ``(H, W, 3) uint8`` or grey ``(H, W) uint8``; ``None`` if it was corrupt.
        t_s: capture time in seconds (from the start of the stream for files, wall-clock or
            message stamps for live sources).
        index: position in the source, 0-based (gaps are not renumbered).
        attitude: the vehicle's attitude when it was taken, when the source records one (a
            bag's IMU topic); ``None`` otherwise.
    """

    image: np.ndarray | None
    t_s: float
    index: int
    attitude: Attitude | None = None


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
