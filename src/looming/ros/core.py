"""The avoidance loop of a live ROS node, without ROS: latest-frame mailbox, a worker thread
running the pipeline, and the fail-safe that decides what is sent.

The middleware layer (:mod:`looming.ros.ros2_node`, :mod:`looming.ros.ros1_node`) calls
:meth:`AvoidanceCore.put` from its image callback (cheap: it only replaces the newest frame),
calls :meth:`AvoidanceCore.tick` from a timer at ``safety.command_rate_hz`` and publishes what it
returns. The pipeline never runs in a middleware callback, and a slow pipeline drops frames
instead of building a backlog.

Freshness is judged by the monotonic *arrival* time of the frame whose decision is held (message
stamps may come from another clock, or from a recording): a frame that arrived more than
``safety.stale_after_s`` ago, or a pipeline that raised, gives a hover; a fault lasting
``safety.land_after_s`` gives a landing, which latches. The fault clock starts with the first
frame: before any frame the core asks for a hover and never a landing (the vehicle is not yet
flying; the node takes off, when asked to, on the first frame).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import Protocol

import numpy as np

from looming.config import Config, Mode
from looming.control.failsafe import FailSafe, Health, SafeOutput
from looming.perception.pipeline import Pipeline
from looming.sources.base import Frame, Source
from looming.sources.mailbox import LatestFrame
from looming.types import Command, ControlOutput, FrameResult, Velocity

log = logging.getLogger(__name__)

#: how long the worker waits for a frame before checking whether it should stop, s.
WORKER_POLL_S = 0.1


class AvoidanceCore:
    """Pipeline + fail-safe over a live image stream.

    Args:
        config: looming configuration (``safety`` gives the fail-safe times).
        mode: pipeline mode (``proposed``, ``no-foreground``, ...).
        on_result: called from the worker thread with each :class:`FrameResult` (publish the
            obstacles there); exceptions in it are logged, not raised.
        clock: monotonic clock, s.
    """

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED,
                 on_result: Callable[[FrameResult], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.config = (config or Config()).validate()
        self.pipeline = Pipeline(self.config, mode)
        self.on_result = on_result
        self.clock = clock
        self.mailbox = LatestFrame()
        self.failsafe: FailSafe | None = None
        self.processed = 0
        self.errors = 0
        self.duplicates = 0
        self.first_frame = threading.Event()
        self._lock = threading.Lock()
        self._arrival: dict[int, float] = {}
        self._index = 0
        self._last_t_s: float | None = None
        self._control: ControlOutput | None = None
        self._pending_land: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- middleware side -------------------------------------------------------------------------
    def put(self, image: np.ndarray, t_s: float) -> None:
        """A new image (BGR or grey ``uint8``) stamped ``t_s`` seconds arrived. Cheap; any thread."""
        now = self.clock()
        with self._lock:
            index = self._index
            self._index += 1
            self._arrival[index] = now
            for old in [i for i in self._arrival if i < index - 8]:
                del self._arrival[old]
            if self.failsafe is None:
                s = self.config.safety
                self.failsafe = FailSafe(s.stale_after_s, s.land_after_s, clock=self.clock)
                if self._pending_land:
                    self.failsafe.land(self._pending_land)
        self.mailbox.put(Frame(image, t_s, index))
        self.first_frame.set()

    def tick(self, now: float | None = None) -> SafeOutput:
        """What may be sent now (call at ``safety.command_rate_hz``)."""
        with self._lock:
            failsafe, control = self.failsafe, self._control
        if failsafe is None:
            if self._pending_land:
                return SafeOutput(ControlOutput(Command.LAND, Velocity()), Health.LANDING,
                                  self._pending_land)
            return SafeOutput(ControlOutput.hover(), Health.STALE, "waiting for the first frame")
        return failsafe.output(control, now)

    def land(self, reason: str) -> None:
        """Land now and stay landing (end of the stream, Ctrl-C, SIGTERM)."""
        with self._lock:
            if self.failsafe is None:
                self._pending_land = self._pending_land or reason
            else:
                self.failsafe.land(reason)

    @property
    def landing(self) -> bool:
        return bool(self._pending_land) or (self.failsafe is not None and self.failsafe.landing)

    @property
    def dropped(self) -> int:
        """Frames replaced in the mailbox before the worker took them."""
        return self.mailbox.dropped

    # -- worker ----------------------------------------------------------------------------------
    def start(self) -> None:
        """Start the worker thread (idempotent)."""
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="looming-pipeline", daemon=True)
            self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the worker thread."""
        self._stop.set()
        self.mailbox.close()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)

    def _run(self) -> None:
        while not self._stop.is_set():
            frame = self.mailbox.get(timeout_s=WORKER_POLL_S)
            if frame is None or frame.image is None:
                continue
            self.process(frame)

    def process(self, frame: Frame) -> FrameResult | None:
        """Run the pipeline on one frame and hand the decision to the fail-safe (the worker calls
        this; call it directly to drive the core synchronously)."""
        with self._lock:
            arrival = self._arrival.pop(frame.index, self.clock())
        if self._last_t_s is not None and frame.t_s == self._last_t_s:
            self.duplicates += 1
            log.debug("skipping frame %d: same stamp %.6f s as the last one", frame.index, frame.t_s)
            return None
        self._last_t_s = frame.t_s
        assert frame.image is not None
        try:
            result = self.pipeline.process(frame.image, frame.t_s, frame.index)
        except Exception:  # a pipeline bug must not take the node down: hover, then land
            self.errors += 1
            log.exception("the pipeline failed on frame %d", frame.index)
            with self._lock:
                if self.failsafe is not None:
                    self.failsafe.perception(False)
            return None
        with self._lock:
            self._control = result.control
            if self.failsafe is not None:
                self.failsafe.perception(True)
                self.failsafe.frame_arrived(arrival)
        self.processed += 1
        if self.on_result is not None:
            try:
                self.on_result(result)
            except Exception:
                log.exception("publishing the result of frame %d failed", frame.index)
        return result


class CommandSink(Protocol):
    """Where a node's commands go (a ROS publisher set)."""

    def velocity(self, velocity: Velocity) -> None: ...

    def takeoff(self) -> None: ...

    def land(self) -> None: ...


#: while landing, the land command is repeated this often (a lost message must not leave the
#: vehicle hovering), s.
LAND_REPEAT_S = 1.0


class CommandLoop:
    """One timer tick of a node: ask the core, then send a clamped velocity, a takeoff (once, on
    the first frame, when asked to) or a landing (zero velocity and a repeated land command).

    Args:
        core: the avoidance core.
        sink: the node's publishers.
        takeoff: send a takeoff when the first frame arrives.
    """

    def __init__(self, core: AvoidanceCore, sink: CommandSink, takeoff: bool = False) -> None:
        self.core = core
        self.sink = sink
        self.want_takeoff = takeoff
        self.took_off = False
        self.land_sent_s: float | None = None
        self.last: SafeOutput | None = None

    def tick(self, now: float | None = None) -> SafeOutput:
        now = self.core.clock() if now is None else now
        out = self.core.tick(now)
        if out.health is Health.LANDING:
            self.sink.velocity(Velocity())
            if self.land_sent_s is None or now - self.land_sent_s >= LAND_REPEAT_S:
                self.sink.land()
                self.land_sent_s = now
        else:
            if self.want_takeoff and not self.took_off and self.core.first_frame.is_set():
                log.info("first frame: taking off")
                self.sink.takeoff()
                self.took_off = True
            d = self.core.config.decision
            self.sink.velocity(out.control.velocity.clamped(d.max_speed_mps, d.max_vz_mps,
                                                            d.max_yaw_rate_radps))
        if self.last is None or out.health is not self.last.health:
            log.info("health %s%s", out.health.value, f": {out.reason}" if out.reason else "")
        self.last = out
        return out

    @property
    def landed(self) -> bool:
        """A land command has been sent."""
        return self.land_sent_s is not None


class RosImageSource(Source):
    """A live source fed by a ROS image subscription (latest-frame: a slow consumer drops frames,
    never queues them). Ends when closed, or when no frame came for ``timeout_s``.

    Feed it with :meth:`put` from the subscription callback.
    """

    live = True

    def __init__(self, name: str, timeout_s: float = 5.0) -> None:
        self.name = name
        self.timeout_s = timeout_s
        self.latest = LatestFrame()
        self._index = 0

    def put(self, image: np.ndarray, t_s: float) -> None:
        self.latest.put(Frame(image, t_s, self._index))
        self._index += 1

    def frames(self) -> Iterator[Frame]:
        while True:
            frame = self.latest.get(timeout_s=self.timeout_s)
            if frame is None:
                if self._index == 0:
                    log.warning("no image on %s within %.1f s", self.name, self.timeout_s)
                return
            yield frame

    def close(self) -> None:
        self.latest.close()
