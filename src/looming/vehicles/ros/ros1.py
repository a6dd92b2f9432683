"""An AR.Drone 2.0 behind ardrone_autonomy (ROS 1): ``/cmd_vel`` as tilt fractions (the AR.Drone's
one m/s-to-tilt conversion, :func:`looming.vehicles.ardrone.tilt_fractions`, with the
``[ardrone]`` scale), ``/ardrone/takeoff``, ``/ardrone/land``, ``/ardrone/reset`` and the front
camera as the video source.

``looming fly --vehicle ros1 --connect http://127.0.0.1:11311`` (the ROS master URI; empty: the
environment's ``ROS_MASTER_URI``). ``emergency_stop`` sends ardrone_autonomy's reset, which cuts
the motors in flight. What ROS 1 and ROS 2 share is
:class:`looming.vehicles.ros.base.RosVehicle`; the rospy side is
:mod:`looming.vehicles.ros.ros1_link`, imported when a vehicle is made.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

from looming.bounds import param
from looming.vehicles.ardrone import ArdroneConfig
from looming.vehicles.ros.base import RosVehicle


@dataclass
class Ros1Config:
    """ROS 1 topics for ardrone_autonomy (``looming ros1``, ``--vehicle ros1``); the cmd_vel scale
    is the AR.Drone's, ``[ardrone]``."""

    image_topic: str = param("/ardrone/front/image_raw", "camera topic (ardrone_autonomy's front)")
    compressed: bool = param(False, "the camera topic carries sensor_msgs/CompressedImage")
    imu_topic: str = param("", "sensor_msgs/Imu whose orientation is the attitude at each "
                           "frame's stamp (ardrone_autonomy: /ardrone/imu; '' = none)")
    cmd_topic: str = param("/cmd_vel", "geometry_msgs/Twist out, as ardrone_autonomy fractions")
    takeoff_topic: str = param("/ardrone/takeoff", "std_msgs/Empty take-off topic ('' = none)")
    land_topic: str = param("/ardrone/land", "std_msgs/Empty land topic ('' = none)")
    reset_topic: str = param("/ardrone/reset", "std_msgs/Empty emergency toggle ('' = none)")
    obstacles_topic: str = param("/looming/obstacles",
                                 "std_msgs/String JSON of each frame's result ('' = none)")
    node_name: str = param("looming", "ROS node name")


class Ros1Vehicle(RosVehicle):
    """Args:
        address: the ROS master URI (``""``: ``ROS_MASTER_URI``).
        config: topics (``Config().ros1``).
        ardrone: the cmd_vel scale (``Config().ardrone``).
        connect_timeout_s: :meth:`connect` waits this long for ardrone_autonomy on /cmd_vel.
        wait_first: the video source waits for its first frame without a time-out.
        reset_first: publish a reset (clears an emergency state) right before the take-off.
    """

    name = "ros1"
    CONFIG = Ros1Config
    MODE = "ardrone_autonomy"
    NO_DRIVER = ("nothing subscribes to {topic} within {timeout_s:g} s: is ardrone_autonomy "
                 "running on this master?")
    #: config sections the registry passes besides ``ros1`` (``looming fly --vehicle ros1``).
    EXTRA_SECTIONS = ("ardrone",)
    #: pause between the reset and the takeoff, s (the drone needs a moment to clear it).
    RESET_PAUSE_S = 0.5

    def __init__(self, address: str = "", config: Ros1Config | None = None,
                 ardrone: ArdroneConfig | None = None, connect_timeout_s: float = 5.0,
                 wait_first: bool = False, reset_first: bool = False) -> None:
        from looming.vehicles.ros.ros1_link import Ros1Link

        self.config = config or Ros1Config()
        super().__init__(f"ros1:{self.config.image_topic}", connect_timeout_s, wait_first)
        self.master_uri = address
        self.reset_first = reset_first
        self.link = Ros1Link(self.config, ardrone or ArdroneConfig(), on_image=self.source.put,
                             on_imu=self._on_imu)

    def _before_open(self) -> None:
        if self.master_uri:
            os.environ["ROS_MASTER_URI"] = self.master_uri  # rospy reads it at init_node

    def takeoff(self) -> None:
        self._require()
        if self.reset_first:
            self.link.emergency()  # ardrone_autonomy's reset clears an emergency on the ground
            time.sleep(self.RESET_PAUSE_S)
        super().takeoff()

    def emergency_stop(self) -> None:
        self._require()
        self.link.emergency()  # the reset toggle: cuts the motors in flight
        self._flying = False
