"""A looming ROS node (``looming ros2``, ``looming ros1``): a ROS vehicle
(:mod:`looming.vehicles.ros`) and its camera topic flown by the one flight loop
(:class:`looming.flight.loop.FlightLoop`), exactly as ``looming fly --vehicle ros2|ros1`` flies
them. Each processed frame's record is published on the obstacles
topic (an observer of the loop).

What differs from ``looming fly`` is when the flight starts: a node usually starts before its
camera, so it waits for the first frame (hover, no fault clock), takes off then when asked to,
and from then on the fail-safe runs exactly as in every other flight.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from looming.config import Config, Mode
from looming.flight.loop import FlightLoop, FrameEvent
from looming.perception.pipeline import Pipeline
from looming.vehicles.ros.base import RosVehicle

log = logging.getLogger(__name__)

#: after landing, the land command is repeated this many times, this far apart (a lost message
#: must not leave the vehicle hovering), s.
LAND_REPEATS, LAND_REPEAT_S = 2, 0.5


class RosNode:
    """A ROS vehicle flown by the flight loop, from its first frame until a landing.

    Args:
        vehicle: the ROS vehicle (its link not yet open; its source waits for the first frame).
        config: looming configuration (``safety`` and ``decision``).
        mode: pipeline mode.
        takeoff: publish a takeoff when the first frame arrives.
        name: for messages (``ros2``, ``ros1``).
    """

    def __init__(self, vehicle: RosVehicle, config: Config, mode: Mode | str = Mode.PROPOSED,
                 takeoff: bool = False, name: str = "ros") -> None:
        self.vehicle = vehicle
        self.config = config
        self.name = name
        self.loop = FlightLoop(Pipeline(config, mode), vehicle.source, vehicle, config, None,
                               takeoff=takeoff, wait_first_frame=True, handle_signals=False,
                               observers=[self._publish])
        self.summary: dict[str, Any] | None = None

    def _publish(self, event: FrameEvent) -> None:
        if event.result is not None:
            self.vehicle.link.obstacles(event.record)

    def land(self, reason: str) -> None:
        """Land now (signal-safe): the loop lands and :meth:`run` returns."""
        self.loop.stop(reason)

    def run(self) -> dict[str, Any]:
        """Open the node, fly until landing, repeat the land command, close; the summary."""
        self.vehicle.connect()
        try:
            self.summary = self.loop.run()
            if self.loop.land_reason and not self.loop.land_error:
                for _ in range(LAND_REPEATS):
                    time.sleep(LAND_REPEAT_S)
                    try:
                        self.vehicle.land()
                    except Exception as exc:  # the link went away: reported, not raised
                        log.warning("repeating the land command failed: %s", exc)
        finally:
            self.vehicle.close()
        return self.summary


class Ros2Node(RosNode):
    """The looming avoidance node for ROS 2: the flight loop flying a
    :class:`~looming.vehicles.ros.ros2.Ros2Vehicle` (its topics as configured, no namespace).

    Args:
        config: looming configuration (``ros2`` topics; ``safety`` and ``decision`` limits).
        mode: pipeline mode.
        takeoff: publish a takeoff when the first frame arrives.
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
    """

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED,
                 takeoff: bool = False, domain_id: int | None = None) -> None:
        from looming.vehicles.ros.ros2 import Ros2Vehicle

        config = (config or Config()).validate()
        vehicle = Ros2Vehicle("", config.ros2, domain_id=domain_id, connect_timeout_s=0.0,
                              wait_first=True)
        super().__init__(vehicle, config, mode, takeoff=takeoff, name="ros2")


class Ros1Node(RosNode):
    """The looming avoidance node for ROS 1 / ardrone_autonomy: the flight loop flying a
    :class:`~looming.vehicles.ros.ros1.Ros1Vehicle`.

    Args:
        config: looming configuration (``ros1`` topics, ``ardrone`` scale; ``safety`` and
            ``decision`` limits).
        mode: pipeline mode.
        takeoff: publish a takeoff when the first frame arrives.
        reset_first: publish a reset (clears an emergency state) before that takeoff.
    """

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED,
                 takeoff: bool = False, reset_first: bool = False) -> None:
        from looming.vehicles.ros.ros1 import Ros1Vehicle

        config = (config or Config()).validate()
        vehicle = Ros1Vehicle("", config.ros1, config.ardrone, connect_timeout_s=0.0,
                              wait_first=True, reset_first=reset_first)
        super().__init__(vehicle, config, mode, takeoff=takeoff, name="ros1")
