"""Recording off the flight loop's thread.

:class:`Background` owns one thread and a small bounded buffer. :meth:`Background.submit` is what
the flight loop calls: it appends a reference and returns at once. When the recorders fall
behind and the buffer is full, the *oldest* waiting frame is dropped (and counted), as the
latest-frame mailbox does for the camera: a live view shows the newest frame, and the flight loop
never waits for a disk or a network. For an offline run (a file read as fast as the pipeline
goes) ``lossless=True`` makes :meth:`submit` wait for room instead, so that the recording holds
every frame.

The recording thread's priority (``priority``): by default one step *below* the thread that
creates it when that one runs real-time (``chrt -f 10``: the recorders get ``SCHED_FIFO`` 9), and
the same as it otherwise. Not lower: the recorders hold Python's GIL while they build messages,
and a recording thread that the kernel leaves waiting for the CPU while it holds the GIL stalls
the flight loop with it (measured in docs/performance.md). ``priority="nice"`` asks for ``nice``
+10 (and the normal scheduler) instead.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from collections import deque
from collections.abc import Sequence
from typing import Any

from looming.record.frame import FrameRecord, Recorder, Scene

log = logging.getLogger(__name__)

#: frames that may wait for the recorders before the oldest is dropped.
DEFAULT_BUFFER_FRAMES = 4
#: the niceness added with ``priority="nice"`` (Linux; higher is lower priority).
RECORD_NICE = 10
PRIORITIES = ("below", "nice", "same")


class Background:
    """Runs ``recorders`` on one thread, fed by :meth:`submit`.

    Args:
        recorders: what to write each frame to, in order.
        buffer_frames: frames that may wait before the oldest is dropped.
        lossless: wait for room instead of dropping (offline runs).
        priority: ``below`` (one real-time step below the creating thread, or the same when that
            one is not real-time), ``nice`` (+10, never real-time) or ``same``.

    Use as a context manager or call :meth:`close`; both wait until the buffer is written.
    """

    def __init__(self, recorders: Sequence[Recorder], buffer_frames: int = DEFAULT_BUFFER_FRAMES,
                 lossless: bool = False, priority: str = "below") -> None:
        if buffer_frames < 1:
            raise ValueError("buffer_frames must be at least 1")
        self.recorders = list(recorders)
        self.buffer_frames = buffer_frames
        self.lossless = lossless
        if priority not in PRIORITIES:
            raise ValueError(f"priority must be one of {', '.join(PRIORITIES)}, got {priority!r}")
        self.priority = priority
        self._creator_tid = threading.get_native_id()
        self._queue: deque[FrameRecord | Scene] = deque()
        self._cond = threading.Condition()
        self._closed = False
        self.submitted = 0
        self.written = 0
        self.dropped = 0
        self.errors: dict[str, str] = {}
        self._thread = threading.Thread(target=self._run, name="looming-record", daemon=True)
        self._thread.start()

    # -- the flight loop's side ----------------------------------------------------------------
    def submit(self, record: FrameRecord) -> None:
        """Hand over one frame (cheap; never blocks unless ``lossless``)."""
        with self._cond:
            if self._closed:
                return
            self.submitted += 1
            if self.lossless:
                self._cond.wait_for(lambda: len(self._queue) < self.buffer_frames or self._closed)
            elif len(self._queue) >= self.buffer_frames:
                for i, item in enumerate(self._queue):  # drop the oldest frame (not the scene)
                    if isinstance(item, FrameRecord):
                        del self._queue[i]
                        self.dropped += 1
                        break
            self._queue.append(record)
            self._cond.notify_all()

    def scene(self, scene: Scene) -> None:
        """Hand over the static world (never dropped)."""
        with self._cond:
            self._queue.append(scene)
            self._cond.notify_all()

    # -- the recording thread ------------------------------------------------------------------
    def _set_priority(self) -> None:
        if self.priority == "same" or not sys.platform.startswith("linux"):
            return
        tid = threading.get_native_id()  # on Linux a thread's id names it for these calls
        try:
            policy = os.sched_getscheduler(self._creator_tid)
            realtime = policy in (os.SCHED_FIFO, os.SCHED_RR)
            if self.priority == "below":
                if realtime:
                    prio = os.sched_getparam(self._creator_tid).sched_priority
                    if prio > 1:
                        os.sched_setscheduler(tid, policy, os.sched_param(prio - 1))
                    else:
                        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                return
            if os.sched_getscheduler(tid) in (os.SCHED_FIFO, os.SCHED_RR):
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            os.setpriority(os.PRIO_PROCESS, tid,
                           min(19, os.getpriority(os.PRIO_PROCESS, tid) + RECORD_NICE))
        except OSError as exc:  # pragma: no cover - a container may refuse
            log.debug("could not set the recording thread's priority: %s", exc)

    def _run(self) -> None:
        self._set_priority()
        while True:
            with self._cond:
                self._cond.wait_for(lambda: bool(self._queue) or self._closed)
                if not self._queue:
                    return
                item = self._queue.popleft()
                self._cond.notify_all()
            for rec in self.recorders:
                if rec.name in self.errors:
                    continue
                try:
                    if isinstance(item, Scene):
                        rec.scene(item)
                    else:
                        rec.write(item)
                except Exception as exc:  # a broken recorder must not end the flight
                    log.exception("the %s recorder failed: it records nothing more", rec.name)
                    self.errors[rec.name] = f"{type(exc).__name__}: {exc}"
            if isinstance(item, FrameRecord):
                self.written += 1

    def close(self) -> None:
        """Write what is waiting, then close every recorder (idempotent)."""
        with self._cond:
            if self._closed and not self._thread.is_alive():
                return
            self._closed = True
            self._cond.notify_all()
        self._thread.join()
        for rec in self.recorders:
            try:
                rec.close()
            except Exception as exc:
                log.exception("closing the %s recorder failed", rec.name)
                self.errors.setdefault(rec.name, f"{type(exc).__name__}: {exc}")

    def summary(self) -> dict[str, Any]:
        """Counts for ``summary.json``: frames submitted, written, dropped, and failures."""
        return {"recorders": [r.name for r in self.recorders], "submitted": self.submitted,
                "written": self.written, "dropped": self.dropped, "errors": dict(self.errors)}

    def __enter__(self) -> Background:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
