"""A drone behind a ROS 2 driver: ``geometry_msgs/Twist`` on ``cmd_vel`` (body FLU, m/s, rad/s),
``std_msgs/Empty`` take-off / land / emergency, and its camera topic as the video source.

``looming fly --vehicle ros2 --connect NAMESPACE`` (``/`` for none): the topics of
``Config().ros2`` resolve under the namespace when they are relative (``cmd_vel`` ->
``/drone1/cmd_vel``). What ROS 1 and ROS 2 share is :class:`looming.ros.base.RosVehicle`.
"""

from __future__ import annotations

from looming.config import Ros2Config
from looming.ros.base import RosVehicle


class Ros2Vehicle(RosVehicle):
    """Args:
        address: ROS namespace of the drone (``""`` or ``/``: none).
        config: topics and limits (``Config().ros2``).
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
        connect_timeout_s: :meth:`connect` waits this long for a driver on the cmd topic.
        wait_first: the video source waits for its first frame without a time-out.
    """

    name = "ros2"
    MODE = "ros2"
    NO_DRIVER = ("no ROS 2 driver subscribes to {topic} within {timeout_s:g} s: is the drone's "
                 "driver running, in the same ROS_DOMAIN_ID?")

    def __init__(self, address: str = "", config: Ros2Config | None = None,
                 domain_id: int | None = None, connect_timeout_s: float = 5.0,
                 wait_first: bool = False) -> None:
        from looming.ros.ros2_node import Ros2Link

        self.config = config or Ros2Config()
        super().__init__(f"ros2:{self.config.image_topic}", connect_timeout_s, wait_first)
        self.namespace = address if address not in ("", "/") else None
        self.link = Ros2Link(self.config, on_image=self.source.put, namespace=self.namespace,
                             domain_id=domain_id)
