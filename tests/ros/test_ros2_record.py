"""``looming ros2 --record``: the node, run as its own process on 127.0.0.1, records each frame it
processed with what its fail-safe let through (docs/record.md)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from .rosutil import MODE, ros2_env

pytestmark = pytest.mark.ros2

pytest.importorskip("rclpy", reason="rclpy is not installed here: run bash scripts/install-ros2.sh")
mcap_reader = pytest.importorskip("mcap.reader", reason="needs the foxglove extra")
pytest.importorskip("foxglove", reason="needs the foxglove extra")

from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from .test_ros2 import NS, Peer  # noqa: E402


def _json(path, topic):
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        return [json.loads(m.data) for _, _, m in reader.iter_messages(topics=[topic],
                                                                       log_time_order=True)]


def test_the_node_records_its_frames_and_its_fail_safe(grey_frames, tmp_path):
    rec = tmp_path / "node.mcap"
    cmd = [sys.executable, "-m", "looming", "ros2", "--image-topic", f"{NS}/rec_camera",
           "--cmd-topic", f"{NS}/cmd_vel", "--obstacles-topic", f"{NS}/rec_obstacles",
           "--node-name", "looming_rec", "--mode", MODE, "--set", "safety.land_after_s=0.5",
           "--record", str(rec)]
    peer = Peer()
    peer.camera = peer.node.create_publisher(Image, f"{NS}/rec_camera", qos_profile_sensor_data)
    log_path = tmp_path / "node.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=ros2_env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while peer.camera.get_subscription_count() == 0 and time.monotonic() < deadline:
            assert proc.poll() is None, log_path.read_text()
            time.sleep(0.1)
        assert peer.camera.get_subscription_count() > 0, log_path.read_text()
        time.sleep(1.0)  # discovery settles (best-effort frames before it are lost)
        for frame in grey_frames[:40]:
            peer.publish(frame)
            time.sleep(1 / 15)  # a camera at 15 fps (frames further apart than stale_after_s land)
        proc.wait(timeout=30)  # the camera stopped: the fail-safe lands and the node exits
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
        peer.close()
    out = log_path.read_text()
    assert "recording" in out and str(rec) in out, out
    frames = _json(rec, "/looming/frame")
    health = _json(rec, "/looming/failsafe")
    sent = _json(rec, "/vehicle/sent")
    assert 10 <= len(frames) == len(health) == len(sent) <= 40
    assert [m["frame"] for m in health] == [m["frame"] for m in frames]
    assert health[0]["health"] == "ok" and health[0]["code"] == 0
    # a forward command only ever went out with healthy perception
    assert all(s["health"] == "ok" for s in sent if s["command"] == "forward")
    assert all(abs(s["vx_mps"]) <= 1.0 + 1e-9 for s in sent)
