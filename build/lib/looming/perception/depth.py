"""Depth segmentation by flow magnitude (thesis 4.4): fast points are near, slow ones far.

The thesis splits the motion vectors into bins by length. Lengths in pixels depend on the frame
rate and the drone's speed, so the bins here are relative: a point is near when its flow is at
least ``near_ratio`` times the frame's reference flow (a percentile, the median by default) and at least ``min_flow_px_s`` px per second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from looming.config import DepthConfig
from looming.perception.base import FrameState, Stage
from looming.perception.tracking import TrackingResult


@dataclass(frozen=True)
class DepthResult:
    """The depth stage's result.

    Attributes:
        near: ``(K,) bool`` the tracked points in the near (fast) bin.
        speed: ``(K,) float32`` their flow, px/s (zeros when not measured).
    """

    near: np.ndarray
    speed: np.ndarray


class Depth(Stage[DepthResult]):
    """Classes the tracked points (``tracking`` result) near or far.

    ``classify(prev_points, points, dt_s)`` -> (near ``(N,) bool``, flow ``(N,) float32`` px/s).
    """

    name = "depth"
    section = "depth"

    def __init__(self, cfg: DepthConfig) -> None:
        self.cfg = cfg

    def process(self, frame: FrameState) -> DepthResult:
        tracks = frame.get("tracking", TrackingResult)
        if frame.dt_s <= 0:
            return self.off(frame)
        near, speed = self.classify(tracks.prev_points, tracks.points, frame.dt_s)
        return DepthResult(near, speed)

    def off(self, frame: FrameState) -> DepthResult:
        n = frame.get("tracking", TrackingResult).points.shape[0]
        return DepthResult(np.zeros(n, bool), np.zeros(n, np.float32))

    def classify(self, prev_points: np.ndarray, points: np.ndarray,
                 dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Near flags and flow of ``points`` (``(N, 2) float32``, px) against ``prev_points``."""
        if points.shape[0] == 0:
            return np.zeros(0, bool), np.zeros(0, np.float32)
        speed = (np.hypot(*(points - prev_points).T) / max(dt_s, 1e-6)).astype(np.float32)
        reference = float(np.percentile(speed, self.cfg.reference_percentile))
        threshold = max(self.cfg.near_ratio * reference, self.cfg.min_flow_px_s)
        return speed >= threshold, speed
