"""The ROS 1 middleware (rospy): the thesis's own setup, an AR.Drone 2.0 through ardrone_autonomy.

    /ardrone/front/image_raw (sensor_msgs/Image, queue 1, or CompressedImage)
        -> the flight loop (latest frame, pipeline, fail-safe: looming.flight.loop)
        -> /cmd_vel (geometry_msgs/Twist as ardrone_autonomy reads it: tilt / speed fractions in
           [-1, 1] from m/s by :func:`looming.vehicles.ardrone.tilt_fractions`, the
           ``[ardrone]`` scale; all zeros = hover), at safety.command_rate_hz
        -> /looming/obstacles (std_msgs/String: the FrameResult JSON of every processed frame)
        -> /ardrone/takeoff, /ardrone/land, /ardrone/reset (std_msgs/Empty)

rospy allows one node per process: :func:`ensure_node` starts it once and every
:class:`Ros1Link` of the process shares it. The master is found through ``ROS_MASTER_URI``.
Imported when a :class:`~looming.vehicles.ros.ros1.Ros1Vehicle` is made, not before: rospy
itself only when the link opens.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from looming.errors import LoomingError
from looming.sources.ros_image import decode_compressed, decode_image, stamp_to_s
from looming.types import Velocity
from looming.vehicles.ardrone import ArdroneConfig, tilt_fractions
from looming.vehicles.ros.base import RosLink
from looming.vehicles.ros.ros1 import Ros1Config

log = logging.getLogger(__name__)

#: rospy's receive buffer for image topics: the default 64 kB makes large images lag.
IMAGE_BUFF_SIZE = 2**24
#: how long :func:`ensure_node` waits for the master, s.
MASTER_TIMEOUT_S = 10.0

_init_lock = threading.Lock()


def _rospy() -> Any:
    try:
        import rospy
    except ImportError:
        raise LoomingError(
            "the ROS 1 node needs rospy, which this Python cannot import: run "
            "bash scripts/install-ros1.sh and use .venv-ros1/bin/looming (or source a ROS 1 "
            "installation)"
        ) from None
    return rospy


def ensure_node(name: str = "looming") -> str:
    """Start this process's rospy node (once; later calls return the existing name).

    Raises:
        LoomingError: the master at ``ROS_MASTER_URI`` does not answer.
    """
    rospy = _rospy()
    import rosgraph

    with _init_lock:
        if rospy.core.is_initialized():
            return str(rospy.get_name())
        uri = rosgraph.get_master_uri()
        deadline = time.monotonic() + MASTER_TIMEOUT_S
        while not rosgraph.is_master_online(uri):
            if time.monotonic() > deadline:
                raise LoomingError(
                    f"no ROS master answers at {uri}: start roscore (or rosmaster --core) or set "
                    "ROS_MASTER_URI"
                )
            time.sleep(0.2)
        rospy.init_node(name, anonymous=False, disable_signals=True)
        return str(rospy.get_name())


class Ros1Link(RosLink):
    """rospy publishers for an ardrone_autonomy drone, and optionally an image subscription.

    Args:
        cfg: topics and node name (``Config().ros1``); an empty topic name disables it.
        ardrone: the cmd_vel scale (``Config().ardrone``).
        on_image: ``on_image(image, stamp_s)`` called from rospy's thread for each image of
            ``cfg.image_topic``; ``None``: no image subscription.
        on_imu: ``on_imu(stamp_s, (x, y, z, w))`` for each orientation on ``cfg.imu_topic``.
    """

    EMERGENCY = "reset"

    def __init__(self, cfg: Ros1Config | None = None, ardrone: ArdroneConfig | None = None,
                 on_image: Callable[[np.ndarray, float], None] | None = None,
                 on_imu: Callable[[float, tuple[float, float, float, float]], None] | None = None
                 ) -> None:
        cfg = cfg or Ros1Config()
        super().__init__({"cmd": cfg.cmd_topic, "takeoff": cfg.takeoff_topic,
                          "land": cfg.land_topic, "reset": cfg.reset_topic,
                          "obstacles": cfg.obstacles_topic},
                         cfg.image_topic, cfg.compressed, on_image, cfg.imu_topic, on_imu)
        self.cfg = cfg
        self.ardrone = ardrone or ArdroneConfig()
        self.node_name = cfg.node_name
        self._subs: list[Any] = []
        self._opened_at = -float("inf")

    def open(self) -> None:
        rospy = _rospy()
        from geometry_msgs.msg import Twist
        from sensor_msgs.msg import CompressedImage, Image, Imu
        from std_msgs.msg import Empty, String

        self.Twist, self.Empty, self.String = Twist, Empty, String
        import rosgraph.names

        for topic in [*self.topics.values(), self.image_topic, self.imu_topic]:
            if topic and not rosgraph.names.is_legal_name(topic):
                raise LoomingError(f"'{topic}' is not a legal ROS 1 topic name")
        ensure_node(self.node_name)
        types = {"cmd": Twist, "obstacles": String}
        try:
            for key, topic in self.topics.items():
                if topic:
                    self.publishers[key] = rospy.Publisher(topic, types.get(key, Empty),
                                                           queue_size=1)
            if self.image_topic and self.on_image is not None:
                msg_type = CompressedImage if self.compressed else Image
                self._subs.append(rospy.Subscriber(self.image_topic, msg_type, self._image_cb,
                                                   queue_size=1, buff_size=IMAGE_BUFF_SIZE))
            if self.imu_topic and self.on_imu is not None:
                self._subs.append(rospy.Subscriber(self.imu_topic, Imu, self._imu_cb,
                                                   queue_size=20))
        except (ValueError, rospy.exceptions.ROSException) as exc:
            self.close()
            raise LoomingError(f"cannot set up the ROS 1 node: {exc}") from None
        self._opened_at = time.monotonic()
        log.info("ROS 1 node %s: %s -> %s", rospy.get_name(), self.image_topic,
                 self.topics["cmd"])

    def _image_cb(self, msg: Any) -> None:
        def decode() -> np.ndarray:
            if self.compressed:
                return decode_compressed(msg.data)
            return decode_image(msg.encoding, msg.height, msg.width, msg.step, msg.data,
                                bool(msg.is_bigendian))

        self._image(decode, stamp_to_s(msg.header.stamp.secs, msg.header.stamp.nsecs),
                    lambda: float(_rospy().get_time()))

    def _imu_cb(self, msg: Any) -> None:
        o = msg.orientation
        self._imu(stamp_to_s(msg.header.stamp.secs, msg.header.stamp.nsecs),
                  (o.x, o.y, o.z, o.w), msg.orientation_covariance[0] != -1.0,
                  lambda: float(_rospy().get_time()))

    # -- publishing ------------------------------------------------------------------------------
    def twist_of(self, velocity: Velocity) -> tuple[float, float, float, float]:
        """ardrone_autonomy's fractions: ``(forward, left, up, yaw left)`` in [-1, 1]."""
        return tilt_fractions(velocity, self.ardrone)

    def reset(self) -> None:
        """ardrone_autonomy's emergency toggle: cuts the motors in flight, clears an emergency
        state on the ground."""
        self.emergency()

    #: in this long after the node opens, s, a one-off message (take-off, landing, reset) waits
    #: for its topic's subscribers: rospy connects a new publisher to them asynchronously, and a
    #: message published before a subscriber connected is lost (a take-off the drone never sees).
    CONNECT_WAIT_S = 2.0

    def _publish_empty(self, key: str) -> None:
        pub = self.publishers.get(key)
        if pub is None:
            return
        deadline = self._opened_at + self.CONNECT_WAIT_S
        while pub.get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        if pub.get_num_connections() == 0:
            log.warning("nobody subscribes to %s: the %s message may be lost", pub.name, key)
        super()._publish_empty(key)

    def cmd_subscribers(self) -> int:
        """Connections on the cmd topic (ardrone_autonomy, when it runs)."""
        cmd = self.publishers.get("cmd")
        return int(cmd.get_num_connections()) if cmd is not None else 0

    def cmd_topic_name(self) -> str:
        return self.cfg.cmd_topic

    def close(self) -> None:
        for sub in self._subs:
            sub.unregister()
        for pub in self.publishers.values():
            pub.unregister()
        self._subs, self.publishers = [], {}

