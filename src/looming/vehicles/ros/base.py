"""What ROS 1 and ROS 2 share: the camera topic as a :class:`RosImageSource`, the publishers as a
:class:`RosLink`, and the drone behind them as a :class:`RosVehicle`. Without ROS: the middleware
is in the links (:mod:`looming.vehicles.ros.ros2_link`, :mod:`looming.vehicles.ros.ros1_link`).

A ROS node (``looming ros2`` / ``looming ros1``, :mod:`looming.ros.node`) and ``looming fly
--vehicle ros2|ros1`` are the same thing: this source and this vehicle flown by the one flight
loop (:class:`looming.flight.loop.FlightLoop`).
"""

from __future__ import annotations

import abc
import json
import logging
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from looming.errors import LoomingError
from looming.sources.attitude import AttitudeHistory, flu_from_quaternion
from looming.sources.base import Frame, Source
from looming.sources.mailbox import LatestFrame
from looming.types import Attitude, Velocity
from looming.vehicles.base import Vehicle, VehicleState

log = logging.getLogger(__name__)


class RosImageSource(Source):
    """A live source fed by a ROS image subscription (latest-frame: a slow consumer drops frames,
    never queues them). Ends when closed, or when no frame came for ``timeout_s``.

    Feed it with :meth:`put` from the subscription callback.

    Args:
        name: for logs.
        timeout_s: the stream has ended when no frame came for this long, s.
        wait_first: wait for the first frame without a time-out (a node started before its
            camera).
    """

    live = True

    def __init__(self, name: str, timeout_s: float = 5.0, wait_first: bool = False) -> None:
        self.name = name
        self.timeout_s = timeout_s
        self.wait_first = wait_first
        self.latest = LatestFrame()
        self._index = 0

    def put(self, image: np.ndarray, t_s: float) -> None:
        self.latest.put(Frame(image, t_s, self._index))
        self._index += 1

    def frames(self) -> Iterator[Frame]:
        first = True
        while True:
            wait = None if first and self.wait_first else self.timeout_s
            frame = self.latest.get(timeout_s=wait)
            if frame is None:
                if self._index == 0 and not self.latest.closed:
                    log.warning("no image on %s within %.1f s", self.name, self.timeout_s)
                return
            first = False
            yield frame

    def close(self) -> None:
        self.latest.close()


class RosLink(abc.ABC):
    """A ROS node's publishers (cmd, take-off, land, emergency, obstacles) and, optionally, its
    image subscription. Subclasses bring the middleware (:meth:`open`, :meth:`close`,
    :meth:`cmd_subscribers`) and the Twist convention (:meth:`twist_of`); :meth:`open` fills
    :attr:`publishers` and the message types :attr:`Twist`, :attr:`Empty` and :attr:`String`,
    which rospy and rclpy publish alike.

    Args:
        topics: publisher key -> topic name (``""``: no publisher); keys ``cmd``, ``takeoff``,
            ``land``, ``obstacles`` and the emergency one.
        image_topic: the camera topic (``""``: none).
        compressed: it carries ``sensor_msgs/CompressedImage``.
        on_image: ``on_image(image, stamp_s)`` for each decoded image; ``None``: no subscription.
        imu_topic: a ``sensor_msgs/Imu`` topic whose orientation is the vehicle's attitude
            (``""``: none).
        on_imu: ``on_imu(stamp_s, (x, y, z, w))`` for each orientation on it.
    """

    #: the publisher key that cuts the motors (``emergency`` in ROS 2, ``reset`` in ROS 1).
    EMERGENCY = "emergency"

    def __init__(self, topics: dict[str, str], image_topic: str, compressed: bool,
                 on_image: Callable[[np.ndarray, float], None] | None, imu_topic: str = "",
                 on_imu: Callable[[float, tuple[float, float, float, float]], None] | None = None
                 ) -> None:
        self.topics = topics
        self.image_topic = image_topic
        self.compressed = compressed
        self.on_image = on_image
        self.imu_topic = imu_topic
        self.on_imu = on_imu
        self.imus = 0
        self.images = 0
        self.bad_images = 0
        self.last_image_s: float | None = None
        self.last_twist: tuple[float, float, float, float] | None = None
        #: publisher key -> the middleware's publisher (its ``publish(msg)``), set by :meth:`open`.
        self.publishers: dict[str, Any] = {}
        #: ``geometry_msgs/Twist``, ``std_msgs/Empty``, ``std_msgs/String``, set by :meth:`open`.
        self.Twist: Any = None
        self.Empty: Any = None
        self.String: Any = None

    # -- middleware ------------------------------------------------------------------------------
    @abc.abstractmethod
    def open(self) -> None:
        """Start the node's publishers and subscription; a clear :class:`LoomingError` if not."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop them (idempotent)."""

    @abc.abstractmethod
    def cmd_subscribers(self) -> int:
        """Subscribers on the cmd topic (the vehicle's driver, when it runs)."""

    @abc.abstractmethod
    def cmd_topic_name(self) -> str:
        """The cmd topic as resolved (for messages)."""

    # -- shared ----------------------------------------------------------------------------------
    def twist_of(self, velocity: Velocity) -> tuple[float, float, float, float]:
        """``(linear.x, linear.y, linear.z, angular.z)`` for a FLU body velocity."""
        return (velocity.vx_mps, velocity.vy_mps, velocity.vz_mps, velocity.yaw_rate_radps)

    def _image(self, decode: Callable[[], np.ndarray], stamp_s: float,
               now_s: Callable[[], float]) -> None:
        """An image message arrived: decode it, stamp it (``now_s()`` when the driver leaves
        the stamp at zero) and hand it on."""
        try:
            image = decode()
        except LoomingError as exc:
            self.bad_images += 1
            log.warning("dropping an image from %s: %s", self.image_topic, exc)
            return
        if stamp_s == 0.0:  # an unstamped driver: use the node's clock
            stamp_s = now_s()
        self.images += 1
        self.last_image_s = time.monotonic()
        if self.on_image is not None:
            self.on_image(image, stamp_s)

    def _imu(self, stamp_s: float, q: tuple[float, float, float, float], known: bool,
             now_s: Callable[[], float]) -> None:
        """An IMU message arrived: hand its orientation on (``known``: its covariance does not
        say "no orientation"), stamped as the images are."""
        self.imus += 1
        if not known or self.on_imu is None:
            return
        self.on_imu(stamp_s if stamp_s != 0.0 else now_s(), q)

    def _publish_twist(self, linear: tuple[float, float, float], angular_z: float) -> None:
        msg = self.Twist()
        msg.linear.x, msg.linear.y, msg.linear.z = linear
        msg.angular.z = angular_z
        self.publishers["cmd"].publish(msg)

    def _publish_empty(self, key: str) -> None:
        """Publish ``std_msgs/Empty`` on the ``key`` topic, if it has one."""
        if key in self.publishers:
            self.publishers[key].publish(self.Empty())

    def _publish_string(self, key: str, data: str) -> None:
        """Publish ``std_msgs/String`` on the ``key`` topic, if it has one."""
        if key in self.publishers:
            self.publishers[key].publish(self.String(data=data))

    def velocity(self, velocity: Velocity) -> None:
        """Send a body velocity (m/s, rad/s) in this link's Twist convention."""
        lx, ly, lz, az = self.twist_of(velocity)
        self.last_twist = (lx, ly, lz, az)
        self._publish_twist((lx, ly, lz), az)

    def takeoff(self) -> None:
        self._publish_empty("takeoff")

    def land(self) -> None:
        self._publish_empty("land")

    def emergency(self) -> None:
        self._publish_empty(self.EMERGENCY)

    def obstacles(self, record: dict[str, Any]) -> None:
        """Publish one frame's record (the ``frames.jsonl`` line) as JSON."""
        self._publish_string("obstacles", json.dumps(record))


class RosVehicle(Vehicle):
    """A drone behind a ROS driver: its cmd topic, take-off / land / emergency topics, and its
    camera topic as the video source. ``state().link_ok`` means "the driver subscribes to the cmd
    topic" (ROS has no common telemetry); ``flying`` is what was last commanded. With an IMU
    topic configured, its orientations (stamped like the images) are the attitude at each
    frame's stamp (:meth:`attitude_at`).

    Subclasses make :attr:`link` (a :class:`RosLink` feeding :attr:`source`) in their
    constructor.

    Args:
        connect_timeout_s: :meth:`connect` waits this long for a driver on the cmd topic
            (``0``: does not wait, a node that starts before the driver).
        wait_first: the video source waits for its first frame without a time-out.
    """

    has_camera = True
    #: the connect error when no driver subscribes (``{topic}``, ``{timeout_s}``).
    NO_DRIVER = "nothing subscribes to {topic} within {timeout_s:g} s: is the drone's driver running?"
    #: ``state().mode``
    MODE = "ros"

    link: RosLink

    def __init__(self, source_name: str, connect_timeout_s: float = 5.0,
                 wait_first: bool = False) -> None:
        self.connect_timeout_s = connect_timeout_s
        self.source = RosImageSource(source_name, wait_first=wait_first)
        self.attitudes = AttitudeHistory()
        self._open = False
        self._flying = False

    def _on_imu(self, stamp_s: float, q: tuple[float, float, float, float]) -> None:
        try:
            yaw, pitch, roll = flu_from_quaternion(*q)
        except ValueError:
            return  # an all-zero orientation: none
        self.attitudes.add(stamp_s, yaw, pitch, roll)

    def attitude_at(self, t_s: float) -> Attitude | None:
        """The IMU topic's orientation at the frame's stamp ``t_s`` (interpolated, in FLU), or
        ``None`` without an IMU topic or a sample near it."""
        return self.attitudes.at(t_s) if self.link.imu_topic else None

    def _before_open(self) -> None:  # noqa: B027 - optional hook
        """Called by :meth:`connect` before the link opens (ROS 1: the master URI)."""

    def connect(self) -> None:
        if self._open:
            return
        self._before_open()
        self.link.open()
        self._open = True
        deadline = time.monotonic() + self.connect_timeout_s
        while self.connect_timeout_s > 0 and self.link.cmd_subscribers() == 0:
            if time.monotonic() > deadline:
                topic = self.link.cmd_topic_name()
                self.close()
                raise LoomingError(self.NO_DRIVER.format(topic=topic,
                                                         timeout_s=self.connect_timeout_s))
            time.sleep(0.05)

    def _require(self) -> None:
        if not self._open:
            raise LoomingError(f"the {self.name} vehicle is not connected: call connect() first")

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
        self.link.velocity(velocity)

    def state(self) -> VehicleState:
        link_ok = self._open and self.link.cmd_subscribers() > 0
        return VehicleState(link_ok=link_ok, flying=self._flying,
                            last_heard_s=self.link.last_image_s, mode=self.MODE)

    def video_source(self) -> Source | None:
        return self.source

    def close(self) -> None:
        self.source.close()
        if self._open:
            self._open = False
            self.link.close()
