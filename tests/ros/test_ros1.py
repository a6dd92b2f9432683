"""The ROS 1 node with real rospy and a rosmaster on 127.0.0.1 (port 17311), as ardrone_autonomy
would see it: the bottle clip on /ardrone/front/image_raw, fractions on /cmd_vel.

Run in the ROS 1 environment:  bash scripts/install-ros1.sh
                               .venv-ros1/bin/python -m pytest tests/ros -m ros1
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from looming.config import Config
from looming.types import Velocity
from looming.vehicles.ardrone import tilt_fractions
from looming.vehicles.ros.ros1 import Ros1Config

from .rosutil import MODE, ROS1_MASTER_PORT

pytestmark = pytest.mark.ros1

rospy = pytest.importorskip(
    "rospy", reason="rospy is not installed here: run bash scripts/install-ros1.sh, then "
    ".venv-ros1/bin/python -m pytest tests/ros -m ros1",
)
if shutil.which("rosmaster") is None:
    pytest.skip("rosmaster is not installed: bash scripts/install-ros1.sh", allow_module_level=True)

import rosgraph  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from sensor_msgs.msg import Image, Imu  # noqa: E402
from std_msgs.msg import Empty, String  # noqa: E402

MASTER_URI = f"http://127.0.0.1:{ROS1_MASTER_PORT}"
T0_S = 1000.0
LAND_AFTER_S = 1.0
STALE_AFTER_S = 0.3
RESULT_WAIT_S = 0.25


def ros1_env(log_dir) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_MASTER_URI=MASTER_URI, ROS_IP="127.0.0.1", ROS_LOG_DIR=str(log_dir),
               ROS_HOME=str(log_dir))
    env.pop("ROS_HOSTNAME", None)
    return env


@pytest.fixture(scope="module")
def master(tmp_path_factory):
    log_dir = tmp_path_factory.mktemp("ros1")
    env = ros1_env(log_dir)
    os.environ.update(env)
    if rosgraph.is_master_online(MASTER_URI):
        pytest.fail(f"a ROS master already runs at {MASTER_URI}; stop it first")
    proc = subprocess.Popen(["rosmaster", "--core", "-p", str(ROS1_MASTER_PORT)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 20
        while not rosgraph.is_master_online(MASTER_URI):
            assert proc.poll() is None, "rosmaster exited"
            assert time.monotonic() < deadline, "rosmaster did not come up"
            time.sleep(0.1)
        yield log_dir
    finally:
        proc.terminate()
        proc.wait(timeout=10)


class Peer:
    """The test's rospy node: the drone driver's side (camera out; cmd_vel, takeoff, land in)."""

    def __init__(self) -> None:
        rospy.init_node("looming_test_peer", disable_signals=True)
        self.camera = rospy.Publisher("/ardrone/front/image_raw", Image, queue_size=1)
        self.cond = threading.Condition()
        self.twists: list[tuple[float, Twist]] = []
        self.results: dict[float, dict] = {}
        self.takeoffs: list[float] = []
        self.lands: list[float] = []
        self.subs = [
            rospy.Subscriber("/cmd_vel", Twist, self._on_twist, queue_size=100),
            rospy.Subscriber("/looming/obstacles", String, self._on_result, queue_size=100),
            rospy.Subscriber("/ardrone/takeoff", Empty, lambda _m: self._stamp(self.takeoffs)),
            rospy.Subscriber("/ardrone/land", Empty, lambda _m: self._stamp(self.lands)),
        ]

    def _stamp(self, bucket: list) -> None:
        with self.cond:
            bucket.append(time.monotonic())

    def _on_twist(self, msg: Twist) -> None:
        with self.cond:
            self.twists.append((time.monotonic(), msg))

    def _on_result(self, msg: String) -> None:
        record = json.loads(msg.data)
        with self.cond:
            self.results[round(record["t_s"] - T0_S, 4)] = record
            self.cond.notify_all()

    def publish(self, frame, t0_s: float = T0_S) -> None:
        msg = Image()
        msg.header.stamp = rospy.Time.from_sec(0)
        t_ns = int(round((t0_s + frame.t_s) * 1e9))
        msg.header.stamp.secs, msg.header.stamp.nsecs = divmod(t_ns, 1_000_000_000)
        msg.header.frame_id = "ardrone_base_frontcam"
        msg.height, msg.width = frame.image.shape[:2]
        msg.encoding, msg.step = "rgb8", 3 * msg.width  # ardrone_autonomy sends rgb8
        msg.data = frame.image[:, :, ::-1].tobytes()
        self.camera.publish(msg)

    def wait_result(self, t_s: float, timeout_s: float) -> dict | None:
        key = round(t_s, 4)
        with self.cond:
            self.cond.wait_for(lambda: key in self.results, timeout=timeout_s)
            return self.results.get(key)


@pytest.fixture(scope="module")
def flight(master, bottle_frames):
    log_path = master / "node.log"
    cmd = [sys.executable, "-m", "looming", "-v", "ros1", "--takeoff", "--mode", MODE,
           "--set", f"safety.land_after_s={LAND_AFTER_S}",
           "--set", f"safety.stale_after_s={STALE_AFTER_S}"]
    peer = Peer()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=ros1_env(master), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while peer.camera.get_num_connections() == 0 or any(
            s.get_num_connections() == 0 for s in peer.subs[:2]
        ):
            assert proc.poll() is None, log_path.read_text()
            assert time.monotonic() < deadline, "the node never connected:\n" + log_path.read_text()
            time.sleep(0.1)
        # Warm up with small frames until the node answers (the size change then resets the
        # pipeline at the clip's first frame).
        from looming.sources.base import Frame

        small = bottle_frames[0].image[::8, ::8].copy()
        for k in range(100):
            peer.publish(Frame(small, k / 30.0, k), t0_s=T0_S - 10.0)
            if peer.wait_result(k / 30.0 - 10.0, RESULT_WAIT_S) is not None:
                break
        else:
            pytest.fail("the node never answered a frame:\n" + log_path.read_text())
        sent = []
        for frame in bottle_frames:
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
        for s in peer.subs:
            s.unregister()
        peer.camera.unregister()
    lost = [f.index for f in bottle_frames if round(f.t_s, 4) not in peer.results]
    return {"peer": peer, "sent": sent, "lost": lost, "end_s": end_s,
            "returncode": proc.returncode, "log": log_path.read_text()}


def test_node_runs_the_pipeline_on_the_ardrone_camera(flight, bottle_decisions):
    peer, lost = flight["peer"], flight["lost"]
    assert len(lost) <= len(bottle_decisions) // 20, (
        f"{len(lost)} frames got no result: {lost}\n" + flight["log"][-3000:])
    if not lost:  # rgb8 from the "drone" is decided on as the BGR video file
        got = [peer.results[round(d["t_s"], 4)]["command"] for d in bottle_decisions]
        assert got == [d["command"] for d in bottle_decisions]


def test_cmd_vel_is_fractions_mapped_from_the_decision(flight):
    d = Config().decision
    fractions = [(m.linear.x, m.linear.y, m.linear.z, m.angular.z) for _, m in flight["peer"].twists]
    assert all(-1.0 <= v <= 1.0 for f in fractions for v in f)
    cruise = tilt_fractions(Velocity(d.cruise_mps), Config().ardrone)
    assert cruise == (0.5, 0.0, 0.0, 0.0)  # 1 m/s cruise at a 2 m/s full tilt: half tilt
    assert cruise in fractions


def test_node_steers_away_as_the_bottle_approaches(flight):
    peer, sent = flight["peer"], flight["sent"]
    n = len(sent)
    start_s = sent[2 * n // 3][0]
    late = [m for t, m in peer.twists if start_s <= t <= flight["end_s"]]
    assert late, "no /cmd_vel during the approach"
    away = [m for m in late if abs(m.linear.y) >= 0.05 or (m.linear.x == 0 and m.linear.y == 0)]
    assert len(away) >= len(late) // 2, (
        f"only {len(away)} of {len(late)} /cmd_vel messages steer away or stop")


def test_stale_camera_gives_hover_then_land_never_forward(flight):
    peer, end_s = flight["peer"], flight["end_s"]
    after = [m for t, m in peer.twists if t > end_s]
    zero = [i for i, m in enumerate(after) if (m.linear.x, m.linear.y, m.linear.z, m.angular.z)
            == (0.0, 0.0, 0.0, 0.0)]
    assert zero, "no hover (all-zero cmd_vel) after the camera stopped"
    assert not [m for m in after[zero[0]:] if (m.linear.x, m.linear.y) != (0.0, 0.0)], (
        "the node moved again on stale frames")
    assert peer.lands and peer.lands[0] > end_s, "no /ardrone/land after the camera stopped"
    assert peer.takeoffs and peer.takeoffs[0] < end_s, "no /ardrone/takeoff on the first frame"
    assert flight["returncode"] == 1, flight["log"]


def test_vehicle_adapter_speaks_to_ardrone_autonomy_topics(flight, master, bottle_frames):
    """``Ros1Vehicle`` against plain rospy subscribers on ardrone_autonomy's topics (the peer
    node of this process): fractions on /cmd_vel, takeoff / land / reset, and the front camera
    as its video source. Runs after the flight (``flight``), as rospy has one node a process."""
    from looming.errors import LoomingError
    from looming.vehicles.ros.ros1 import Ros1Vehicle

    cfg = dataclasses.replace(Config().ros1, imu_topic="/ardrone/imu")
    got: dict[str, list] = {"cmd": [], "takeoff": [], "land": [], "reset": []}

    def keep(bucket):
        return bucket.append  # list.append is atomic under the GIL

    lonely = Ros1Vehicle(MASTER_URI, Ros1Config(cmd_topic="/nobody/cmd_vel"),
                         connect_timeout_s=0.5)
    with pytest.raises(LoomingError, match="nothing subscribes to /nobody/cmd_vel"):
        lonely.connect()
    subs = [rospy.Subscriber("/cmd_vel", Twist, keep(got["cmd"]), queue_size=10),
            rospy.Subscriber("/ardrone/takeoff", Empty, keep(got["takeoff"])),
            rospy.Subscriber("/ardrone/land", Empty, keep(got["land"])),
            rospy.Subscriber("/ardrone/reset", Empty, keep(got["reset"]))]
    camera = rospy.Publisher("/ardrone/front/image_raw", Image, queue_size=1)
    imu = rospy.Publisher("/ardrone/imu", Imu, queue_size=10)
    vehicle = Ros1Vehicle(MASTER_URI, cfg)

    def until(cond, what):
        deadline = time.monotonic() + 10
        while not cond():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            time.sleep(0.02)

    try:
        vehicle.connect()
        until(lambda: all(vehicle.link.publishers[k].get_num_connections() > 0
                          for k in ("takeoff", "land", "reset")), "the subscribers")
        until(lambda: camera.get_num_connections() > 0, "the camera subscription")
        assert vehicle.state().link_ok
        vehicle.takeoff()
        vehicle.send_velocity(Velocity(1.0, -5.0, 0.35, 0.0))
        until(lambda: got["takeoff"] and got["cmd"], "takeoff and /cmd_vel")
        m = got["cmd"][-1]
        # -5 m/s sideways is beyond a full tilt: the pair is scaled to the unit circle
        assert math.hypot(m.linear.x, m.linear.y) == pytest.approx(1.0)
        assert m.linear.y / m.linear.x == pytest.approx(-5.0)
        assert m.linear.z == pytest.approx(0.5)  # 0.35 m/s of a 0.7 m/s full climb
        msg = Image()
        msg.header.stamp = rospy.Time(7, 250_000_000)
        frame = bottle_frames[3]
        msg.height, msg.width = frame.image.shape[:2]
        msg.encoding, msg.step = "rgb8", 3 * msg.width
        msg.data = frame.image[:, :, ::-1].tobytes()
        camera.publish(msg)
        f = vehicle.video_source().latest.get(timeout_s=10)
        assert f is not None and f.t_s == pytest.approx(7.25)
        assert np.array_equal(f.image, frame.image)  # rgb8 from the drone, BGR inside
        # /ardrone/imu: nose up 0.1 rad then 0.3 (ENU / FLU, REP 103: a rotation about the left
        # axis by -pitch) around the frame's stamp
        until(lambda: imu.get_num_connections() > 0, "the IMU subscription")
        for stamp_ns, pitch in ((200_000_000, 0.1), (300_000_000, 0.3)):
            m_imu = Imu()
            m_imu.header.stamp = rospy.Time(7, stamp_ns)
            m_imu.orientation.y, m_imu.orientation.w = math.sin(-pitch / 2), math.cos(pitch / 2)
            imu.publish(m_imu)
        until(lambda: len(vehicle.attitudes) == 2, "the IMU samples")
        att = vehicle.attitude_at(f.t_s)
        assert att is not None and att.pitch_rad == pytest.approx(0.2)
        assert (att.yaw_rad, att.roll_rad) == pytest.approx((0.0, 0.0))
        vehicle.land()
        vehicle.emergency_stop()
        until(lambda: got["land"] and got["reset"], "land and reset")
        assert got["cmd"][-1].linear.x == 0.0  # landing sends a hover first
    finally:
        vehicle.close()
        for s in subs:
            s.unregister()
        camera.unregister()
        imu.unregister()


def test_looming_fly_with_the_ros1_vehicle(flight, master, bottle_frames, tmp_path):
    """``fly("ros1", MASTER_URI)`` (``looming fly --vehicle ros1``) with plain rospy on
    ardrone_autonomy's topics streaming the clip (rgb8) at 30 fps: takeoff, steering in
    fractions, and a landing when the camera stops."""
    from looming.fly import fly

    got: dict[str, list] = {"cmd": [], "takeoff": [], "land": []}
    subs = [rospy.Subscriber("/cmd_vel", Twist, got["cmd"].append, queue_size=100),
            rospy.Subscriber("/ardrone/takeoff", Empty, got["takeoff"].append),
            rospy.Subscriber("/ardrone/land", Empty, got["land"].append)]
    camera = rospy.Publisher("/ardrone/front/image_raw", Image, queue_size=1)
    stop = threading.Event()

    def stream() -> None:
        while camera.get_num_connections() == 0 and not stop.is_set():
            time.sleep(0.05)
        time.sleep(0.5)
        for frame in bottle_frames:
            msg = Image()
            msg.header.stamp = rospy.Time.from_sec(T0_S + frame.t_s)
            msg.height, msg.width = frame.image.shape[:2]
            msg.encoding, msg.step = "rgb8", 3 * msg.width
            msg.data = frame.image[:, :, ::-1].tobytes()
            camera.publish(msg)
            time.sleep(1 / 30)

    streamer = threading.Thread(target=stream, daemon=True)
    streamer.start()
    cfg = Config()
    cfg.safety.land_after_s = LAND_AFTER_S
    try:
        summary = fly("ros1", MASTER_URI, None, tmp_path / "flight", cfg, MODE,
                      handle_signals=False)
    finally:
        stop.set()
        streamer.join(timeout=10)
        for s in subs:
            s.unregister()
        camera.unregister()
    assert summary["processed"] >= len(bottle_frames) // 2, summary
    assert got["takeoff"] and got["land"]
    assert all(-1.0 <= v <= 1.0 for m in got["cmd"] for v in (m.linear.x, m.linear.y))
    assert any(abs(m.linear.y) >= 0.05 for m in got["cmd"]), "never steered"
    assert (got["cmd"][-1].linear.x, got["cmd"][-1].linear.y) == (0.0, 0.0)
