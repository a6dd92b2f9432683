"""The ROS 1 node (rospy): the thesis's own setup, an AR.Drone 2.0 through ardrone_autonomy.

    /ardrone/front/image_raw (sensor_msgs/Image, queue 1, or CompressedImage)
        -> AvoidanceCore (latest frame, pipeline in a worker thread, fail-safe)
        -> /cmd_vel (geometry_msgs/Twist as ardrone_autonomy reads it: tilt / speed fractions in
           [-1, 1], mapped and clamped from m/s by :class:`looming.ros.ardrone.ArdroneScale`;
           all zeros = hover), at safety.command_rate_hz
        -> /looming/obstacles (std_msgs/String: the FrameResult JSON of every processed frame)
        -> /ardrone/takeoff, /ardrone/land, /ardrone/reset (std_msgs/Empty)

rospy allows one node per process: :func:`ensure_node` starts it once and every
:class:`Ros1Link` of the process shares it. The master is found through ``ROS_MASTER_URI``.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from looming.config import Config, Mode, Ros1Config
from looming.errors import LoomingError
from looming.ros.ardrone import ArdroneScale
from looming.ros.core import AvoidanceCore, CommandLoop
from looming.sources.ros_image import decode_compressed, decode_image, stamp_to_s
from looming.types import FrameResult, Velocity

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


class Ros1Link:
    """rospy publishers for an ardrone_autonomy drone, and optionally an image subscription.

    Args:
        cfg: topics, node name and the cmd_vel scale (``Config().ros1``); an empty topic name
            disables it.
        on_image: ``on_image(image, stamp_s)`` called from rospy's thread for each image of
            ``cfg.image_topic``; ``None``: no image subscription.
    """

    def __init__(self, cfg: Ros1Config | None = None,
                 on_image: Callable[[np.ndarray, float], None] | None = None) -> None:
        cfg = cfg or Ros1Config()
        self.cfg = cfg
        self.node_name = cfg.node_name
        self.topics = {"cmd": cfg.cmd_topic, "takeoff": cfg.takeoff_topic,
                       "land": cfg.land_topic, "reset": cfg.reset_topic,
                       "obstacles": cfg.obstacles_topic}
        self.image_topic = cfg.image_topic
        self.on_image = on_image
        self.compressed = cfg.compressed
        self.scale = ArdroneScale.from_config(cfg)
        self._pubs: dict[str, Any] = {}
        self._subs: list[Any] = []
        self._timers: list[Any] = []
        self.images = 0
        self.last_image_s: float | None = None
        self.last_fractions: tuple[float, float, float, float] | None = None

    def open(self) -> None:
        rospy = _rospy()
        from geometry_msgs.msg import Twist
        from sensor_msgs.msg import CompressedImage, Image
        from std_msgs.msg import Empty, String

        self._Twist, self._Empty, self._String = Twist, Empty, String
        import rosgraph.names

        for topic in [*self.topics.values(), self.image_topic]:
            if topic and not rosgraph.names.is_legal_name(topic):
                raise LoomingError(f"'{topic}' is not a legal ROS 1 topic name")
        ensure_node(self.node_name)
        types = {"cmd": Twist, "takeoff": Empty, "land": Empty, "reset": Empty,
                 "obstacles": String}
        try:
            for key, topic in self.topics.items():
                if topic:
                    self._pubs[key] = rospy.Publisher(topic, types[key], queue_size=1)
            if self.image_topic and self.on_image is not None:
                msg_type = CompressedImage if self.compressed else Image
                self._subs.append(rospy.Subscriber(self.image_topic, msg_type, self._image_cb,
                                                   queue_size=1, buff_size=IMAGE_BUFF_SIZE))
        except (ValueError, rospy.exceptions.ROSException) as exc:
            self.close()
            raise LoomingError(f"cannot set up the ROS 1 node: {exc}") from None
        log.info("ROS 1 node %s: %s -> %s", rospy.get_name(), self.image_topic,
                 self.topics["cmd"])

    def _image_cb(self, msg: Any) -> None:
        try:
            if self.compressed:
                image = decode_compressed(msg.data)
            else:
                image = decode_image(msg.encoding, msg.height, msg.width, msg.step, msg.data,
                                     bool(msg.is_bigendian))
        except LoomingError as exc:
            log.warning("dropping an image from %s: %s", self.image_topic, exc)
            return
        stamp = stamp_to_s(msg.header.stamp.secs, msg.header.stamp.nsecs)
        if stamp == 0.0:  # an unstamped driver: use the node's clock
            stamp = _rospy().get_time()
        self.images += 1
        self.last_image_s = time.monotonic()
        if self.on_image is not None:
            self.on_image(image, stamp)

    def add_timer(self, period_s: float, callback: Callable[[], object]) -> None:
        """Call ``callback`` every ``period_s`` seconds (a rospy timer thread)."""
        rospy = _rospy()
        self._timers.append(rospy.Timer(rospy.Duration(period_s), lambda _event: callback()))

    # -- publishing ------------------------------------------------------------------------------
    def velocity(self, velocity: Velocity) -> None:
        """Send a body velocity (m/s, rad/s) as ardrone_autonomy fractions."""
        fx, fy, fz, fyaw = self.scale.fractions(velocity)
        msg = self._Twist()
        msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z = fx, fy, fz, fyaw
        self.last_fractions = (fx, fy, fz, fyaw)
        self._pubs["cmd"].publish(msg)

    def _empty(self, key: str) -> None:
        if key in self._pubs:
            self._pubs[key].publish(self._Empty())

    def takeoff(self) -> None:
        self._empty("takeoff")

    def land(self) -> None:
        self._empty("land")

    def reset(self) -> None:
        """ardrone_autonomy's emergency toggle: cuts the motors in flight, clears an emergency
        state on the ground."""
        self._empty("reset")

    def obstacles(self, result: FrameResult) -> None:
        if "obstacles" in self._pubs:
            self._pubs["obstacles"].publish(self._String(data=json.dumps(result.to_json())))

    def cmd_subscribers(self) -> int:
        """Connections on the cmd topic (ardrone_autonomy, when it runs)."""
        return int(self._pubs["cmd"].get_num_connections()) if "cmd" in self._pubs else 0

    def close(self) -> None:
        for timer in self._timers:
            timer.shutdown()
        for sub in self._subs:
            sub.unregister()
        for pub in self._pubs.values():
            pub.unregister()
        self._timers, self._subs, self._pubs = [], [], {}


class Ros1Node:
    """The looming avoidance node for ROS 1 / ardrone_autonomy.

    Args:
        config: looming configuration (``ros1`` topics and scale; ``safety`` and ``decision``
            limits).
        mode: pipeline mode.
        takeoff: publish a takeoff when the first frame arrives.
        reset_first: publish a reset (clears an emergency state) before that takeoff.
    """

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED,
                 takeoff: bool = False, reset_first: bool = False) -> None:
        config = (config or Config()).validate()
        self.core = AvoidanceCore(config, mode)
        self.link = Ros1Link(config.ros1, on_image=self.core.put)
        self.core.on_result = self.link.obstacles
        self.reset_first = reset_first
        self.loop = CommandLoop(self.core, _ResetThenTakeoff(self.link, reset_first),
                                takeoff=takeoff)

    def start(self) -> None:
        self.core.start()
        self.link.open()
        self.link.add_timer(1.0 / self.core.config.safety.command_rate_hz, self.loop.tick)

    def land(self, reason: str) -> None:
        self.core.land(reason)

    def wait_landed(self, stop: threading.Event | None = None, linger_s: float = 1.0) -> None:
        """Block until a land command went out (then ``linger_s`` more), or ``stop`` is set."""
        while not self.loop.landed and not (stop is not None and stop.is_set()):
            time.sleep(0.05)
        time.sleep(linger_s)

    def close(self) -> None:
        self.core.stop()
        self.link.close()


class _ResetThenTakeoff:
    """The link as a command sink, with an optional reset right before the takeoff."""

    #: pause between the reset and the takeoff, s (the drone needs a moment to clear it).
    RESET_PAUSE_S = 0.5

    def __init__(self, link: Ros1Link, reset_first: bool) -> None:
        self.link = link
        self.reset_first = reset_first

    def velocity(self, velocity: Velocity) -> None:
        self.link.velocity(velocity)

    def takeoff(self) -> None:
        if self.reset_first:
            self.link.reset()
            time.sleep(self.RESET_PAUSE_S)
        self.link.takeoff()

    def land(self) -> None:
        self.link.land()
