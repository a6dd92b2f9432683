"""Live streams: a slow consumer gets the newest frame and the stale ones are dropped, never
queued (looming.sources.live)."""

import time

import numpy as np
import pytest

from looming.errors import LoomingError
from looming.sources.base import Frame, Source
from looming.sources.live import LiveSource, PacedSource


def _frames(n):
    img = np.zeros((8, 8), np.uint8)
    return [Frame(img, i / 30.0, i) for i in range(n)]


def test_a_slow_consumer_drops_stale_frames_instead_of_building_a_backlog():
    n = 30
    live = LiveSource(PacedSource(_frames(n), rate_hz=400.0, n_frames=n))
    taken = []
    try:
        for frame in live.frames():
            taken.append(frame.index)
            time.sleep(0.02)  # a consumer 8 times slower than the source
    finally:
        live.close()
    assert live.released == n
    assert live.dropped > 0
    assert len(taken) + live.dropped == n  # every frame is either taken or dropped, once
    assert taken == sorted(set(taken))  # always newer than the last one taken
    assert taken[-1] == n - 1  # the newest frame is never lost


def test_live_frames_carry_their_arrival_time():
    live = LiveSource(PacedSource(_frames(5), rate_hz=200.0))
    try:
        stamps = [f.t_s for f in live.frames()]
    finally:
        live.close()
    assert stamps == sorted(stamps)
    assert all(s <= time.monotonic() for s in stamps)
    assert stamps[0] > 1.0  # monotonic clock, not the clip's 0 s


def test_source_times_are_kept_when_asked():
    live = LiveSource(PacedSource(_frames(5), rate_hz=500.0), stamp_arrival=False)
    try:
        frames = list(live.frames())
    finally:
        live.close()
    assert [f.t_s for f in frames] == [f.index / 30.0 for f in frames]


class _Broken(Source):
    name = "broken"

    def frames(self):
        yield Frame(np.zeros((4, 4), np.uint8), 0.0, 0)
        raise LoomingError("camera unplugged")


def test_a_failing_capture_ends_the_stream_and_keeps_the_error():
    live = LiveSource(_Broken())
    try:
        frames = list(live.frames())
    finally:
        live.close()
    assert len(frames) == 1
    assert isinstance(live.error, LoomingError)


def test_paced_source_rejects_a_non_positive_rate():
    with pytest.raises(ValueError, match="rate_hz"):
        PacedSource(_frames(1), rate_hz=0.0)
