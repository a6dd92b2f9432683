"""The middleware-free parts of the ROS nodes: image conversion, the ardrone cmd_vel mapping, and
the fail-safe command loop (driven synchronously with an injected clock)."""

from __future__ import annotations

import numpy as np
import pytest

from looming.config import Config
from looming.errors import SourceError
from looming.ros.ardrone import ArdroneScale
from looming.ros.core import AvoidanceCore, CommandLoop
from looming.sources.ros_image import decode_image, encode_image
from looming.types import Velocity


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


def test_ardrone_fractions_map_and_clamp():
    scale = ArdroneScale.from_config(Config().ros1)  # 2 m/s full tilt, 0.7 m/s, 1.75 rad/s
    assert scale.fractions(Velocity(1.0, 0.5, 0.0, 0.875)) == (0.5, 0.25, 0.0, 0.5)
    fx, fy, fz, fyaw = scale.fractions(Velocity(-8.0, 6.0, 9.0, -9.0))
    assert (fx, fy) == pytest.approx((-0.8, 0.6))  # beyond a full tilt: direction kept
    assert (fz, fyaw) == (1.0, -1.0)
    with pytest.raises(ValueError, match="full_tilt_mps must be a positive number"):
        ArdroneScale(0.0, 0.7, 1.75)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Sink:
    """Records what a node would publish."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, Velocity | None]] = []

    def velocity(self, velocity: Velocity) -> None:
        self.sent.append(("velocity", velocity))

    def takeoff(self) -> None:
        self.sent.append(("takeoff", None))

    def land(self) -> None:
        self.sent.append(("land", None))


def _core(clock):
    cfg = Config()
    cfg.safety.stale_after_s, cfg.safety.land_after_s = 0.3, 1.0
    return AvoidanceCore(cfg, clock=clock)


def test_fresh_frames_fly_stale_frames_hover_then_land_and_stay_landed():
    clock, sink = Clock(), Sink()
    core = _core(clock)
    loop = CommandLoop(core, sink, takeoff=True)
    loop.tick()
    assert sink.sent == [("velocity", Velocity())]  # no frame yet: hover, no takeoff, no land
    image = np.full((120, 160), 128, np.uint8)
    for i in range(5):
        core.put(image, i / 30)
        core.process(core.mailbox.get(timeout_s=0))
        clock.t += 1 / 30
    loop.tick()
    assert sink.sent[1] == ("takeoff", None)
    assert sink.sent[2] == ("velocity", Velocity(Config().decision.cruise_mps))  # clear: forward
    clock.t += 0.5  # the camera stopped
    loop.tick()
    assert sink.sent[-1] == ("velocity", Velocity())
    clock.t += 1.0
    loop.tick()
    assert sink.sent[-2:] == [("velocity", Velocity()), ("land", None)] and loop.landed
    core.put(image, 1.0)  # a frame after the landing does not bring forward back
    core.process(core.mailbox.get(timeout_s=0))
    loop.tick()
    assert all(v == Velocity() for kind, v in sink.sent[-3:] if kind == "velocity")


def test_a_pipeline_error_hovers_and_a_duplicate_stamp_is_skipped():
    clock, sink = Clock(), Sink()
    core = _core(clock)
    loop = CommandLoop(core, sink)
    image = np.full((120, 160), 128, np.uint8)
    core.put(image, 0.0)
    assert core.process(core.mailbox.get(timeout_s=0)) is not None
    core.put(image, 0.0)
    assert core.process(core.mailbox.get(timeout_s=0)) is None and core.duplicates == 1
    core.put(np.zeros((2, 2, 2), np.uint8), 0.1)  # a shape no stage accepts
    assert core.process(core.mailbox.get(timeout_s=0)) is None and core.errors == 1
    assert loop.tick().health.value == "perception-error"
    assert sink.sent[-1] == ("velocity", Velocity())


def test_land_before_any_frame_is_kept():
    clock, sink = Clock(), Sink()
    core = _core(clock)
    loop = CommandLoop(core, sink, takeoff=True)
    core.land("SIGTERM")
    loop.tick()
    core.put(np.full((120, 160), 128, np.uint8), 0.0)
    loop.tick()
    assert ("takeoff", None) not in sink.sent and ("land", None) in sink.sent
