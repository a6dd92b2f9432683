"""The ROS 2 node with real rclpy on 127.0.0.1: the bottle clip played as a topic.

Run in the ROS 2 environment:  bash scripts/install-ros2.sh
                               .venv-ros2/bin/python -m pytest tests/ros -m ros2
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from looming.sources.base import Frame
from looming.sources.ros_image import encode_image

from .rosutil import MODE, ROS_DOMAIN_ID, ros2_env

pytestmark = pytest.mark.ros2

rclpy = pytest.importorskip(
    "rclpy", reason="rclpy is not installed here: run bash scripts/install-ros2.sh, then "
    ".venv-ros2/bin/python -m pytest tests/ros -m ros2",
)

from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Image, Imu  # noqa: E402
from std_msgs.msg import Empty, String  # noqa: E402

# The camera sends mono8: a 320x568 bgr8 frame (545 kB) overflows the default UDP receive buffer
# (net.core.rmem_default, 208 kB here), so best-effort DDS loses most of them; mono8 (182 kB) fits.
NS = "/looming_test"
T0_S = 1000.0           # stamp of frame 0
LAND_AFTER_S = 1.0      # fail-safe: land after a 1 s fault (the default 3 s makes the test slow)
STALE_AFTER_S = 0.3     # the default
RESULT_WAIT_S = 0.25    # lockstep: wait this long for a frame's result, then send the next anyway
                        # (shorter than STALE_AFTER_S, so a lost message never starves the node)


class Peer:
    """The test's own rclpy node: a camera publisher, and subscribers recording what the looming
    node sends (receive time, message)."""

    def __init__(self) -> None:
        os.environ.update(ros2_env())
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(ROS_DOMAIN_ID))
        self.node = rclpy.create_node("looming_test_peer", context=self.context)
        self.camera = self.node.create_publisher(Image, f"{NS}/camera", qos_profile_sensor_data)
        self.lock = threading.Lock()
        self.twists: list[tuple[float, Twist]] = []
        self.results: dict[float, dict] = {}
        self.takeoffs: list[float] = []
        self.lands: list[float] = []
        self.result_cond = threading.Condition(self.lock)
        self.node.create_subscription(Twist, f"{NS}/cmd_vel", self._on_twist, 50)
        self.node.create_subscription(String, f"{NS}/obstacles", self._on_result, 50)
        self.node.create_subscription(Empty, f"{NS}/takeoff",
                                      lambda _m: self._stamp(self.takeoffs), 10)
        self.node.create_subscription(Empty, f"{NS}/land", lambda _m: self._stamp(self.lands), 10)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self.stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _stamp(self, bucket: list) -> None:
        with self.lock:
            bucket.append(time.monotonic())

    def _on_twist(self, msg: Twist) -> None:
        with self.lock:
            self.twists.append((time.monotonic(), msg))

    def _on_result(self, msg: String) -> None:
        record = json.loads(msg.data)
        with self.result_cond:
            self.results[round(record["t_s"] - T0_S, 4)] = record
            self.result_cond.notify_all()

    def publish(self, frame, t0_s: float = T0_S) -> None:
        msg = Image()
        t_ns = int(round((t0_s + frame.t_s) * 1e9))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        msg.header.frame_id = "camera"
        encoding, msg.height, msg.width, msg.step, data = encode_image(frame.image)
        msg.encoding = encoding
        msg.data = data
        self.camera.publish(msg)

    def wait_result(self, t_s: float, timeout_s: float) -> dict | None:
        key = round(t_s, 4)
        with self.result_cond:
            self.result_cond.wait_for(lambda: key in self.results, timeout=timeout_s)
            return self.results.get(key)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=2)
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture(scope="module")
def flight(grey_frames, tmp_path_factory):
    """Run ``looming ros2`` as its own process, play the clip to it frame by frame (each frame
    published once its predecessor's result came back), then stop the camera."""
    log_path = tmp_path_factory.mktemp("ros2") / "node.log"
    cmd = [sys.executable, "-m", "looming", "-v", "ros2", "--image-topic", f"{NS}/camera",
           "--cmd-topic", f"{NS}/cmd_vel", "--takeoff-topic", f"{NS}/takeoff",
           "--land-topic", f"{NS}/land", "--obstacles-topic", f"{NS}/obstacles", "--takeoff",
           "--mode", MODE, "--set", f"safety.land_after_s={LAND_AFTER_S}",
           "--set", f"safety.stale_after_s={STALE_AFTER_S}"]
    peer = Peer()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=ros2_env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (
            peer.camera.get_subscription_count() == 0
            or peer.node.count_publishers(f"{NS}/cmd_vel") == 0
            or peer.node.count_publishers(f"{NS}/obstacles") == 0
        ):
            assert proc.poll() is None, log_path.read_text()
            time.sleep(0.1)
        assert peer.camera.get_subscription_count() > 0, "the node never subscribed to the camera"
        # Warm up until the node answers (best-effort messages sent before discovery settles are
        # lost), with small frames: the size change resets the pipeline at the clip's first frame.
        small = Frame(grey_frames[0].image[::8, ::8].copy(), 0.0, 0)
        for k in range(100):
            peer.publish(Frame(small.image, k / 30.0, k), t0_s=T0_S - 10.0)
            if peer.wait_result(k / 30.0 - 10.0, RESULT_WAIT_S) is not None:
                break
        else:
            pytest.fail("the node never answered a frame:\n" + log_path.read_text())
        sent: list[tuple[float, float]] = []  # (monotonic time, frame t_s)
        for frame in grey_frames:
            sent.append((time.monotonic(), frame.t_s))
            peer.publish(frame)
            peer.wait_result(frame.t_s, RESULT_WAIT_S)
        end_s = time.monotonic()
        proc.wait(timeout=30)  # the fail-safe lands and the node exits
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
        time.sleep(0.3)
        peer.close()
    lost = [f.index for f in grey_frames if round(f.t_s, 4) not in peer.results]
    return {"peer": peer, "sent": sent, "lost": lost, "end_s": end_s, "returncode": proc.returncode,
            "log": log_path.read_text()}


def test_node_runs_the_pipeline_on_the_topic(flight, grey_decisions):
    peer, lost = flight["peer"], flight["lost"]
    assert len(lost) <= len(grey_decisions) // 20, (
        f"{len(lost)} frames got no result: {lost}\n" + flight["log"][-3000:])
    got = [peer.results.get(round(d["t_s"], 4)) for d in grey_decisions]
    if not lost:  # frame for frame, the node decides what the library decides on the file
        assert [g["command"] for g in got] == [d["command"] for d in grey_decisions]
    commands = [g["command"] for g in got if g is not None]
    assert commands[0] == "forward"


def test_node_steers_away_as_the_bottle_approaches(flight, grey_decisions):
    peer, sent = flight["peer"], flight["sent"]
    n = len(sent)
    start_s = sent[2 * n // 3][0]  # the last third: the bottle fills the view
    late = [m for t, m in peer.twists if start_s <= t <= flight["end_s"]]
    assert late, "no Twist received during the approach"
    away = [m for m in late if abs(m.linear.y) >= 0.1 or (m.linear.x == 0 and m.linear.y == 0)]
    assert len(away) >= len(late) // 2, (
        f"only {len(away)} of {len(late)} Twists during the approach steer away or stop")
    # the lateral sign follows the decision: left is +y (FLU)
    late_cmds = {r["command"] for t, r in peer.results.items() if t >= sent[2 * n // 3][1]}
    assert late_cmds & {"left", "right", "stop"}


def test_twists_respect_the_limits_and_units(flight):
    from looming.config import Config

    d = Config().decision
    for _, m in flight["peer"].twists:
        assert math.hypot(m.linear.x, m.linear.y) <= d.max_speed_mps + 1e-6
        assert abs(m.linear.z) <= d.max_vz_mps + 1e-6
        assert abs(m.angular.z) <= d.max_yaw_rate_radps + 1e-6
    forward = [m.linear.x for _, m in flight["peer"].twists if m.linear.x > 0]
    assert forward and max(forward) == pytest.approx(Config().decision.cruise_mps, abs=1e-6)


def test_stale_camera_gives_hover_then_land_never_forward(flight):
    peer, end_s = flight["peer"], flight["end_s"]
    after = [(t, m) for t, m in peer.twists if t > end_s]
    zero = [i for i, (_, m) in enumerate(after) if m.linear.x == 0 and m.linear.y == 0
            and m.linear.z == 0 and m.angular.z == 0]
    assert zero, "no hover after the camera stopped"
    first_zero = zero[0]
    moving = [m for _, m in after[first_zero:] if (m.linear.x, m.linear.y) != (0.0, 0.0)]
    assert not moving, "the node moved again on stale frames"
    assert peer.lands and peer.lands[0] > end_s, "no land command after the camera stopped"
    assert peer.takeoffs and peer.takeoffs[0] < end_s, "no takeoff on the first frame"
    assert flight["returncode"] == 1, flight["log"]  # a fail-safe landing is not a success
    assert "landed" in flight["log"]


def test_vehicle_adapter_speaks_to_a_ros2_driver(grey_frames):
    """``Ros2Vehicle`` against a plain rclpy "driver": commands arrive clamped, the camera topic
    is its video source, its IMU's orientation the attitude at a frame's stamp, and without a
    driver connect fails with one sentence."""
    from looming.errors import LoomingError
    from looming.types import Velocity
    from looming.vehicles.ros.ros2 import Ros2Config, Ros2Vehicle

    cfg = Ros2Config(image_topic="camera", cmd_topic="cmd_vel", takeoff_topic="takeoff",
                     land_topic="land", emergency_topic="emergency", node_name="looming_vehicle",
                     imu_topic="imu")
    os.environ.update(ros2_env())
    lonely = Ros2Vehicle("/nobody", cfg, domain_id=int(ROS_DOMAIN_ID), connect_timeout_s=0.5)
    with pytest.raises(LoomingError, match="no ROS 2 driver subscribes to /nobody/cmd_vel"):
        lonely.connect()

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ROS_DOMAIN_ID))
    driver = rclpy.create_node("fake_driver", namespace="/drone1", context=context)
    got: dict[str, list] = {"cmd_vel": [], "takeoff": [], "land": [], "emergency": []}
    driver.create_subscription(Twist, "cmd_vel", got["cmd_vel"].append, 10)
    for name in ("takeoff", "land", "emergency"):
        driver.create_subscription(Empty, name, got[name].append, 10)
    camera = driver.create_publisher(Image, "camera", qos_profile_sensor_data)
    imu = driver.create_publisher(Imu, "imu", qos_profile_sensor_data)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(driver)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)], daemon=True)
    spinner.start()
    vehicle = Ros2Vehicle("/drone1", cfg, domain_id=int(ROS_DOMAIN_ID))
    try:
        vehicle.connect()
        assert vehicle.state().link_ok
        source = vehicle.video_source()
        assert source is not None and source.live

        def until(cond, what):
            deadline = time.monotonic() + 10
            while not cond():
                assert time.monotonic() < deadline, f"timed out waiting for {what}"
                time.sleep(0.02)

        until(lambda: camera.get_subscription_count() > 0, "the camera subscription")
        vehicle.takeoff()
        vehicle.send_velocity(Velocity(3.0, 4.0, -2.0, 5.0))  # beyond every ros2.max_* limit
        until(lambda: got["takeoff"] and got["cmd_vel"], "takeoff and cmd_vel")
        m = got["cmd_vel"][-1]
        assert math.hypot(m.linear.x, m.linear.y) == pytest.approx(cfg.max_speed_mps)
        assert m.linear.y / m.linear.x == pytest.approx(4.0 / 3.0)  # direction kept
        assert (m.linear.z, m.angular.z) == (-cfg.max_vz_mps, cfg.max_yaw_rate_radps)
        frame = grey_frames[10]
        msg = Image()
        msg.header.stamp.sec, msg.header.stamp.nanosec = 42, 500_000_000
        msg.encoding, msg.height, msg.width, msg.step, msg.data = encode_image(frame.image)
        for _ in range(50):  # best effort: resend until one arrives
            camera.publish(msg)
            f = source.latest.get(timeout_s=0.1)
            if f is not None:
                break
        assert f is not None and f.t_s == pytest.approx(42.5)
        assert np.array_equal(f.image, frame.image)
        # the IMU turning left 0.1 -> 0.3 rad around the frame's stamp (ENU, REP 103); a
        # message that says it has no orientation is no sample
        until(lambda: imu.get_subscription_count() > 0, "the IMU subscription")
        for k, (stamp_ns, yaw, known) in enumerate(((450_000_000, 0.1, True),
                                                    (500_000_000, 2.0, False),
                                                    (550_000_000, 0.3, True))):
            m_imu = Imu()
            m_imu.header.stamp.sec, m_imu.header.stamp.nanosec = 42, stamp_ns
            m_imu.orientation.z, m_imu.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            if not known:
                m_imu.orientation_covariance[0] = -1.0
            for _ in range(50):  # best effort: resend until it arrives
                imu.publish(m_imu)
                time.sleep(0.02)
                if vehicle.link.imus > k:
                    break
        until(lambda: len(vehicle.attitudes) == 2, "the IMU samples")
        att = vehicle.attitude_at(f.t_s)
        assert att is not None and att.yaw_rad == pytest.approx(0.2)
        assert (att.pitch_rad, att.roll_rad) == pytest.approx((0.0, 0.0))
        assert vehicle.attitude_at(42.5 + 0.3) is None  # no sample near it
        vehicle.land()
        vehicle.emergency_stop()
        until(lambda: got["land"] and got["emergency"], "land and emergency")
        assert not vehicle.state().flying
    finally:
        vehicle.close()
        stop.set()
        spinner.join(timeout=2)
        executor.shutdown(timeout_sec=1)
        driver.destroy_node()
        context.try_shutdown()


def test_looming_fly_with_the_ros2_vehicle(grey_frames, tmp_path):
    """``fly("ros2", ...)`` (what ``looming fly --vehicle ros2`` runs) against a plain rclpy
    driver streaming the clip at 30 fps: it takes off, steers away, and lands when the camera
    stops."""
    from looming.config import Config
    from looming.fly import fly

    os.environ.update(ros2_env())
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ROS_DOMAIN_ID))
    driver = rclpy.create_node("fly_driver", namespace="/drone2", context=context)
    got: dict[str, list] = {"cmd_vel": [], "takeoff": [], "land": []}
    driver.create_subscription(Twist, "cmd_vel", got["cmd_vel"].append, 100)
    for name in ("takeoff", "land"):
        driver.create_subscription(Empty, name, got[name].append, 10)
    camera = driver.create_publisher(Image, "camera", qos_profile_sensor_data)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(driver)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)], daemon=True)
    spinner.start()

    def stream() -> None:
        while camera.get_subscription_count() == 0 and not stop.is_set():
            time.sleep(0.05)
        time.sleep(0.5)
        for frame in grey_frames:
            msg = Image()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                int(round((T0_S + frame.t_s) * 1e9)), 1_000_000_000)
            msg.encoding, msg.height, msg.width, msg.step, msg.data = encode_image(frame.image)
            camera.publish(msg)
            time.sleep(1 / 30)

    streamer = threading.Thread(target=stream, daemon=True)
    streamer.start()
    cfg = Config()
    cfg.ros2.image_topic, cfg.ros2.node_name = "camera", "looming_fly"
    cfg.safety.land_after_s = LAND_AFTER_S
    try:
        summary = fly("ros2", "/drone2", None, tmp_path / "flight", cfg, MODE,
                      handle_signals=False)
    finally:
        stop.set()
        streamer.join(timeout=10)
        spinner.join(timeout=2)
        executor.shutdown(timeout_sec=1)
        driver.destroy_node()
        context.try_shutdown()
    assert summary["processed"] >= len(grey_frames) // 2, summary
    assert got["takeoff"] and got["land"]
    assert any(abs(m.linear.y) >= 0.1 for m in got["cmd_vel"]), "never steered"
    assert (got["cmd_vel"][-1].linear.x, got["cmd_vel"][-1].linear.y) == (0.0, 0.0)
