"""Recording off the flight loop's thread: ``submit`` never waits for a slow recorder, the oldest
waiting frame is dropped and counted, the newest is kept; ``lossless`` keeps every frame; a
failing recorder is reported and does not stop the others."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from looming.errors import MissingDependencyError
from looming.record import Background, FrameRecord, Recorder, RecordOptions
from looming.types import ControlOutput, FrameResult, Threat


def _result(i):
    z = np.zeros((0, 2), np.float32)
    return FrameResult(frame=i, t_s=i / 30, mask=None, points=z, prev_points=z,
                       near=np.zeros(0, bool), features=z, clusters=(), obstacles=(),
                       threat=Threat(), control=ControlOutput.hover())


class Blocked(Recorder):
    """Writes nothing until ``go`` is set; keeps the frame indices it wrote."""

    name = "blocked"

    def __init__(self):
        self.go = threading.Event()
        self.started = threading.Event()
        self.frames = []
        self.closed = False

    def write(self, record):
        self.started.set()
        self.go.wait(10)
        self.frames.append(record.result.frame)

    def close(self):
        self.closed = True


def _submit_all(bg, n):
    """Submit n frames from another thread; True when every submit returned within 5 s."""
    t = threading.Thread(target=lambda: [bg.submit(FrameRecord(None, _result(i)))
                                         for i in range(n)])
    t.start()
    t.join(5)
    return not t.is_alive()


def test_submit_never_waits_for_a_stuck_recorder_and_drops_the_oldest():
    rec = Blocked()
    bg = Background([rec], buffer_frames=4)
    bg.submit(FrameRecord(None, _result(-1)))
    assert rec.started.wait(5)  # the recorder is now stuck in frame -1
    assert _submit_all(bg, 50)  # the flight loop went on
    assert bg.submitted == 51 and bg.dropped == 46
    rec.go.set()
    bg.close()
    assert rec.frames == [-1, 46, 47, 48, 49]  # the newest frames, in order
    assert bg.written + bg.dropped == bg.submitted
    assert rec.closed
    assert bg.summary()["dropped"] == 46


def test_lossless_keeps_every_frame_by_waiting():
    rec = Blocked()
    bg = Background([rec], buffer_frames=2, lossless=True)
    t = threading.Thread(target=lambda: [bg.submit(FrameRecord(None, _result(i)))
                                         for i in range(10)])
    t.start()
    t.join(0.5)
    assert t.is_alive()  # it waits for room
    rec.go.set()
    t.join(5)
    bg.close()
    assert rec.frames == list(range(10)) and bg.dropped == 0


def test_a_failing_recorder_is_reported_and_the_others_go_on():
    class Broken(Recorder):
        name = "broken"

        def write(self, record):
            raise OSError("disk full")

    good = Blocked()
    good.go.set()
    bg = Background([Broken(), good], lossless=True)
    for i in range(3):
        bg.submit(FrameRecord(None, _result(i)))
    bg.close()
    assert good.frames == [0, 1, 2]
    assert bg.summary()["errors"] == {"broken": "OSError: disk full"}


def test_with_priority_nice_the_recording_thread_runs_lower():
    import os
    import sys

    if not sys.platform.startswith("linux"):
        pytest.skip("thread priorities by id are Linux's")
    seen = {}

    class Nice(Recorder):
        name = "nice"

        def write(self, record):
            seen["nice"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    base = os.getpriority(os.PRIO_PROCESS, 0)
    bg = Background([Nice()], lossless=True, priority="nice")
    bg.submit(FrameRecord(None, _result(0)))
    bg.close()
    assert seen["nice"] == min(19, base + 10)
    assert os.getpriority(os.PRIO_PROCESS, 0) == base  # the flight loop's thread is untouched


@pytest.mark.parametrize(("module", "opts", "extra"), [
    ("foxglove", RecordOptions(mcap="x.mcap"), "looming[foxglove]"),
    ("foxglove", RecordOptions(foxglove=True), "looming[foxglove]"),
    ("rerun", RecordOptions(rerun_save="x.rrd"), "looming[rerun]"),
], ids=["record", "foxglove", "rerun"])
def test_a_missing_sdk_names_the_extra(monkeypatch, module, opts, extra):
    import sys

    monkeypatch.setitem(sys.modules, module, None)  # as if not installed
    with pytest.raises(MissingDependencyError, match=extra.replace("[", r"\[").replace("]", r"\]")):
        opts.recorders()


def test_the_cli_says_which_extra_to_install(monkeypatch, tmp_path, capsys):
    import sys

    from looming._cli.main import main

    monkeypatch.setitem(sys.modules, "rerun", None)
    code = main(["run", "synthetic", "--out", str(tmp_path), "--no-progress",
                 "--rerun-save", str(tmp_path / "x.rrd")])
    assert code == 2
    err = capsys.readouterr().err
    assert "pip install 'looming[rerun]'" in err and "Traceback" not in err


@pytest.mark.parametrize(("priority", "policy", "prio"), [
    ("below", "SCHED_FIFO", 1), ("nice", "SCHED_OTHER", 0), ("same", "SCHED_FIFO", 2)])
def test_under_a_real_time_loop(priority, policy, prio):
    """One real-time step below the loop by default (never preempting it, never left holding the
    GIL behind the machine's other work); ``nice``: not real-time at all."""
    import os
    import sys

    if not sys.platform.startswith("linux"):
        pytest.skip("per-thread scheduling by id is Linux's")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(2))
    except PermissionError:
        pytest.skip("needs the right to use SCHED_FIFO (root or CAP_SYS_NICE)")
    seen = {}

    class Policy(Recorder):
        name = "policy"

        def write(self, record):
            tid = threading.get_native_id()
            seen["policy"] = os.sched_getscheduler(tid)
            seen["prio"] = os.sched_getparam(tid).sched_priority

    try:
        bg = Background([Policy()], lossless=True, priority=priority)
        bg.submit(FrameRecord(None, _result(0)))
        bg.close()
        assert os.sched_getscheduler(0) == os.SCHED_FIFO  # the loop's thread is untouched
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    assert (seen["policy"], seen["prio"]) == (getattr(os, policy), prio)


def test_a_normal_loop_keeps_its_priority_for_the_recorders():
    import os

    seen = {}

    class Nice(Recorder):
        name = "nice"

        def write(self, record):
            seen["nice"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    bg = Background([Nice()], lossless=True)
    bg.submit(FrameRecord(None, _result(0)))
    bg.close()
    assert seen["nice"] == os.getpriority(os.PRIO_PROCESS, 0)
