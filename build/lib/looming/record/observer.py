"""The flight loop's output sink for the recorders: a :class:`RecordingObserver` turns each
``FrameEvent`` of :class:`looming.flight.loop.FlightLoop` into a
:class:`~looming.record.frame.FrameRecord` and hands it to a
:class:`~looming.record.worker.Background` (a copy of the image, references to the rest; nothing
is encoded on the loop's thread).

It reads the event by its fields (``frame``, ``result``, ``record``), so it imports nothing of the
loop.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from typing import Any

from looming.record.frame import FrameRecord, Pose
from looming.record.worker import Background

log = logging.getLogger(__name__)


class RecordingObserver:
    """Give every processed frame of a flight to the recorders.

    Args:
        background: the recorders' thread.
        vehicle: the vehicle whose reported state goes with each frame (``fly``), or ``None``.
        pose: ``pose(t_s)``, the drone's true pose at loop time ``t_s`` (the simulator), or
            ``None``.
        centre_width: the centre sector's width, a fraction of the image (the overlay).
    """

    def __init__(self, background: Background, vehicle: Any = None,
                 pose: Callable[[float], Pose | None] | None = None,
                 centre_width: float = 0.4) -> None:
        self.background = background
        self.vehicle = vehicle
        self.pose = pose
        self.centre_width = centre_width

    def attach(self, vehicle: Any) -> None:
        """Report this vehicle's state with each frame (``looming.fly.fly`` calls it)."""
        self.vehicle = vehicle

    def _vehicle_state(self) -> dict[str, Any] | None:
        if self.vehicle is None:
            return None
        try:
            state = self.vehicle.state()
        except Exception:  # a broken adapter: the loop's fail-safe reports it, not us
            return None
        doc = dataclasses.asdict(state)
        doc.pop("last_heard_s", None)  # a monotonic time: meaningless in a recording
        return doc

    def __call__(self, event: Any) -> None:
        result = event.result
        if result is None:  # skipped or failed frames: the fail-safe's answer is in the next one
            return
        image = event.frame.image
        record = event.record
        self.background.submit(FrameRecord(
            image.copy() if image is not None else None,  # a source may reuse its buffer
            result, risk=record.get("risk"), sent=record.get("sent"),
            vehicle=self._vehicle_state(),
            pose=self.pose(event.t_s) if self.pose is not None else None,
            centre_width=self.centre_width))
