"""The ROS 2 middleware (rclpy): camera images in, ``geometry_msgs/Twist`` out.

    image topic (sensor_msgs/Image or CompressedImage, sensor-data QoS, depth 1)
        -> the flight loop (latest frame, pipeline, fail-safe: looming.flight.loop)
        -> cmd topic (geometry_msgs/Twist: body FLU, m/s and rad/s, clamped), at
           safety.command_rate_hz
        -> obstacles topic (std_msgs/String: the FrameResult JSON of every processed frame,
           the frames.jsonl record)
        -> takeoff / land topics (std_msgs/Empty)

Every node owns its own rclpy context and executor thread, so several can live in one process
(a test, ``looming fly --vehicle ros2``). Discovery follows the usual environment variables
(``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_LOCALHOST_ONLY``). Imported when
a :class:`~looming.vehicles.ros.ros2.Ros2Vehicle` is made, not before: rclpy itself only when the
link opens.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from looming.errors import LoomingError
from looming.sources.ros_image import decode_compressed, decode_image, stamp_to_s
from looming.types import Velocity
from looming.vehicles.ros.base import RosLink
from looming.vehicles.ros.ros2 import Ros2Config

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


class Ros2Link(RosLink):
    """An rclpy node with looming's publishers, and optionally an image subscription.

    Args:
        cfg: topics and node name (``Config().ros2``); an empty topic name disables it.
        on_image: ``on_image(image, stamp_s)`` called from the executor thread for each image of
            ``cfg.image_topic``; ``None``: no image subscription.
        namespace: ROS namespace of the node (relative topic names resolve under it).
        domain_id: ROS domain, default from ``ROS_DOMAIN_ID``.
        on_imu: ``on_imu(stamp_s, (x, y, z, w))`` for each orientation on ``cfg.imu_topic``
            (sensor-data QoS).
    """

    def __init__(self, cfg: Ros2Config | None = None,
                 on_image: Callable[[np.ndarray, float], None] | None = None,
                 namespace: str | None = None, domain_id: int | None = None,
                 on_imu: Callable[[float, tuple[float, float, float, float]], None] | None = None
                 ) -> None:
        cfg = cfg or Ros2Config()
        super().__init__({"cmd": cfg.cmd_topic, "takeoff": cfg.takeoff_topic,
                          "land": cfg.land_topic, "emergency": cfg.emergency_topic,
                          "obstacles": cfg.obstacles_topic},
                         cfg.image_topic, cfg.compressed, on_image, cfg.imu_topic, on_imu)
        self.cfg = cfg
        self.node_name = cfg.node_name
        self.namespace = namespace
        self.domain_id = domain_id
        self.node: Any = None
        self._context: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()

    def open(self) -> None:
        rclpy = _rclpy()
        from geometry_msgs.msg import Twist
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import CompressedImage, Image, Imu
        from std_msgs.msg import Empty, String

        self.Twist, self.Empty, self.String = Twist, Empty, String
        self._context = rclpy.Context()
        try:
            rclpy.init(context=self._context, domain_id=self.domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node(self.node_name, context=self._context,
                                          namespace=self.namespace or None)
        except Exception as exc:
            raise LoomingError(f"cannot start the ROS 2 node '{self.node_name}': {exc}") from None
        types = {"cmd": Twist, "obstacles": String}
        try:
            for key, topic in self.topics.items():
                if topic:
                    self.publishers[key] = self.node.create_publisher(types.get(key, Empty),
                                                                      topic, 10)
            if self.image_topic and self.on_image is not None:
                msg_type = CompressedImage if self.compressed else Image
                self.node.create_subscription(msg_type, self.image_topic, self._image_cb, image_qos())
            if self.imu_topic and self.on_imu is not None:
                self.node.create_subscription(Imu, self.imu_topic, self._imu_cb, image_qos())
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
        log.info("ROS 2 node %s: %s -> %s", self.node_name, self.image_topic, self.topics["cmd"])

    def _spin(self) -> None:
        try:
            while not self._stopping.is_set() and self._context.ok():
                self._executor.spin_once(timeout_sec=0.1)
        except Exception as exc:  # shutdown races end the spin
            if self._context is not None and self._context.ok():
                log.exception("the ROS 2 executor stopped: %s", exc)

    def _image_cb(self, msg: Any) -> None:
        self._image(lambda: image_from_msg(msg, self.compressed),
                    stamp_to_s(msg.header.stamp.sec, msg.header.stamp.nanosec),
                    lambda: self.node.get_clock().now().nanoseconds / 1e9)

    def _imu_cb(self, msg: Any) -> None:
        o = msg.orientation
        self._imu(stamp_to_s(msg.header.stamp.sec, msg.header.stamp.nanosec),
                  (o.x, o.y, o.z, o.w), msg.orientation_covariance[0] != -1.0,
                  lambda: self.node.get_clock().now().nanoseconds / 1e9)

    # -- publishing ------------------------------------------------------------------------------
    def twist_of(self, velocity: Velocity) -> tuple[float, float, float, float]:
        """Body FLU m/s and rad/s, clamped to the ``ros2`` limits."""
        c = self.cfg
        v = velocity.clamped(c.max_speed_mps, c.max_vz_mps, c.max_yaw_rate_radps)
        return (v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps)

    def cmd_subscribers(self) -> int:
        cmd = self.publishers.get("cmd")
        return int(cmd.get_subscription_count()) if cmd is not None else 0

    def cmd_topic_name(self) -> str:
        return str(self.node.resolve_topic_name(self.cfg.cmd_topic)) if self.node else \
            self.cfg.cmd_topic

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

