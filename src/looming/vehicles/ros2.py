"""A drone behind a ROS 2 driver: ``geometry_msgs/Twist`` on ``cmd_vel`` (body FLU, m/s, rad/s),
``std_msgs/Empty`` take-off / land / emergency, and its camera topic as the video source.

``looming fly --vehicle ros2 --connect NAMESPACE`` (``/`` for none): the topics of
``Config().ros2`` resolve under the namespace when they are relative (``cmd_vel`` ->
``/drone1/cmd_vel``). ROS 2 gives no common telemetry, so ``state().link_ok`` means "a driver
subscribes to the cmd topic", and ``flying`` is what was last commanded.
"""

from __future__ import annotations

import time

from looming.config import Ros2Config
from looming.errors import LoomingError
from looming.ros.core import RosImageSource
from looming.sources.base import Source
from looming.types import Velocity
from looming.vehicles.base import Vehicle, VehicleState


class Ros2Vehicle(Vehicle):
    """Args:
        address: ROS namespace of the drone (``""`` or ``/``: none).
        config: topics and limits (``Config().ros2``).
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
        connect_timeout_s: :meth:`connect` waits this long for a driver on the cmd topic.
    """

    name = "ros2"
    has_camera = True

    def __init__(self, address: str = "", config: Ros2Config | None = None,
                 domain_id: int | None = None, connect_timeout_s: float = 5.0) -> None:
        from looming.ros.ros2_node import Ros2Link

        self.config = config or Ros2Config()
        self.namespace = address if address not in ("", "/") else None
        self.connect_timeout_s = connect_timeout_s
        self.source = RosImageSource(f"ros2:{self.config.image_topic}")
        self.link = Ros2Link(self.config, on_image=self.source.put, namespace=self.namespace,
                             domain_id=domain_id)
        self._open = False
        self._flying = False

    def connect(self) -> None:
        if self._open:
            return
        self.link.open()
        self._open = True
        deadline = time.monotonic() + self.connect_timeout_s
        while self.link.cmd_subscribers() == 0:
            if time.monotonic() > deadline:
                topic = self.link.node.resolve_topic_name(self.config.cmd_topic)
                self.close()
                raise LoomingError(
                    f"no ROS 2 driver subscribes to {topic} within {self.connect_timeout_s:g} s: "
                    "is the drone's driver running, in the same ROS_DOMAIN_ID?"
                )
            time.sleep(0.05)

    def _require(self) -> None:
        if not self._open:
            raise LoomingError("the ROS 2 vehicle is not connected: call connect() first")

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
        self.link.velocity(Velocity())
        self.link.emergency()
        self._flying = False

    def send_velocity(self, velocity: Velocity) -> None:
        self._require()
        self.link.velocity(velocity)  # clamped to ros2.max_* there

    def state(self) -> VehicleState:
        link_ok = self._open and self.link.cmd_subscribers() > 0
        return VehicleState(link_ok=link_ok, flying=self._flying,
                            last_heard_s=self.link.last_image_s, mode="ros2")

    def video_source(self) -> Source | None:
        return self.source

    def close(self) -> None:
        self.source.close()
        if self._open:
            self._open = False
            self.link.close()
