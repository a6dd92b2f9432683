"""The middleware-free parts of the ROS nodes: image conversion, the ardrone cmd_vel mapping and
the image source. (The loop a node flies is looming.flight's: tests/flight.)"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from looming.config import Config
from looming.errors import SourceError
from looming.sources.ros_image import decode_image, encode_image
from looming.types import Velocity
from looming.vehicles.ardrone import tilt_fractions
from looming.vehicles.ros.base import RosImageSource


def test_decode_handles_row_padding_and_rejects_bad_messages():
    grey = np.arange(12, dtype=np.uint8).reshape(3, 4)
    padded = np.zeros((3, 8), np.uint8)
    padded[:, :4] = grey
    np.testing.assert_array_equal(decode_image("mono8", 3, 4, 8, padded.tobytes()), grey)
    with pytest.raises(SourceError, match="unsupported image encoding 'yuv422'"):
        decode_image("yuv422", 3, 4, 8, b"\0" * 24)
    with pytest.raises(SourceError, match="too few for 4x3 bgr8"):
        decode_image("bgr8", 3, 4, 12, b"\0" * 20)
    enc, h, w, step, data = encode_image(np.zeros((3, 4, 3), np.uint8))
    assert (enc, h, w, step, len(data)) == ("bgr8", 3, 4, 12, 36)


def test_ardrone_fractions_map_and_keep_the_direction_beyond_a_full_tilt():
    """The AR.Drone's one m/s-to-tilt conversion (AT*PCMD and ardrone_autonomy's cmd_vel)."""
    cfg = Config().ardrone  # 2 m/s full tilt, 0.7 m/s, 1.75 rad/s
    assert tilt_fractions(Velocity(1.0, 0.5, 0.0, 0.875), cfg) == (0.5, 0.25, 0.0, 0.5)
    fx, fy, fz, fyaw = tilt_fractions(Velocity(-8.0, 6.0, 9.0, -9.0), cfg)
    assert (fx, fy) == pytest.approx((-0.8, 0.6))  # beyond a full tilt: direction kept
    assert (fz, fyaw) == (1.0, -1.0)


def test_ros_image_source_ends_after_its_timeout_or_waits_for_the_first_frame():
    src = RosImageSource("test", timeout_s=0.05)
    assert list(src.frames()) == []  # nothing within the time-out: the stream ended
    waiting = RosImageSource("test", timeout_s=0.05, wait_first=True)
    got: list = []
    reader = threading.Thread(target=lambda: got.extend(waiting.frames()))
    reader.start()
    time.sleep(0.3)  # longer than the time-out: still waiting for the first frame
    assert reader.is_alive()
    waiting.put(np.zeros((4, 4), np.uint8), 1.5)
    reader.join(timeout=2.0)
    assert not reader.is_alive() and [(f.t_s, f.index) for f in got] == [(1.5, 0)]
