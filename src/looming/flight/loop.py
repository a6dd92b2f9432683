"""The one flight loop: latest frame -> pipeline -> controller -> fail-safe -> clamp -> vehicle.

Every flight goes through :class:`FlightLoop`: ``looming fly`` (any vehicle), the ROS nodes
(``looming ros1`` / ``looming ros2``: a ROS image source and a ROS vehicle) and the simulator (its
camera is a source, its dynamics a vehicle). What happens to a frame is the same everywhere:

1. the newest frame is taken (older ones were dropped, never queued); a frame that repeats the
   previous one (same pixels or same stamp: a frozen camera or driver) or holds no picture
   (uniform: black or white, :func:`blank`) is not fresh and is not processed;
2. the pipeline turns it into a decision; an exception is a perception fault;
3. the fail-safe (:class:`~looming.control.failsafe.FailSafe`, docs/fly.md "Never fly blind")
   lets the decision through only with fresh, working perception and a live link; otherwise
   hover at once, and land when the fault lasted ``safety.land_after_s``;
4. the velocity is clamped to the ``decision`` limits and sent; the current set-point is also
   re-sent ``safety.command_rate_hz`` times a second, which is how a stale frame is noticed even
   while the pipeline is stuck.

The clock is injected (:mod:`looming.flight.clock`):

* on the :class:`~looming.flight.clock.WallClock` (real drones) three threads run: a frame
  thread fills a one-slot :class:`~looming.sources.mailbox.LatestFrame` (a recorded file is played
  at its own frame rate, as a camera would deliver it), the main thread runs the pipeline, and a
  command thread sends at the command rate;
* on a :class:`~looming.flight.clock.SimClock` the loop is single-threaded and deterministic:
  each step it asks the source for the frame delivered at that simulated time
  (:class:`SimulatedSource`), processes it, sends when a command is due, and steps the clock
  (which steps the simulation). The pipeline takes no simulated time.

**Output sink.** Everything that leaves the loop per frame leaves through :attr:`FlightLoop.observers`:
each observer is called with a :class:`FrameEvent` (the frame, its result or error, what the
fail-safe let through, the velocity sent, and the ``frames.jsonl`` record) after the command for
that frame was sent. ``frames.jsonl`` itself is written by such an observer
(:class:`JsonlObserver`); recorders (MCAP, Rerun), progress bars and the simulator's path log
attach the same way. An observer that raises is logged and does not stop the flight.

The end of the source, Ctrl-C, SIGTERM, ``duration_s`` and :meth:`FlightLoop.stop` lead to
landing. Every command actually sent goes to ``sent.jsonl``; ``summary.json`` holds the run's
counts. ``dry_run`` sends nothing and logs what would have been sent.
"""

from __future__ import annotations

import logging
import signal
import threading
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from looming.bounds import check_number
from looming.config import Config, Mode
from looming.control.failsafe import FailSafe, Health, SafeOutput
from looming.errors import LoomingError
from looming.flight.clock import SimClock, WallClock
from looming.outputs import JsonlWriter, prepare_dir, write_json
from looming.sources.base import Frame, Source, size_problem
from looming.sources.mailbox import LatestFrame
from looming.stats import RunStats
from looming.types import Attitude, Command, ControlOutput, FrameResult, Velocity
from looming.vehicles.base import Vehicle

log = logging.getLogger(__name__)

#: what a flight writes; an earlier flight's files in the same folder are removed first.
FLY_OUTPUTS = ("frames.jsonl", "sent.jsonl", "summary.json")
#: health changes kept for ``summary.json`` (``health_changes``).
MAX_HEALTH_CHANGES = 200
#: the range of ``duration_s`` (``looming fly --duration``): a limit that is always on.
MIN_DURATION_S, MAX_DURATION_S = 0.1, 86400.0


def _signal_reason(exc: KeyboardInterrupt) -> str:
    """``Ctrl-C`` for SIGINT, else the signal's name (``SIGHUP``)."""
    name = getattr(exc, "signame", "SIGINT")
    return "Ctrl-C" if name == "SIGINT" else name


class Clock(Protocol):
    """What the loop needs of a clock (:class:`WallClock`, :class:`SimClock`)."""

    realtime: bool

    def now(self) -> float: ...

    def sleep(self, dt_s: float) -> None: ...


class Perception(Protocol):
    """What the loop needs of a pipeline (:class:`~looming.perception.pipeline.Pipeline`)."""

    mode: Mode

    def process(self, image: np.ndarray, t_s: float, frame: int,
                attitude: Attitude | None = None) -> FrameResult: ...


@runtime_checkable
class SimulatedSource(Protocol):
    """A source that delivers frames in simulated time (the simulator's camera)."""

    def poll(self, t_s: float) -> Frame | None:
        """The frame delivered at simulated time ``t_s``, or ``None`` (none due, or dropped)."""
        ...


@dataclass(frozen=True)
class FrameEvent:
    """One frame through the loop, as observers see it.

    Attributes:
        frame: the frame taken from the source.
        result: the pipeline's result; ``None`` when it raised (``error``), or the frame was
            repeated or empty (``skipped``).
        safe: what the fail-safe let through after this frame.
        sent: the clamped velocity sent for it, m/s and rad/s (zero for hover and land).
        t_s: loop time since the start of the flight, s (wall or simulated).
        record: the ``frames.jsonl`` line for this frame.
        error: the pipeline's exception as text, ``""`` if none.
        skipped: why the frame was not processed (``"repeated"``, ``"blank"``, ``"empty"``,
            ``"refused"``: a size looming does not take), ``""`` if it was.
    """

    frame: Frame
    result: FrameResult | None
    safe: SafeOutput
    sent: Velocity
    t_s: float
    record: dict[str, Any]
    error: str = ""
    skipped: str = ""


#: An output sink: called with every frame's :class:`FrameEvent`.
Observer = Callable[[FrameEvent], None]


class JsonlObserver:
    """Writes each frame's record as one JSON line (``frames.jsonl``, durable: see
    :class:`looming.outputs.JsonlWriter`)."""

    def __init__(self, writer: JsonlWriter) -> None:
        self.writer = writer

    def __call__(self, event: FrameEvent) -> None:
        self.writer.write(event.record)


def _sent_json(safe: SafeOutput, velocity: Velocity) -> dict[str, Any]:
    return {"command": safe.control.command.value,
            "velocity": [round(v, 4) for v in velocity.as_list()],
            "health": safe.health.value, "reason": safe.reason}


#: a frame whose grey levels spread less than this (standard deviation on a 1/8 grid, per
#: channel) holds no picture: all black or all white (a decoder or exposure failure). A live
#: sensor's noise alone spreads more.
BLANK_STD = 1.0


def blank(image: np.ndarray) -> bool:
    """``image`` holds no picture (uniform: black, white or one flat colour)."""
    grid = image[::8, ::8].reshape(-1, image.shape[2] if image.ndim == 3 else 1)
    return bool(grid.std(axis=0).max() < BLANK_STD)


def repeats(image: np.ndarray, previous: np.ndarray | None) -> bool:
    """``image`` is the same picture as ``previous`` (a frozen camera resends its last buffer;
    a live sensor's noise never repeats a frame exactly)."""
    return (previous is not None and image.shape == previous.shape
            and np.array_equal(image, previous))


class FlightLoop:
    """One flight. Build it, then :meth:`run` it (blocking); :meth:`stop` lands from anywhere.

    Args:
        pipeline: the perception pipeline (its config's ``decision`` limits clamp every command).
        source: where frames come from (a file, a camera, the vehicle's own video, a ROS topic,
            the simulator's camera: a :class:`SimulatedSource` on a :class:`SimClock`).
        vehicle: a connected vehicle, or ``None`` for a dry run without one.
        config: the configuration (``safety`` section: the fail-safe's timings and rate).
        out_dir: where ``frames.jsonl``, ``sent.jsonl`` and ``summary.json`` go (``None``:
            nowhere; observers still see every frame).
        clock: wall clock (default) or simulated time.
        dry_run: send nothing (not even take-off); log what would have been sent.
        takeoff: take off before the loop starts (ignored in a dry run).
        wait_first_frame: the flight starts with the first frame, not before: until it comes
            the loop sends hover and the fault clock does not run (a ROS node started before
            its camera); the take-off, when asked for, is then made on that frame.
        duration_s: land after this long in the air, s (``None``: until the source ends).
        pace: play non-live sources at their frame rate (as a camera would deliver them).
        handle_signals: land on SIGTERM (only from the main thread).
        on_frame: called with each processed frame's result and what was sent (progress bars).
        observers: output sinks, called with every :class:`FrameEvent` (see the module text).
    """

    def __init__(self, pipeline: Perception, source: Source, vehicle: Vehicle | None,
                 config: Config, out_dir: str | Path | None = None, *,
                 clock: Clock | None = None, dry_run: bool = False,
                 takeoff: bool = True, duration_s: float | None = None, pace: bool = True,
                 handle_signals: bool = True, wait_first_frame: bool = False,
                 on_frame: Callable[[FrameResult, SafeOutput], None] | None = None,
                 observers: list[Observer] | None = None) -> None:
        if vehicle is None and not dry_run:
            raise LoomingError("a flight needs a vehicle unless it is a dry run")
        if duration_s is not None:  # NaN would switch the flight-time limit off
            check_number("duration_s", duration_s, MIN_DURATION_S, MAX_DURATION_S, unit="s")
        self.clock: Clock = clock or WallClock()
        if not self.clock.realtime and not isinstance(source, SimulatedSource):
            raise LoomingError("a flight in simulated time needs a simulated source (one with "
                               "poll(t_s)), such as the simulator's camera")
        self.pipeline, self.source, self.vehicle = pipeline, source, vehicle
        self.config = config
        self.out = Path(out_dir) if out_dir is not None else None
        self.dry_run, self.takeoff, self.duration_s = dry_run, takeoff, duration_s
        self.pace, self.handle_signals, self.on_frame = pace, handle_signals, on_frame
        self.wait_first_frame = wait_first_frame
        self._started = not wait_first_frame   # the flight (and the fault clock) has started
        self.observers: list[Observer] = list(observers or [])
        s = config.safety
        self.failsafe = FailSafe(s.stale_after_s, s.land_after_s, clock=self.clock.now)
        self.mailbox = LatestFrame()
        self._lock = threading.Lock()          # fail-safe state and the current decision
        self._send_lock = threading.Lock()     # vehicle calls and sent.jsonl
        self._control: ControlOutput | None = None
        self._stop_reason: str | None = None
        self._source_error: str | None = None
        self._done = threading.Event()         # the command thread has landed / finished
        self._t0 = self.clock.now()
        self._last_frame_index = -1
        self._last_image: np.ndarray | None = None
        self._last_stamp: float | None = None
        self._failing = False                   # the last processed frame raised
        self._attitude_failing = False          # the vehicle's last attitude estimate raised
        self._source_attitudes = False          # the source's frames carry attitudes
        self._arrivals: dict[int, float] = {}   # frame index -> clock time of arrival
        self._sent_file: JsonlWriter | None = None
        self.sent_counts: Counter[str] = Counter()
        self.health_counts: Counter[str] = Counter()
        #: ``(t_s, health, reason)`` each time the health sent changed (the first
        #: :data:`MAX_HEALTH_CHANGES`)
        self.health_changes: list[tuple[float, str, str]] = []
        self.sent_times: list[float] = []
        self.tick_times: list[float] = []
        self.processed = 0
        self.perception_errors = 0
        self.repeated_frames = 0
        self.blank_frames = 0
        #: frames refused for their size (:func:`~looming.sources.base.size_problem`), and the
        #: sentence naming the first, ``""`` if none
        self.refused_frames = 0
        self.refused = ""
        self.first_hover: dict[str, Any] | None = None
        self.land_reason = ""
        self.land_error = ""
        self.landed_at_s: float | None = None
        #: the stop signal that ended the flight (summary.json ``ended``), or ``""``
        self.ended = ""

    # -- control from outside ----------------------------------------------------------------
    def stop(self, reason: str) -> None:
        """Land as soon as possible (thread- and signal-safe)."""
        self._stop_reason = self._stop_reason or reason

    def _stop_by(self, signame: str, reason: str = "") -> None:
        self.ended = self.ended or signame
        self.stop(reason or signame)

    @property
    def t_s(self) -> float:
        """Time since the start of the flight, s (wall or simulated)."""
        return self.clock.now() - self._t0

    # -- sending -------------------------------------------------------------------------------
    def _decide(self) -> SafeOutput:
        with self._lock:
            if self._stop_reason and not self.failsafe.landing:
                self.failsafe.land(self._stop_reason)
            if not self._started and not self.failsafe.landing:
                return SafeOutput(ControlOutput.hover(), Health.STALE,
                                  "waiting for the first frame")
            if self.vehicle is not None:
                try:
                    link_ok = self.vehicle.state().link_ok
                except Exception:  # a broken adapter is a lost link
                    log.exception("vehicle state failed")
                    link_ok = False
                self.failsafe.link(link_ok)
            return self.failsafe.output(self._control)

    def _clamp(self, safe: SafeOutput) -> Velocity:
        if safe.control.command is Command.LAND:
            return Velocity()
        d = self.config.decision
        return safe.control.velocity.clamped(d.max_speed_mps, d.max_vz_mps, d.max_yaw_rate_radps)

    def _send(self, safe: SafeOutput) -> Velocity:
        """Send one fail-safe output (landing is :meth:`_land`'s); returns the velocity sent."""
        velocity = self._clamp(safe)
        with self._send_lock:
            if safe.control.command is not Command.LAND and not self.dry_run:
                assert self.vehicle is not None
                self.vehicle.send_velocity(velocity)
            now = self.clock.now()
            self.sent_times.append(now)
            self.sent_counts[safe.control.command.value] += 1
            if (safe.health is not Health.OK and self.first_hover is None
                    and self.health_counts[Health.OK.value]):
                self.first_hover = {"t_s": round(now - self._t0, 3), "health": safe.health.value,
                                    "reason": safe.reason, "after_frame": self._last_frame_index}
            self.health_counts[safe.health.value] += 1
            if (not self.health_changes or self.health_changes[-1][1] != safe.health.value) \
                    and len(self.health_changes) < MAX_HEALTH_CHANGES:
                self.health_changes.append((round(now - self._t0, 4), safe.health.value,
                                            safe.reason))
            if self._sent_file is not None:
                record = {"t_s": round(now - self._t0, 4), "frame": self._last_frame_index,
                          "dry_run": self.dry_run, **_sent_json(safe, velocity)}
                self._sent_file.write(record)
            if self.dry_run:
                log.debug("dry run: would send %s %s", safe.control.command.value, velocity)
        return velocity

    def _land(self, reason: str) -> None:
        self.land_reason = reason
        self.landed_at_s = round(self.t_s, 4)
        if self.dry_run or self.vehicle is None:
            log.info("dry run: would land (%s)", reason)
            return
        try:
            self.vehicle.land()
        except Exception as exc:  # keep going: report it, and the vehicle's own fail-safe
            log.error("landing command failed: %s", exc)
            self.land_error = str(exc)

    def tick(self) -> SafeOutput:
        """One command period: ask the fail-safe, send, and land when it says so."""
        safe = self._decide()
        self._send(safe)
        self.tick_times.append(self.clock.now())
        if safe.health is Health.LANDING:
            self._land(safe.reason)
        return safe

    def _command_loop(self) -> None:
        period = 1.0 / self.config.safety.command_rate_hz
        next_t = self.clock.now()
        try:
            while True:
                if self.tick().health is Health.LANDING:
                    return
                next_t += period
                self.clock.sleep(next_t - self.clock.now())
        except Exception:
            log.exception("command thread failed: landing")
            self._land("command thread failed")
        finally:
            self._done.set()

    # -- frames --------------------------------------------------------------------------------
    def _read_frames(self) -> None:
        start = self.clock.now()
        try:
            for frame in self.source.frames():
                if self._stop_reason or self.failsafe.landing:
                    break
                if self.pace and not self.source.live:
                    self.clock.sleep(start + frame.t_s - self.clock.now())
                self._arrivals[frame.index] = self.clock.now()
                self._arrivals.pop(frame.index - 16, None)  # frames dropped unseen
                self.mailbox.put(frame)
        except Exception as exc:
            log.exception("the source failed")
            self._source_error = f"the source failed: {exc}"
        finally:
            self.mailbox.close()

    def _emit(self, frame: Frame, result: FrameResult | None, safe: SafeOutput, sent: Velocity,
              record: dict[str, Any], error: str = "", skipped: str = "") -> None:
        event = FrameEvent(frame, result, safe, sent, round(self.t_s, 6), record, error, skipped)
        for observer in self.observers:
            try:
                observer(event)
            except Exception:
                log.exception("an output observer failed on frame %d", frame.index)

    def _refuse(self, frame: Frame, problem: str, stats: RunStats | None) -> None:
        """A frame of a size looming does not take: no decision from it, and perception counts as
        failed (hover at once, land when it lasts), as when the pipeline raises."""
        reason = f"frames of {problem}"
        self.refused_frames += 1
        if stats is not None:
            stats.skipped += 1
            stats.skip_reason = f"frames of {problem}"
        if not self.refused:
            self.refused = f"{self.source.name}: frame {frame.index} is {problem}"
            log.error("%s: hovering", self.refused)
        with self._lock:
            self.failsafe.perception(False, reason)
        safe = self._decide()
        sent = self._send(safe)
        self._emit(frame, None, safe, sent, {"frame": frame.index, "t_s": round(frame.t_s, 6),
                                             "refused": problem, "sent": _sent_json(safe, sent)},
                   error=reason, skipped="refused")

    def _attitude(self, frame: Frame, arrived: float) -> Attitude | None:
        """The vehicle's attitude when ``frame`` was taken, if it reports one (its failure is
        no attitude: the pipeline then takes the rotation from the image)."""
        if frame.attitude is not None:
            self._source_attitudes = True
        if self.vehicle is None or self._source_attitudes:
            # a source that records attitudes (a bag's IMU) is the one source of them: two
            # sources hold two clocks and two yaw references, and a baseline frame from one
            # turned against a frame from the other is a rotation that never was
            return frame.attitude
        # when it was taken on the loop's clock: a live source stamps its frames on arrival
        # (the simulator's with its own time); a clip's times are its own, and it was released
        # on the loop's clock when it arrived
        t_s = arrived if self.clock.realtime and not self.source.live else frame.t_s
        try:
            attitude = self.vehicle.attitude_at(t_s)
        except Exception as exc:  # noqa: BLE001 - a telemetry fault is not a perception fault
            if not self._attitude_failing:  # once per run of failures, not at every frame
                log.warning("no attitude from frame %d on (the rotation is taken from the "
                            "image): %s", frame.index, exc)
            self._attitude_failing = True
            return None
        if self._attitude_failing:
            log.info("the vehicle's attitude is back at frame %d", frame.index)
        self._attitude_failing = False
        return attitude

    def process(self, frame: Frame, arrived: float, stats: RunStats | None = None) -> None:
        """Run one frame through the loop (``arrived``: its arrival time on the loop's clock)."""
        if not self._started:  # wait_first_frame: the flight starts now
            if self.takeoff and not self.dry_run:
                self._take_off()
            with self._lock:
                self._t0 = self.clock.now()
                self.failsafe.started = self._t0
                self._started = True
        if stats is not None:
            stats.frames += 1
        self._last_frame_index = frame.index
        image = frame.image
        skipped = ""
        problem = size_problem(image) if image is not None and image.size else ""
        if problem:  # refused (as looming run refuses it): hover, then land, as a broken pipeline
            self._refuse(frame, problem, stats)
            return
        if image is None or image.size == 0:
            skipped = "empty"
        elif repeats(image, self._last_image) or frame.t_s == self._last_stamp:
            skipped = "repeated"   # a frozen camera: not fresh, and no decision from it
            self.repeated_frames += 1
        elif blank(image):
            skipped = "blank"      # black or white: nothing to see, so nothing seen is clear
            self.blank_frames += 1
        if skipped:
            if stats is not None:
                stats.skipped += 1
            safe = self._decide()
            sent = self._send(safe)
            self._emit(frame, None, safe, sent, {"frame": frame.index, "t_s": round(frame.t_s, 6),
                                                 "skipped": skipped,
                                                 "sent": _sent_json(safe, sent)}, skipped=skipped)
            return
        assert image is not None
        try:
            result = self.pipeline.process(image, frame.t_s, frame.index, self._attitude(frame, arrived))
        except Exception as exc:
            if self._failing:  # the traceback once per run of failures, then one line each
                log.error("the pipeline failed again on frame %d: %s", frame.index, exc)
            else:
                log.exception("the pipeline failed on frame %d: hovering", frame.index)
            self._failing = True
            self.perception_errors += 1
            with self._lock:
                self.failsafe.perception(False)
            safe = self._decide()
            sent = self._send(safe)
            error = f"{type(exc).__name__}: {exc}"
            self._emit(frame, None, safe, sent, {"frame": frame.index, "t_s": round(frame.t_s, 6),
                                                 "error": error, "sent": _sent_json(safe, sent)},
                       error=error)
            return
        self._failing = False
        self._last_image, self._last_stamp = image.copy(), frame.t_s  # a source may reuse it
        with self._lock:  # one update: a fresh frame never pairs with an old decision
            self.failsafe.frame_arrived(arrived)
            self.failsafe.perception(True)
            self._control = result.control
        self.processed += 1
        if stats is not None:
            stats.add(result)
        safe = self._decide()
        sent = self._send(safe)
        if self.vehicle is not None and not self.dry_run:
            try:
                self.vehicle.report_obstacles(result.obstacles, int(image.shape[1]),
                                              self.config.decision.cruise_mps)
            except Exception:
                log.exception("report_obstacles failed")
        record = result.to_json()
        record["sent"] = _sent_json(safe, sent)
        self._emit(frame, result, safe, sent, record)
        if self.on_frame is not None:
            self.on_frame(result, safe)

    # -- the flight ----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Fly until landing; returns the summary (also written as ``summary.json``)."""
        if self.out is not None:
            prepare_dir(self.out, FLY_OUTPUTS)
        stats = RunStats(source=self.source.name, mode=self.pipeline.mode.value)
        old_handler = None
        if (self.clock.realtime and self.handle_signals
                and threading.current_thread() is threading.main_thread()):
            old_handler = signal.signal(signal.SIGTERM, lambda *_: self._stop_by("SIGTERM"))
        frames_thread = threading.Thread(target=self._read_frames, name="frames", daemon=True)
        cmd_thread = threading.Thread(target=self._command_loop, name="commands", daemon=True)
        jsonl: JsonlWriter | None = None
        jsonl_observer: JsonlObserver | None = None
        try:
            if self.out is not None:
                jsonl = JsonlWriter(self.out / "frames.jsonl")
                jsonl_observer = JsonlObserver(jsonl)
                self.observers.insert(0, jsonl_observer)
                self._sent_file = JsonlWriter(self.out / "sent.jsonl")
            if not self.wait_first_frame:
                self._take_off()
            self._t0 = self.clock.now()
            with self._lock:
                self.failsafe.started = self._t0
            if not self.clock.realtime:
                self._run_stepped(stats)
            else:
                # frames from now on: a clip starts when the flight does, and a live camera's
                # view of the take-off does not reach the pipeline
                frames_thread.start()
                cmd_thread.start()
                self._main_loop(stats)
                while cmd_thread.is_alive():  # landing; a second Ctrl-C does not abandon it
                    try:
                        cmd_thread.join(0.1)
                    except KeyboardInterrupt as exc:
                        self._stop_by(getattr(exc, "signame", "SIGINT"), _signal_reason(exc))
        finally:
            self.stop("flight ended")
            if old_handler is not None:
                signal.signal(signal.SIGTERM, old_handler)
            self.mailbox.close()
            if frames_thread.is_alive():
                if self.source.live:  # a live source waits for frames forever: end it
                    self.source.close()
                frames_thread.join(timeout=2.0)
            if jsonl_observer is not None:
                self.observers.remove(jsonl_observer)
            for stream in (jsonl, self._sent_file):
                if stream is not None:
                    stream.close()
            self._sent_file = None
        stats.wall_s = self.clock.now() - self._t0
        summary = stats.to_json()
        summary["flight"] = self._flight_summary()
        summary["ended"] = self.ended or "complete"
        if self.out is not None:
            write_json(self.out / "summary.json", summary, indent=2)
        return summary

    def _take_off(self) -> None:
        if not self.takeoff or self.dry_run:
            return
        assert self.vehicle is not None
        log.info("taking off")
        try:
            self.vehicle.takeoff()
        except KeyboardInterrupt as exc:
            self._stop_by(getattr(exc, "signame", "SIGINT"),
                          f"{_signal_reason(exc)} during take-off")
        except Exception:
            # it may be partly up (armed, climbing): bring it down, then report
            log.error("take-off failed: landing")
            self._land("take-off failed")
            raise

    def _main_loop(self, stats: RunStats) -> None:
        poll_s = min(0.05, self.config.safety.stale_after_s / 3.0)
        while not self._done.is_set():
            try:
                if self.duration_s is not None and self.t_s >= self.duration_s:
                    self.stop(f"flight time of {self.duration_s:g} s reached")
                frame = self.mailbox.get(timeout_s=poll_s)
                if frame is None:
                    if self.mailbox.closed:
                        self.stop(self._source_error or "end of the source")
                        self._done.wait(poll_s)
                    continue
                if self._stop_reason:
                    continue
                # its age counts from when it arrived, not from when the pipeline got to it
                arrived = self._arrivals.pop(frame.index, self.clock.now())
                self.process(frame, arrived, stats)
            except KeyboardInterrupt as exc:
                self._stop_by(getattr(exc, "signame", "SIGINT"), _signal_reason(exc))

    def _run_stepped(self, stats: RunStats) -> None:
        """The loop in simulated time: one pass per clock step, single-threaded."""
        clock = self.clock
        assert isinstance(clock, SimClock) and isinstance(self.source, SimulatedSource)
        period = 1.0 / self.config.safety.command_rate_hz
        next_tick = clock.now()
        try:
            while True:
                now = clock.now()
                if self.duration_s is not None and now - self._t0 >= self.duration_s - 1e-9:
                    self.stop(f"flight time of {self.duration_s:g} s reached")
                if not self._stop_reason:
                    frame = self.source.poll(now)
                    if frame is not None:  # stamped on this clock: its age counts from capture
                        self.process(frame, min(now, frame.t_s), stats)
                if self._stop_reason or now >= next_tick - 1e-9:
                    if self.tick().health is Health.LANDING:
                        return
                    while next_tick <= now + 1e-9:
                        next_tick += period
                clock.step()
        finally:
            self._done.set()

    def _flight_summary(self) -> dict[str, Any]:
        times = self.tick_times
        rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 else None
        return {
            "vehicle": getattr(self.vehicle, "name", None),
            "dry_run": self.dry_run,
            "sent": dict(self.sent_counts),
            "health": dict(self.health_counts),
            "health_changes": [list(c) for c in self.health_changes],
            "sends": len(self.sent_times),
            "command_rate_hz": round(rate, 2) if rate else None,
            "processed": self.processed,
            "perception_errors": self.perception_errors,
            "repeated_frames": self.repeated_frames,
            "blank_frames": self.blank_frames,
            "refused_frames": self.refused_frames,
            "refused": self.refused,
            "dropped_frames": self.mailbox.dropped,
            "first_fault": self.first_hover,
            "land_reason": self.land_reason,
            "land_error": self.land_error,
            "landed_at_s": self.landed_at_s,
        }
