"""The ROS 2 node (rclpy): camera images in, ``geometry_msgs/Twist`` out.

    image topic (sensor_msgs/Image or CompressedImage, sensor-data QoS, depth 1)
        -> AvoidanceCore (latest frame, pipeline in a worker thread, fail-safe)
        -> cmd topic (geometry_msgs/Twist: body FLU, m/s and rad/s, clamped), at
           safety.command_rate_hz
        -> obstacles topic (std_msgs/String: the FrameResult JSON of every processed frame,
           the frames.jsonl record)
        -> takeoff / land topics (std_msgs/Empty)

Every node owns its own rclpy context and executor thread, so several can live in one process
(a test, ``looming fly --vehicle ros2``). Discovery follows the usual environment variables
(``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_LOCALHOST_ONLY``).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from looming.config import Config, Mode, Ros2Config
from looming.errors import LoomingError
from looming.ros.core import AvoidanceCore, CommandLoop
from looming.sources.ros_image import decode_compressed, decode_image, stamp_to_s
from looming.types import FrameResult, Velocity

log = logging.getLogger(__name__)

#: depth of the image subscription: only the newest frame matters.
IMAGE_QUEUE_DEPTH = 1


def _rclpy() -> Any:
    try:
        import rclpy
    except ImportError:
        raise LoomingError(
            "the ROS 2 node needs rclpy, which this Python cannot import: run "
            "bash scripts/install-ros2.sh and use .venv-ros2/bin/looming (rclpy from pip, "
            "pip install 'looming[ros2]', wants a venv of its own), or source a ROS 2 installation"
        ) from None
    return rclpy


def image_qos() -> Any:
    """Sensor-data QoS (best effort, volatile) keeping only the newest frame. A best-effort
    subscription receives from reliable and best-effort camera drivers alike."""
    _rclpy()
    import rclpy.qos as qos

    return qos.QoSProfile(
        history=qos.HistoryPolicy.KEEP_LAST, depth=IMAGE_QUEUE_DEPTH,
        reliability=qos.ReliabilityPolicy.BEST_EFFORT, durability=qos.DurabilityPolicy.VOLATILE,
    )


def image_from_msg(msg: Any, compressed: bool) -> np.ndarray:
    """BGR or grey ``uint8`` pixels of a ``sensor_msgs/Image`` / ``CompressedImage``."""
    if compressed:
        return decode_compressed(bytes(msg.data))
    return decode_image(msg.encoding, msg.height, msg.width, msg.step, msg.data,
                        bool(msg.is_bigendian))


class Ros2Link:
    """An rclpy node with looming's publishers, and optionally an image subscription.

    Args:
        cfg: topics and node name (``Config().ros2``); an empty topic name disables it.
        on_image: ``on_image(image, stamp_s)`` called from the executor thread for each image of
            ``cfg.image_topic``; ``None``: no image subscription.
        namespace: ROS namespace of the node (relative topic names resolve under it).
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
    """

    def __init__(self, cfg: Ros2Config | None = None,
                 on_image: Callable[[np.ndarray, float], None] | None = None,
                 namespace: str | None = None, domain_id: int | None = None) -> None:
        cfg = cfg or Ros2Config()
        self.cfg = cfg
        self.node_name = cfg.node_name
        self.cmd_topic = cfg.cmd_topic
        self.takeoff_topic = cfg.takeoff_topic
        self.land_topic = cfg.land_topic
        self.emergency_topic = cfg.emergency_topic
        self.obstacles_topic = cfg.obstacles_topic
        self.image_topic = cfg.image_topic
        self.on_image = on_image
        self.compressed = cfg.compressed
        self.namespace = namespace
        self.domain_id = domain_id
        self.node: Any = None
        self._context: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._pubs: dict[str, Any] = {}
        self.images = 0
        self.bad_images = 0
        self.last_image_s: float | None = None

    def open(self) -> None:
        rclpy = _rclpy()
        from geometry_msgs.msg import Twist
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import CompressedImage, Image
        from std_msgs.msg import Empty, String

        self._Twist, self._Empty, self._String = Twist, Empty, String
        self._context = rclpy.Context()
        try:
            rclpy.init(context=self._context, domain_id=self.domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node(self.node_name, context=self._context,
                                          namespace=self.namespace or None)
        except Exception as exc:
            raise LoomingError(f"cannot start the ROS 2 node '{self.node_name}': {exc}") from None
        try:
            self._pubs["cmd"] = self.node.create_publisher(Twist, self.cmd_topic, 10)
            for key, topic in (("takeoff", self.takeoff_topic), ("land", self.land_topic),
                               ("emergency", self.emergency_topic)):
                if topic:
                    self._pubs[key] = self.node.create_publisher(Empty, topic, 10)
            if self.obstacles_topic:
                self._pubs["obstacles"] = self.node.create_publisher(String, self.obstacles_topic, 10)
            if self.image_topic and self.on_image is not None:
                msg_type = CompressedImage if self.compressed else Image
                self.node.create_subscription(msg_type, self.image_topic, self._image_cb, image_qos())
        except Exception as exc:  # rclpy's invalid-name errors name the bad topic
            self.node.destroy_node()
            self._context.try_shutdown()
            self._context = None
            raise LoomingError(f"cannot set up the ROS 2 node '{self.node_name}': {exc}") from None
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=f"rclpy-{self.node_name}",
                                        daemon=True)
        self._thread.start()
        log.info("ROS 2 node %s: %s -> %s", self.node_name, self.image_topic, self.cmd_topic)

    def _spin(self) -> None:
        try:
            while not self._stopping.is_set() and self._context.ok():
                self._executor.spin_once(timeout_sec=0.1)
        except Exception as exc:  # shutdown races end the spin
            if self._context is not None and self._context.ok():
                log.exception("the ROS 2 executor stopped: %s", exc)

    def _image_cb(self, msg: Any) -> None:
        try:
            image = image_from_msg(msg, self.compressed)
        except LoomingError as exc:
            self.bad_images += 1
            log.warning("dropping an image from %s: %s", self.image_topic, exc)
            return
        stamp = stamp_to_s(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if stamp == 0.0:  # an unstamped driver: use the node's clock
            stamp = self.node.get_clock().now().nanoseconds / 1e9
        self.images += 1
        self.last_image_s = time.monotonic()
        if self.on_image is not None:
            self.on_image(image, stamp)

    def add_timer(self, period_s: float, callback: Callable[[], object]) -> None:
        """Call ``callback`` every ``period_s`` seconds from the executor thread."""
        self.node.create_timer(period_s, callback)

    # -- publishing ------------------------------------------------------------------------------
    def velocity(self, velocity: Velocity) -> None:
        """Send a body velocity (m/s, rad/s), clamped to the ``ros2`` limits."""
        c = self.cfg
        velocity = velocity.clamped(c.max_speed_mps, c.max_vz_mps, c.max_yaw_rate_radps)
        msg = self._Twist()
        msg.linear.x, msg.linear.y, msg.linear.z = (velocity.vx_mps, velocity.vy_mps,
                                                    velocity.vz_mps)
        msg.angular.z = velocity.yaw_rate_radps
        self._pubs["cmd"].publish(msg)

    def takeoff(self) -> None:
        if "takeoff" in self._pubs:
            self._pubs["takeoff"].publish(self._Empty())

    def land(self) -> None:
        if "land" in self._pubs:
            self._pubs["land"].publish(self._Empty())

    def emergency(self) -> None:
        if "emergency" in self._pubs:
            self._pubs["emergency"].publish(self._Empty())

    def obstacles(self, result: FrameResult) -> None:
        if "obstacles" in self._pubs:
            self._pubs["obstacles"].publish(self._String(data=json.dumps(result.to_json())))

    def cmd_subscribers(self) -> int:
        """Subscribers on the cmd topic (the vehicle's driver, when it runs)."""
        return int(self._pubs["cmd"].get_subscription_count()) if "cmd" in self._pubs else 0

    def close(self) -> None:
        context = self._context
        if context is None or self._stopping.is_set():
            return
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        try:
            if self._executor is not None:
                self._executor.shutdown(timeout_sec=1.0)
            if self.node is not None:
                self.node.destroy_node()
        finally:
            if context.ok():
                context.try_shutdown()


class Ros2Node:
    """The looming avoidance node for ROS 2.

    Args:
        config: looming configuration (``ros2`` topics; ``safety`` and ``decision`` limits).
        mode: pipeline mode.
        takeoff: publish a takeoff when the first frame arrives.
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
    """

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED,
                 takeoff: bool = False, domain_id: int | None = None) -> None:
        config = (config or Config()).validate()
        self.core = AvoidanceCore(config, mode)
        self.link = Ros2Link(config.ros2, on_image=self.core.put, domain_id=domain_id)
        self.core.on_result = self.link.obstacles
        self.loop = CommandLoop(self.core, self.link, takeoff=takeoff)

    def start(self) -> None:
        self.core.start()
        self.link.open()
        self.link.add_timer(1.0 / self.core.config.safety.command_rate_hz, self.loop.tick)

    def land(self, reason: str) -> None:
        self.core.land(reason)

    def wait_landed(self, stop: threading.Event | None = None, linger_s: float = 1.0) -> None:
        """Block until a land command went out (then ``linger_s`` more, so it is repeated and the
        zero velocity keeps flowing), or until ``stop`` is set."""
        while not self.loop.landed and not (stop is not None and stop.is_set()):
            time.sleep(0.05)
        time.sleep(linger_s)

    def close(self) -> None:
        self.core.stop()
        self.link.close()
