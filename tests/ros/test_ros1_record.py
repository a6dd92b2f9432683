"""``looming ros1 --record``: the ROS 1 node, as its own process beside a rosmaster on
127.0.0.1, records each frame it processed with what its fail-safe let through."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time

import pytest

from .rosutil import MODE

pytestmark = pytest.mark.ros1

rospy = pytest.importorskip("rospy", reason="rospy is not installed here: bash scripts/install-ros1.sh")
if shutil.which("rosmaster") is None:
    pytest.skip("rosmaster is not installed: bash scripts/install-ros1.sh", allow_module_level=True)
mcap_reader = pytest.importorskip("mcap.reader", reason="needs the foxglove extra")
pytest.importorskip("foxglove", reason="needs the foxglove extra")

from geometry_msgs.msg import Twist  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from .test_ros1 import T0_S, master, ros1_env  # noqa: E402, F401

TOPIC = "/rec/front/image_raw"


def _json(path, topic):
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        return [json.loads(m.data) for _, _, m in reader.iter_messages(topics=[topic],
                                                                       log_time_order=True)]


def test_the_ros1_node_records_its_frames_and_its_fail_safe(master, bottle_frames, tmp_path):  # noqa: F811
    rec = tmp_path / "node.mcap"
    cmd = [sys.executable, "-m", "looming", "ros1", "--image-topic", TOPIC, "--cmd-topic",
           "/rec/cmd_vel", "--obstacles-topic", "/rec/obstacles", "--node-name", "looming_rec",
           "--mode", MODE, "--set", "safety.land_after_s=0.5", "--record", str(rec)]
    if not rospy.core.is_initialized():
        rospy.init_node("looming_rec_peer", disable_signals=True)
    camera = rospy.Publisher(TOPIC, Image, queue_size=1)
    driver = rospy.Subscriber("/rec/cmd_vel", Twist, lambda _m: None, queue_size=10)  # a live link
    log_path = tmp_path / "node.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=ros1_env(master), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while camera.get_num_connections() == 0:
            assert proc.poll() is None, log_path.read_text()
            assert time.monotonic() < deadline, "the node never connected:\n" + log_path.read_text()
            time.sleep(0.1)
        time.sleep(0.5)
        for frame in bottle_frames[:40]:
            msg = Image()
            msg.header.stamp = rospy.Time.from_sec(T0_S + frame.t_s)
            msg.height, msg.width = frame.image.shape[:2]
            msg.encoding, msg.step = "rgb8", 3 * msg.width
            msg.data = frame.image[:, :, ::-1].tobytes()
            camera.publish(msg)
            time.sleep(1 / 15)  # a camera at 15 fps (frames further apart than stale_after_s land)
        proc.wait(timeout=30)  # the camera stopped: the fail-safe lands and the node exits
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
        camera.unregister()
        driver.unregister()
    frames = _json(rec, "/looming/frame")
    health = _json(rec, "/looming/failsafe")
    sent = _json(rec, "/vehicle/sent")
    assert 10 <= len(frames) == len(health) == len(sent) <= 40, log_path.read_text()
    assert health[0]["health"] == "ok"
    assert all(s["health"] == "ok" for s in sent if s["command"] == "forward")
