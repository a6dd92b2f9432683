"""An AR.Drone 2.0 behind ardrone_autonomy (ROS 1): ``/cmd_vel`` as tilt fractions (mapped from
m/s by ``Config().ros1``), ``/ardrone/takeoff``, ``/ardrone/land``, ``/ardrone/reset`` and the
front camera as the video source.

``looming fly --vehicle ros1 --connect http://127.0.0.1:11311`` (the ROS master URI; empty: the
environment's ``ROS_MASTER_URI``). ``state().link_ok`` means "ardrone_autonomy subscribes to
/cmd_vel"; ``flying`` is what was last commanded. ``emergency_stop`` sends ardrone_autonomy's
reset, which cuts the motors in flight.
"""

from __future__ import annotations

import os
import time

from looming.config import Ros1Config
from looming.errors import LoomingError
from looming.ros.core import RosImageSource
from looming.sources.base import Source
from looming.types import Velocity
from looming.vehicles.base import Vehicle, VehicleState


class Ros1Vehicle(Vehicle):
    """Args:
        address: the ROS master URI (``""``: ``ROS_MASTER_URI``).
        config: topics and the cmd_vel scale (``Config().ros1``).
        connect_timeout_s: :meth:`connect` waits this long for ardrone_autonomy on /cmd_vel.
    """

    name = "ros1"
    has_camera = True

    def __init__(self, address: str = "", config: Ros1Config | None = None,
                 connect_timeout_s: float = 5.0) -> None:
        from looming.ros.ros1_node import Ros1Link

        self.config = config or Ros1Config()
        self.master_uri = address
        self.connect_timeout_s = connect_timeout_s
        self.source = RosImageSource(f"ros1:{self.config.image_topic}")
        self.link = Ros1Link(self.config, on_image=self.source.put)
        self._open = False
        self._flying = False

    def connect(self) -> None:
        if self._open:
            return
        if self.master_uri:
            os.environ["ROS_MASTER_URI"] = self.master_uri  # rospy reads it at init_node
        self.link.open()
        self._open = True
        deadline = time.monotonic() + self.connect_timeout_s
        while self.link.cmd_subscribers() == 0:
            if time.monotonic() > deadline:
                self.close()
                raise LoomingError(
                    f"nothing subscribes to {self.config.cmd_topic} within "
                    f"{self.connect_timeout_s:g} s: is ardrone_autonomy running on this master?"
                )
            time.sleep(0.05)

    def _require(self) -> None:
        if not self._open:
            raise LoomingError("the ROS 1 vehicle is not connected: call connect() first")

    def takeoff(self) -> None:
        self._require()
        self.link.takeoff()
        self._flying = True

    def land(self) -> None:
        self._require()
        self.link.velocity(Velocity())
        self.link.land()
        self._flying = False

    def emergency_stop(self) -> None:
        self._require()
        self.link.reset()
        self._flying = False

    def send_velocity(self, velocity: Velocity) -> None:
        self._require()
        self.link.velocity(velocity)  # mapped to fractions and clamped to [-1, 1] there

    def state(self) -> VehicleState:
        link_ok = self._open and self.link.cmd_subscribers() > 0
        return VehicleState(link_ok=link_ok, flying=self._flying,
                            last_heard_s=self.link.last_image_s, mode="ardrone_autonomy")

    def video_source(self) -> Source | None:
        return self.source

    def close(self) -> None:
        self.source.close()
        if self._open:
            self._open = False
            self.link.close()
