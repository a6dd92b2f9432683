"""What a flight hands to its recorders for one frame, and what a recorder is.

The flight loop builds a :class:`FrameRecord` after the command has left (a few references, no
copy, no encoding) and gives it to a :class:`Recorder`. Everything costly (JPEG, protobuf,
compression, the network) happens on the recorder's own thread (:mod:`looming.record.worker`).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from looming.types import FrameResult


@dataclass(frozen=True)
class Pose:
    """A body pose in the world frame (x forward along the course, y left, z up), m and rad."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0
    roll_rad: float = 0.0


@dataclass(frozen=True)
class SceneObject:
    """A static obstacle of a simulated world (for the 3-D scene).

    Attributes:
        name: its name (``tree 1``).
        kind: ``tree`` (a vertical cylinder) or ``car`` / ``box`` / ``wall`` (a box).
        position_m: ``(x, y)`` of its centre on the ground, m.
        size_m: ``(length, width, height)`` of a box, or ``(diameter, diameter, height)`` of a
            tree, m.
        yaw_rad: orientation about z, rad.
    """

    name: str
    kind: str
    position_m: tuple[float, float]
    size_m: tuple[float, float, float]
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class Scene:
    """The fixed part of a simulated world: its obstacles and the goal line (``goal_x_m``)."""

    objects: tuple[SceneObject, ...] = ()
    goal_x_m: float | None = None
    name: str = ""


@dataclass(frozen=True)
class FrameRecord:
    """One processed frame, as the flight loop saw it.

    Attributes:
        image: the frame the pipeline ran on, BGR ``(H, W, 3)`` or grey ``(H, W)`` ``uint8`` (a
            reference: the loop does not reuse the buffer).
        result: the pipeline's result (``frames.jsonl`` is ``result.to_json()``).
        risk: the contact clock's risk in [0, 1], or ``None`` where no clock runs.
        sent: what was sent to the vehicle after this frame (``command``, ``velocity``,
            ``health``, ``reason``: the ``sent`` record of ``frames.jsonl``), or ``None``.
        vehicle: the vehicle's reported state (field -> value), or ``None``.
        pose: the drone's true pose (simulator only), or ``None``.
        centre_width: the width of the centre sector, a fraction of the image (the overlay's
            sector lines).
    """

    image: np.ndarray | None
    result: FrameResult
    risk: float | None = None
    sent: dict[str, Any] | None = None
    vehicle: dict[str, Any] | None = None
    pose: Pose | None = None
    centre_width: float = 0.4
    extra: dict[str, Any] = field(default_factory=dict)


class Recorder(abc.ABC):
    """Something that keeps or shows frames (an MCAP file, a live server, a Rerun stream).

    :meth:`write` runs on the recorder's own thread (see :class:`looming.record.worker.Background`),
    never on the flight loop's; it may be slow.
    """

    #: a short name for logs and the summary (``mcap``, ``foxglove``, ``rerun``).
    name: str = "recorder"

    def scene(self, scene: Scene) -> None:  # noqa: B027 - optional hook
        """The static world (simulator): called once before the first frame."""

    @abc.abstractmethod
    def write(self, record: FrameRecord) -> None:
        """Keep or show one frame."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Finish (write the file's index, stop the server); idempotent."""

    def describe(self) -> str:
        """Where it went, for the command line (``wrote out/run.mcap``)."""
        return self.name
