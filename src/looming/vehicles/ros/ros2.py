"""A drone behind a ROS 2 driver: ``geometry_msgs/Twist`` on ``cmd_vel`` (body FLU, m/s, rad/s),
``std_msgs/Empty`` take-off / land / emergency, and its camera topic as the video source.

``looming fly --vehicle ros2 --connect NAMESPACE`` (``/`` for none): the topics of the ``[ros2]``
table (:class:`Ros2Config`) resolve under the namespace when they are relative (``cmd_vel`` ->
``/drone1/cmd_vel``). What ROS 1 and ROS 2 share is :class:`looming.vehicles.ros.base.RosVehicle`;
the rclpy side is :mod:`looming.vehicles.ros.ros2_link`, imported when a vehicle is made.
"""

from __future__ import annotations

from dataclasses import dataclass

from looming.bounds import param
from looming.vehicles.ros.base import RosVehicle


@dataclass
class Ros2Config:
    """ROS 2 topics and limits (``looming ros2``, ``looming fly --vehicle ros2``)."""

    image_topic: str = param("/camera/image_raw", "camera topic, sensor-data QoS (best effort)")
    compressed: bool = param(False, "the camera topic carries sensor_msgs/CompressedImage")
    imu_topic: str = param("", "sensor_msgs/Imu whose orientation is the attitude at each "
                           "frame's stamp (the camera's rotation; '' = none: from the image)")
    cmd_topic: str = param("cmd_vel", "geometry_msgs/Twist out: body FLU, m/s and rad/s")
    takeoff_topic: str = param("takeoff", "std_msgs/Empty take-off topic ('' = none)")
    land_topic: str = param("land", "std_msgs/Empty land topic ('' = none)")
    emergency_topic: str = param("emergency", "std_msgs/Empty motor-cut topic ('' = none)")
    obstacles_topic: str = param("looming/obstacles",
                                 "std_msgs/String JSON of each frame's result ('' = none)")
    node_name: str = param("looming", "ROS node name")
    max_speed_mps: float = param(2.0, "horizontal speed limit of the Twist sent", unit="m/s",
                                 lo=0.0, hi=30.0)
    max_vz_mps: float = param(1.0, "vertical speed limit of the Twist sent", unit="m/s",
                              lo=0.0, hi=10.0)
    max_yaw_rate_radps: float = param(1.0, "yaw rate limit of the Twist sent", unit="rad/s",
                                      lo=0.0, hi=10.0)


class Ros2Vehicle(RosVehicle):
    """Args:
        address: ROS namespace of the drone (``""`` or ``/``: none).
        config: topics and limits (``Config().ros2``).
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
        connect_timeout_s: :meth:`connect` waits this long for a driver on the cmd topic.
        wait_first: the video source waits for its first frame without a time-out.
    """

    name = "ros2"
    CONFIG = Ros2Config
    MODE = "ros2"
    NO_DRIVER = ("no ROS 2 driver subscribes to {topic} within {timeout_s:g} s: is the drone's "
                 "driver running, in the same ROS_DOMAIN_ID?")

    def __init__(self, address: str = "", config: Ros2Config | None = None,
                 domain_id: int | None = None, connect_timeout_s: float = 5.0,
                 wait_first: bool = False) -> None:
        from looming.vehicles.ros.ros2_link import Ros2Link

        self.config = config or Ros2Config()
        super().__init__(f"ros2:{self.config.image_topic}", connect_timeout_s, wait_first)
        self.namespace = address if address not in ("", "/") else None
        self.link = Ros2Link(self.config, on_image=self.source.put, namespace=self.namespace,
                             domain_id=domain_id, on_imu=self._on_imu)
