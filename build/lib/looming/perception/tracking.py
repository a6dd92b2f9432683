"""Pyramidal Lucas-Kanade tracking (thesis 4.2, Bouguet's algorithm, Fig. 3.5) with a
forward-backward check."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from looming.config import TrackingConfig
from looming.perception.base import FrameState, Stage


def mean_grey(grey: np.ndarray) -> float:
    """The mean grey level of ``grey`` (``cv2.mean``: the same value as ``grey.mean()`` for
    ``uint8``, without numpy's temporary array)."""
    return float(cv2.mean(grey)[0])


def match_gain(prev_grey: np.ndarray, grey: np.ndarray, m_prev: float | None = None,
               m_now: float | None = None) -> np.ndarray:
    """``prev_grey`` scaled by the ratio of the two frames' mean brightness (an exposure or gain
    change multiplies every pixel; LK assumes constant brightness). ``m_prev`` and ``m_now`` are
    the frames' means when the caller has them."""
    m_prev = mean_grey(prev_grey) if m_prev is None else m_prev
    m_now = mean_grey(grey) if m_now is None else m_now
    if m_prev < 1.0 or abs(m_now / m_prev - 1.0) < 0.01:
        return prev_grey
    return cv2.convertScaleAbs(prev_grey, alpha=m_now / m_prev)


@dataclass(frozen=True)
class TrackingResult:
    """The tracking stage's result.

    Attributes:
        tried: ``(N, 2) float32`` the points the previous frame handed on, px.
        ok: ``(N,) bool`` which of them were tracked into this frame.
        prev_points: ``(K, 2) float32`` the tracked ones in the previous frame, px.
        points: ``(K, 2) float32`` the same points in this frame, px.
        ids: ``(K,) int64`` their track ids.
    """

    tried: np.ndarray
    ok: np.ndarray
    prev_points: np.ndarray
    points: np.ndarray
    ids: np.ndarray


def _no_tracks() -> TrackingResult:
    empty = np.empty((0, 2), np.float32)
    return TrackingResult(empty, np.zeros(0, bool), empty, empty, np.empty(0, np.int64))


class Tracking(Stage[TrackingResult]):
    """Tracks the points the previous frame handed on (``FrameState.next_points``) into this one.

    ``track(prev_grey, grey, points)`` -> (ok ``(N,) bool``, new positions ``(N, 2)``). A point is
    kept when LK converged (status 1) both ways, the backward track returns within ``fb_max_px``
    of where it started, and it stays inside the image.
    """

    name = "tracking"
    section = "tracking"

    def __init__(self, cfg: TrackingConfig) -> None:
        self.cfg = cfg
        self._criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT,
                          cfg.max_iterations, cfg.epsilon)
        self._last: tuple[np.ndarray, float] | None = None  # the last frame seen and its mean

    def reset(self) -> None:
        self._last = None

    def _lk(self, a: np.ndarray, b: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self.cfg.window_px
        nxt, status, _err = cv2.calcOpticalFlowPyrLK(
            a, b, pts.reshape(-1, 1, 2), None, winSize=(w, w), maxLevel=self.cfg.max_level,
            criteria=self._criteria,
        )
        return nxt.reshape(-1, 2), status.reshape(-1).astype(bool)

    def process(self, frame: FrameState) -> TrackingResult:
        prev = frame.previous
        if prev is None or prev.next_points.shape[0] == 0:
            return _no_tracks()
        ok, nxt = self.track(prev.grey, frame.grey, prev.next_points)
        return TrackingResult(prev.next_points, ok, prev.next_points[ok], nxt[ok],
                              prev.next_ids[ok])

    def track(self, prev_grey: np.ndarray, grey: np.ndarray,
              points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track ``points`` (``(N, 2) float32``, px) from ``prev_grey`` into ``grey``."""
        n = points.shape[0]
        if n == 0:
            return np.zeros(0, bool), np.empty((0, 2), np.float32)
        pts = np.ascontiguousarray(points, dtype=np.float32)
        if self.cfg.gain_compensation:
            # each frame's mean is computed once: this frame is the next call's previous one
            last = self._last
            m_prev = last[1] if last is not None and last[0] is prev_grey else None
            m_now = mean_grey(grey)
            self._last = (grey, m_now)
            prev_grey = match_gain(prev_grey, grey, m_prev, m_now)
        nxt, ok = self._lk(prev_grey, grey, pts)
        if self.cfg.fb_max_px > 0:
            back, ok_back = self._lk(grey, prev_grey, nxt)
            fb = np.hypot(*(back - pts).T)
            ok &= ok_back & (fb <= self.cfg.fb_max_px)
        h, w = grey.shape[:2]
        ok &= (nxt[:, 0] >= 0) & (nxt[:, 0] < w) & (nxt[:, 1] >= 0) & (nxt[:, 1] < h)
        return ok, nxt.astype(np.float32)
