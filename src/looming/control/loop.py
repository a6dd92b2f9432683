"""The flight loop: source -> pipeline -> controller -> fail-safe -> vehicle.

Three threads:

* the **frame thread** reads the source into a one-slot :class:`~looming.sources.mailbox.LatestFrame`
  (a slow pipeline drops frames, it never falls behind); a recorded file is played at its own
  frame rate, as a camera would deliver it;
* the **main thread** takes the newest frame, runs the pipeline, and hands the decision to the
  fail-safe (a pipeline exception is a perception fault: hover);
* the **command thread** asks the fail-safe what may be sent, ``safety.command_rate_hz`` times a
  second, and sends it: the current set-point re-sent, hover when frames are stale, perception
  failed or the link is lost, landing when that lasted ``safety.land_after_s``.

The end of the source, Ctrl-C, SIGTERM and ``duration_s`` lead to landing. Every frame's
``FrameResult.to_json()`` goes to ``frames.jsonl`` with what was sent after it (``sent``:
command, velocity, fail-safe health, reason); every command actually sent goes to
``sent.jsonl``; ``summary.json`` holds the run's counts. ``dry_run`` sends nothing and logs what
would have been sent.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from looming.bounds import check_number
from looming.config import Config
from looming.control.failsafe import FailSafe, Health, SafeOutput
from looming.errors import LoomingError
from looming.outputs import JsonlWriter, prepare_dir, write_json
from looming.perception.pipeline import Pipeline
from looming.sources.base import Frame, Source
from looming.sources.mailbox import LatestFrame
from looming.stats import RunStats
from looming.types import Command, ControlOutput, FrameResult, Velocity
from looming.vehicles.base import Vehicle

log = logging.getLogger(__name__)

#: what a flight writes; an earlier flight's files in the same folder are removed first.
FLY_OUTPUTS = ("frames.jsonl", "sent.jsonl", "summary.json")
#: the range of ``duration_s`` (``looming fly --duration``): a limit that is always on.
MIN_DURATION_S, MAX_DURATION_S = 0.1, 86400.0


def _signal_reason(exc: KeyboardInterrupt) -> str:
    """``Ctrl-C`` for SIGINT, else the signal's name (``SIGHUP``)."""
    name = getattr(exc, "signame", "SIGINT")
    return "Ctrl-C" if name == "SIGINT" else name


def _sent_json(safe: SafeOutput, velocity: Velocity) -> dict[str, Any]:
    return {"command": safe.control.command.value,
            "velocity": [round(v, 4) for v in velocity.as_list()],
            "health": safe.health.value, "reason": safe.reason}


class FlightLoop:
    """One flight. Build it, then :meth:`run` it (blocking); :meth:`stop` lands from anywhere.

    Args:
        pipeline: the perception pipeline (its config's ``decision`` limits clamp every command).
        source: where frames come from (a file, a camera, the vehicle's own video).
        vehicle: a connected vehicle, or ``None`` for a dry run without one.
        config: the configuration (``safety`` section: the fail-safe's timings and rate).
        out_dir: where ``frames.jsonl``, ``sent.jsonl`` and ``summary.json`` go.
        dry_run: send nothing (not even take-off); log what would have been sent.
        takeoff: take off before the loop starts (ignored in a dry run).
        duration_s: land after this long in the air, s (``None``: until the source ends).
        pace: play non-live sources at their frame rate (as a camera would deliver them).
        handle_signals: land on SIGTERM (only from the main thread).
        on_frame: called with each frame's result and what was sent (progress bars).
    """

    def __init__(self, pipeline: Pipeline, source: Source, vehicle: Vehicle | None,
                 config: Config, out_dir: str | Path, *, dry_run: bool = False,
                 takeoff: bool = True, duration_s: float | None = None, pace: bool = True,
                 handle_signals: bool = True,
                 on_frame: Callable[[FrameResult, SafeOutput], None] | None = None) -> None:
        if vehicle is None and not dry_run:
            raise LoomingError("a flight needs a vehicle unless it is a dry run")
        if duration_s is not None:  # NaN would switch the flight-time limit off
            check_number("duration_s", duration_s, MIN_DURATION_S, MAX_DURATION_S, unit="s")
        self.pipeline, self.source, self.vehicle = pipeline, source, vehicle
        self.config = config
        self.out = Path(out_dir)
        self.dry_run, self.takeoff, self.duration_s = dry_run, takeoff, duration_s
        self.pace, self.handle_signals, self.on_frame = pace, handle_signals, on_frame
        s = config.safety
        self.failsafe = FailSafe(s.stale_after_s, s.land_after_s)
        self.mailbox = LatestFrame()
        self._lock = threading.Lock()          # fail-safe state and the current decision
        self._send_lock = threading.Lock()     # vehicle calls and sent.jsonl
        self._control: ControlOutput | None = None
        self._stop_reason: str | None = None
        self._source_error: str | None = None
        self._done = threading.Event()         # the command thread has landed / finished
        self._t0 = time.monotonic()
        self._last_frame_index = -1
        self._arrivals: dict[int, float] = {}   # frame index -> monotonic arrival time
        self._sent_file: JsonlWriter | None = None
        self.sent_counts: Counter[str] = Counter()
        self.health_counts: Counter[str] = Counter()
        self.sent_times: list[float] = []
        self.tick_times: list[float] = []
        self.perception_errors = 0
        self.first_hover: dict[str, Any] | None = None
        self.land_reason = ""
        self.land_error = ""
        #: the stop signal that ended the flight (summary.json ``ended``), or ``""``
        self.ended = ""

    # -- control from outside ----------------------------------------------------------------
    def stop(self, reason: str) -> None:
        """Land as soon as possible (thread- and signal-safe)."""
        self._stop_reason = self._stop_reason or reason

    def _stop_by(self, signame: str, reason: str = "") -> None:
        self.ended = self.ended or signame
        self.stop(reason or signame)

    # -- sending -------------------------------------------------------------------------------
    def _decide(self) -> SafeOutput:
        with self._lock:
            if self._stop_reason and not self.failsafe.landing:
                self.failsafe.land(self._stop_reason)
            if self.vehicle is not None:
                try:
                    link_ok = self.vehicle.state().link_ok
                except Exception:  # a broken adapter is a lost link
                    log.exception("vehicle state failed")
                    link_ok = False
                self.failsafe.link(link_ok)
            return self.failsafe.output(self._control)

    def _send(self, safe: SafeOutput) -> None:
        """Send one fail-safe output (landing is the command thread's, see :meth:`_land`)."""
        d = self.config.decision
        velocity = safe.control.velocity.clamped(d.max_speed_mps, d.max_vz_mps,
                                                 d.max_yaw_rate_radps)
        if safe.control.command is Command.LAND:
            velocity = Velocity()
        with self._send_lock:
            if safe.control.command is not Command.LAND and not self.dry_run:
                assert self.vehicle is not None
                self.vehicle.send_velocity(velocity)
            now = time.monotonic()
            self.sent_times.append(now)
            self.sent_counts[safe.control.command.value] += 1
            if (safe.health is not Health.OK and self.first_hover is None
                    and self.health_counts[Health.OK.value]):
                self.first_hover = {"t_s": round(now - self._t0, 3), "health": safe.health.value,
                                    "reason": safe.reason, "after_frame": self._last_frame_index}
            self.health_counts[safe.health.value] += 1
            if self._sent_file is not None:
                record = {"t_s": round(now - self._t0, 4), "frame": self._last_frame_index,
                          "dry_run": self.dry_run, **_sent_json(safe, velocity)}
                self._sent_file.write(record)
            if self.dry_run:
                log.debug("dry run: would send %s %s", safe.control.command.value, velocity)

    def _land(self, reason: str) -> None:
        self.land_reason = reason
        if self.dry_run or self.vehicle is None:
            log.info("dry run: would land (%s)", reason)
            return
        try:
            self.vehicle.land()
        except Exception as exc:  # keep going: report it, and the vehicle's own fail-safe
            log.error("landing command failed: %s", exc)
            self.land_error = str(exc)

    def _command_loop(self) -> None:
        period = 1.0 / self.config.safety.command_rate_hz
        next_t = time.monotonic()
        try:
            while True:
                safe = self._decide()
                self._send(safe)
                self.tick_times.append(time.monotonic())
                if safe.health is Health.LANDING:
                    self._land(safe.reason)
                    return
                next_t += period
                time.sleep(max(0.0, next_t - time.monotonic()))
        except Exception:
            log.exception("command thread failed: landing")
            self._land("command thread failed")
        finally:
            self._done.set()

    # -- frames --------------------------------------------------------------------------------
    def _read_frames(self) -> None:
        start = time.monotonic()
        try:
            for frame in self.source.frames():
                if self._stop_reason or self.failsafe.landing:
                    break
                if self.pace and not self.source.live:
                    time.sleep(max(0.0, start + frame.t_s - time.monotonic()))
                self._arrivals[frame.index] = time.monotonic()
                self._arrivals.pop(frame.index - 16, None)  # frames dropped unseen
                self.mailbox.put(frame)
        except Exception as exc:
            log.exception("the source failed")
            self._source_error = f"the source failed: {exc}"
        finally:
            self.mailbox.close()

    def _process(self, frame: Frame, arrived: float, jsonl: JsonlWriter, stats: RunStats) -> None:
        stats.frames += 1
        self._last_frame_index = frame.index
        if frame.image is None or frame.image.size == 0:
            stats.skipped += 1
            return
        try:
            result = self.pipeline.process(frame.image, frame.t_s, frame.index)
        except Exception as exc:
            log.exception("the pipeline failed on frame %d: hovering", frame.index)
            self.perception_errors += 1
            with self._lock:
                self.failsafe.perception(False)
            safe = self._decide()
            self._send(safe)
            jsonl.write({"frame": frame.index, "t_s": round(frame.t_s, 6),
                         "error": f"{type(exc).__name__}: {exc}",
                         "sent": _sent_json(safe, safe.control.velocity)})
            return
        with self._lock:  # one update: a fresh frame never pairs with an old decision
            self.failsafe.frame_arrived(arrived)
            self.failsafe.perception(True)
            self._control = result.control
        stats.add(result)
        safe = self._decide()
        self._send(safe)
        if self.vehicle is not None and not self.dry_run:
            try:
                self.vehicle.report_obstacles(result.obstacles, int(frame.image.shape[1]),
                                              self.config.decision.cruise_mps)
            except Exception:
                log.exception("report_obstacles failed")
        d = self.config.decision
        sent_v = safe.control.velocity.clamped(d.max_speed_mps, d.max_vz_mps, d.max_yaw_rate_radps)
        record = result.to_json()
        record["sent"] = _sent_json(safe, sent_v)
        jsonl.write(record)
        if self.on_frame is not None:
            self.on_frame(result, safe)

    # -- the flight ----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Fly until landing; returns the summary (also written as ``summary.json``)."""
        prepare_dir(self.out, FLY_OUTPUTS)
        stats = RunStats(source=self.source.name, mode=self.pipeline.mode.value)
        old_handler = None
        if self.handle_signals and threading.current_thread() is threading.main_thread():
            old_handler = signal.signal(signal.SIGTERM, lambda *_: self._stop_by("SIGTERM"))
        frames_thread = threading.Thread(target=self._read_frames, name="frames", daemon=True)
        cmd_thread = threading.Thread(target=self._command_loop, name="commands", daemon=True)
        try:
            with JsonlWriter(self.out / "frames.jsonl") as jsonl, \
                    JsonlWriter(self.out / "sent.jsonl") as sent_file:
                self._sent_file = sent_file
                if self.takeoff and not self.dry_run:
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
                self._t0 = time.monotonic()
                with self._lock:
                    self.failsafe.started = self._t0
                # frames from now on: a clip starts when the flight does, and a live camera's
                # view of the take-off does not reach the pipeline
                frames_thread.start()
                cmd_thread.start()
                self._main_loop(jsonl, stats)
                while cmd_thread.is_alive():  # landing; a second Ctrl-C does not abandon it
                    try:
                        cmd_thread.join(0.1)
                    except KeyboardInterrupt as exc:
                        self._stop_by(getattr(exc, "signame", "SIGINT"), _signal_reason(exc))
                self._sent_file = None
        finally:
            self.stop("flight ended")
            if old_handler is not None:
                signal.signal(signal.SIGTERM, old_handler)
            self.mailbox.close()
            if frames_thread.is_alive():
                if self.source.live:  # a live source waits for frames forever: end it
                    self.source.close()
                frames_thread.join(timeout=2.0)
        stats.wall_s = time.monotonic() - self._t0
        summary = stats.to_json()
        summary["flight"] = self._flight_summary()
        summary["ended"] = self.ended or "complete"
        write_json(self.out / "summary.json", summary, indent=2)
        return summary

    def _main_loop(self, jsonl: JsonlWriter, stats: RunStats) -> None:
        poll_s = min(0.05, self.config.safety.stale_after_s / 3.0)
        while not self._done.is_set():
            try:
                if self.duration_s is not None and time.monotonic() - self._t0 >= self.duration_s:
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
                arrived = self._arrivals.pop(frame.index, time.monotonic())
                self._process(frame, arrived, jsonl, stats)
            except KeyboardInterrupt as exc:
                self._stop_by(getattr(exc, "signame", "SIGINT"), _signal_reason(exc))

    def _flight_summary(self) -> dict[str, Any]:
        times = self.tick_times
        rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 else None
        return {
            "vehicle": getattr(self.vehicle, "name", None),
            "dry_run": self.dry_run,
            "sent": dict(self.sent_counts),
            "health": dict(self.health_counts),
            "sends": len(self.sent_times),
            "command_rate_hz": round(rate, 2) if rate else None,
            "perception_errors": self.perception_errors,
            "dropped_frames": self.mailbox.dropped,
            "first_fault": self.first_hover,
            "land_reason": self.land_reason,
            "land_error": self.land_error,
        }
