"""The one flight loop in simulated time, without the renderer: a scripted camera (textured
frames with a sensor's noise, on a schedule) and the simulator's vehicle (its dynamics), on a
SimClock. Deterministic, so exact times can be asserted."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest

from looming.config import Config
from looming.errors import LoomingError
from looming.flight import FlightLoop, FrameEvent, SimClock
from looming.perception.pipeline import Pipeline
from looming.sim.dynamics import Dynamics, SimVehicle
from looming.sim.scenario import DroneSpec
from looming.sources.base import Frame, Source
from looming.types import Attitude

FPS = 15.0
PHYSICS_HZ = 60.0


class ScheduledCamera(Source):
    """Frames at ``FPS`` in simulated time, except where ``schedule(t)`` says otherwise:
    ``"frame"`` (a fresh textured frame), ``"none"`` (nothing delivered), ``"repeat"`` (the last
    frame's pixels again, a new stamp), ``"same-stamp"`` (new pixels, the last stamp), ``"black"``
    or ``"bad"`` (a shape no stage accepts)."""

    live = True
    name = "scheduled"

    def __init__(self, schedule=lambda t: "frame", seed: int = 0) -> None:  # type: ignore[no-untyped-def]
        self.schedule = schedule
        self.rng = np.random.default_rng(seed)
        small = self.rng.integers(3, 252, (160 // 8, 240 // 8, 3), dtype=np.uint8)
        self.texture = np.kron(small, np.ones((8, 8, 1), np.uint8))
        self.index = 0
        self.last: Frame | None = None
        self._step = 0

    def frames(self) -> Iterator[Frame]:
        raise AssertionError("simulated time only")

    def poll(self, t_s: float) -> Frame | None:
        step = int(round(t_s * PHYSICS_HZ))
        if step % int(PHYSICS_HZ / FPS) or step == self._step and self.index:
            return None
        self._step = step
        what = self.schedule(t_s)
        if what == "none":
            return None
        noisy = (self.texture + self.rng.integers(-2, 3, self.texture.shape)).astype(np.uint8)
        image = {"frame": noisy, "same-stamp": noisy, "black": np.zeros_like(noisy),
                 "bad": noisy[:, :, :2].copy(),
                 "repeat": self.last.image if self.last is not None else noisy}[what]
        stamp = self.last.t_s if what == "same-stamp" and self.last is not None else t_s
        frame = Frame(image, stamp, self.index)
        self.index += 1
        self.last = frame
        return frame


def make(schedule=lambda t: "frame", *, stale=0.3, land=1.0, max_s=6.0,  # type: ignore[no-untyped-def]
         **kwargs) -> tuple[FlightLoop, SimVehicle, list[FrameEvent]]:
    cfg = Config()
    cfg.safety.stale_after_s, cfg.safety.land_after_s = stale, land
    vehicle = SimVehicle(Dynamics(DroneSpec(physics_hz=PHYSICS_HZ), (0.0, 0.0, 1.0)))
    events: list[FrameEvent] = []
    clock: SimClock

    def physics(t: float) -> None:
        vehicle.step(t)
        if t >= max_s:
            loop.stop("time limit")

    clock = SimClock(PHYSICS_HZ, physics)
    loop = FlightLoop(Pipeline(cfg), ScheduledCamera(schedule), vehicle, cfg, None, clock=clock,
                      takeoff=False, observers=[events.append], **kwargs)
    return loop, vehicle, events


def changes(loop: FlightLoop) -> list[tuple[float, str]]:
    return [(t, h) for t, h, _ in loop.health_changes]


def test_fresh_frames_pass_the_controllers_command_through() -> None:
    loop, vehicle, events = make(max_s=1.0)
    summary = loop.run()
    assert changes(loop)[0] == (0.0, "ok")  # the first frame at t = 0
    assert summary["flight"]["land_reason"] == "time limit"
    assert {e.result.command.value for e in events if e.result} == {"forward"}
    assert vehicle.received[-1][1].vx_mps == pytest.approx(Config().decision.cruise_mps)
    assert vehicle.dyn.state.x > 0.3


def test_stale_frames_hover_within_stale_after_s_then_land_after_land_after_s() -> None:
    loop, vehicle, _ = make(lambda t: "frame" if t < 1.0 else "none", stale=0.3, land=1.0)
    summary = loop.run()
    # the last frame came at 14/15 s; it is stale after 0.3 s, noticed at the next 20 Hz tick
    # (1.25 s), and the hover lasting 1.0 s lands at 2.25 s
    assert changes(loop) == [(0.0, "ok"), (1.25, "stale"), (2.25, "landing")]
    t_stale = changes(loop)[1][0]
    assert [v.vx_mps for t, v in vehicle.received if t >= t_stale] == [0.0]
    assert summary["flight"]["land_reason"].startswith("newest frame is")
    assert vehicle.landing


@pytest.mark.parametrize("kind,counter", [("repeat", "repeated_frames"),
                                          ("same-stamp", "repeated_frames"),
                                          ("black", "blank_frames")])
def test_frozen_and_blank_frames_are_stale_perception(kind: str, counter: str) -> None:
    loop, vehicle, events = make(lambda t: "frame" if t < 1.0 or t >= 2.0 else kind, max_s=3.0)
    summary = loop.run()
    hs = changes(loop)
    assert [h for _, h in hs] == ["ok", "stale", "ok", "landing"]
    assert hs[1][0] == 1.25        # as if no frame came after 14/15 s
    assert hs[2][0] == 2.0         # fresh again with the next real frame
    assert summary["flight"][counter] == 15   # 1.0 s to 1.93 s
    window = [e.skipped for e in events if 1.0 <= e.frame.t_s < 2.0 or e.frame.t_s == 14 / FPS]
    assert set(window) == {"", "repeated" if kind != "black" else "blank"}
    assert [v.vx_mps for t, v in vehicle.received if hs[1][0] <= t < hs[2][0]] == [0.0]


def test_a_pipeline_exception_hovers_on_that_frame() -> None:
    loop, _, events = make(lambda t: "bad" if 1.0 <= t < 1.5 else "frame", max_s=2.0)
    summary = loop.run()
    bad = [e for e in events if e.error]
    assert len(bad) == 8 and summary["flight"]["perception_errors"] == 8
    assert all(e.safe.health.value == "perception-error" and e.sent.is_zero for e in bad)
    assert ("perception-error" in [h for _, h in changes(loop)]
            and changes(loop)[-2][1] == "ok")  # recovered before the time limit


def test_waiting_for_the_first_frame_starts_the_fault_clock_there() -> None:
    """A ROS node before its camera: hover for as long as it takes, never land, then fly."""
    loop, _, _ = make(lambda t: "none" if t < 2.5 else "frame", land=1.0, max_s=3.0,
                      wait_first_frame=True)
    loop.run()
    hs = changes(loop)
    # times count from the start of the flight: its first frame, at 38/15 s
    assert hs == [(0.0, "stale"), (0.0, "ok"), (round(3.0 - 38 / 15, 4), "landing")]
    assert loop.land_reason == "time limit"


def test_without_waiting_no_first_frame_lands_after_land_after_s() -> None:
    loop, _, _ = make(lambda t: "none" if t < 2.5 else "frame", land=1.0, max_s=3.0)
    loop.run()
    assert changes(loop) == [(0.0, "stale"), (1.0, "landing")]


def test_a_stop_before_any_frame_lands() -> None:
    loop, vehicle, _ = make(lambda t: "none", wait_first_frame=True)
    loop.stop("SIGTERM")
    summary = loop.run()
    assert summary["flight"]["land_reason"] == "SIGTERM" and vehicle.landing
    assert summary["flight"]["processed"] == 0


def test_the_same_flight_twice_is_the_same() -> None:
    a, b = make(max_s=1.5), make(max_s=1.5)
    sa, sb = a[0].run(), b[0].run()
    assert sa["flight"] == sb["flight"] and a[1].received == b[1].received


def test_simulated_time_needs_a_simulated_source() -> None:
    class Files(Source):
        def frames(self) -> Iterator[Frame]:
            return iter(())

    cfg = Config()
    with pytest.raises(LoomingError, match="needs a simulated source"):
        FlightLoop(Pipeline(cfg), Files(), None, cfg, None, clock=SimClock(10.0), dry_run=True)


@pytest.mark.parametrize("shape,why", [((300, 4200, 3), "larger than looming takes"),
                                       ((12, 12, 3), "smaller than 16x16 px")],
                         ids=["too-large", "too-small"])
def test_a_frame_of_a_size_looming_does_not_take_hovers_then_lands(shape, why) -> None:
    """As looming run refuses such a frame, the flight loop gets no decision from it: the
    vehicle hovers at once and lands when it lasts, as when the pipeline fails."""
    odd = np.random.default_rng(1).integers(0, 255, shape, dtype=np.uint8)
    loop, vehicle, events = make(land=1.0, max_s=4.0)
    camera = loop.source
    real = camera.poll  # type: ignore[attr-defined]

    def poll(t_s: float) -> Frame | None:
        frame = real(t_s)
        return frame if frame is None or t_s < 1.0 else Frame(odd, frame.t_s, frame.index)

    camera.poll = poll  # type: ignore[attr-defined]
    summary = loop.run()
    refused = [e for e in events if e.skipped == "refused"]
    assert refused and all(e.result is None and e.sent.is_zero for e in refused)
    assert refused[0].frame.t_s == 1.0
    assert [v.vx_mps for t, v in vehicle.received if t >= 1.0] == [0.0] * len(
        [t for t, _ in vehicle.received if t >= 1.0])
    assert [h for _, h in changes(loop)] == ["ok", "perception-error", "landing"]
    assert changes(loop)[1][0] == 1.0 and changes(loop)[2][0] == pytest.approx(2.0, abs=0.06)
    f = summary["flight"]
    assert f["refused_frames"] == len(refused) and f["refused"].startswith("scheduled: frame 15 is")
    assert why in f["refused"] and why in f["land_reason"] and why in refused[0].record["refused"]


def test_each_frame_reaches_the_pipeline_with_the_vehicles_attitude_then() -> None:
    loop, vehicle, _ = make(max_s=2.0)
    seen: list[tuple[object, object]] = []
    process = loop.pipeline.process

    def spy(image, t_s, frame, attitude=None):  # type: ignore[no-untyped-def]
        seen.append((attitude, vehicle.attitude_at(t_s)))  # the pose kept at the frame's time
        return process(image, t_s, frame, attitude)

    loop.pipeline.process = spy  # type: ignore[method-assign]
    loop.run()
    assert len(seen) > 20
    assert all(got is not None and got == kept for got, kept in seen)
    assert len({got.pitch_rad for got, _ in seen}) > 5  # type: ignore[union-attr]  # it tilts to fly


def test_a_source_that_records_attitudes_is_their_one_source() -> None:
    """Frames that carry an attitude (a bag's IMU) get theirs, not the vehicle's: after the
    first, a frame without one gets none rather than the vehicle's, of another clock and yaw."""
    loop, vehicle, _ = make(max_s=1.0)
    camera = loop.source
    poll = camera.poll

    def with_attitude(t_s: float) -> Frame | None:
        f = poll(t_s)
        if f is None or f.index % 3 == 2:
            return f
        return dataclasses.replace(f, attitude=Attitude(0.5, 0.0, 0.0))

    camera.poll = with_attitude  # type: ignore[method-assign]
    seen: list[object] = []
    process = loop.pipeline.process

    def spy(image, t_s, frame, attitude=None):  # type: ignore[no-untyped-def]
        seen.append(attitude)
        return process(image, t_s, frame, attitude)

    loop.pipeline.process = spy  # type: ignore[method-assign]
    loop.run()
    assert vehicle.attitude_at(0.5) is not None  # the vehicle had one to give
    assert len(seen) > 10
    assert seen == [None if k % 3 == 2 else Attitude(0.5, 0.0, 0.0) for k in range(len(seen))]


def test_no_attitude_without_telemetry_and_a_failing_estimate_is_none(caplog) -> None:  # type: ignore[no-untyped-def]
    loop, vehicle, events = make(max_s=1.0)
    vehicle.link_ok = False
    assert vehicle.attitude_at(0.5) is None

    def broken(t_s: float) -> None:
        raise OSError("telemetry socket closed")

    vehicle.link_ok = True
    vehicle.attitude_at = broken  # type: ignore[method-assign, assignment]
    loop.run()
    assert events and all(e.result is not None for e in events)  # the frames were still seen
    assert caplog.text.count("no attitude from frame") == 1  # said once, not at every frame
