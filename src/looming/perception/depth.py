"""Depth segmentation by flow magnitude (thesis 4.4): fast points are near, slow ones far.

The thesis splits the motion vectors into bins by length. Lengths in pixels depend on the frame
rate and the drone's speed, so the bins here are relative: a point is near when its flow is at
least ``near_ratio`` times the frame's reference flow (a percentile, the median by default) and at least ``min_flow_px_s`` px per second.
"""

from __future__ import annotations

import numpy as np

from looming.config import DepthConfig
from looming.perception.base import Stage


class Depth(Stage):
    """``process(prev_points, points, dt_s)`` -> (near ``(N,) bool``, flow ``(N,) float32`` px/s)."""

    name = "depth"

    def __init__(self, cfg: DepthConfig) -> None:
        self.cfg = cfg

    def process(self, prev_points: np.ndarray, points: np.ndarray,
                dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        if points.shape[0] == 0:
            return np.zeros(0, bool), np.zeros(0, np.float32)
        speed = (np.hypot(*(points - prev_points).T) / max(dt_s, 1e-6)).astype(np.float32)
        reference = float(np.percentile(speed, self.cfg.reference_percentile))
        threshold = max(self.cfg.near_ratio * reference, self.cfg.min_flow_px_s)
        return speed >= threshold, speed
