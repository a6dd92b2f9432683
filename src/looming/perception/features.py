"""Shi-Tomasi corners inside the foreground mask (thesis 4.2, eq. 18)."""

from __future__ import annotations

import cv2
import numpy as np

from looming.config import FeaturesConfig
from looming.perception.base import Stage


class Features(Stage):
    """``process(grey, mask)`` -> ``(N, 2) float32`` corner positions in px (N <= max_corners)."""

    name = "features"

    def __init__(self, cfg: FeaturesConfig) -> None:
        self.cfg = cfg

    def process(self, grey: np.ndarray, mask: np.ndarray | None = None,
                max_corners: int | None = None) -> np.ndarray:
        if mask is not None and not mask.any():
            return np.empty((0, 2), np.float32)
        corners = cv2.goodFeaturesToTrack(
            grey,
            maxCorners=self.cfg.max_corners if max_corners is None else max_corners,
            qualityLevel=self.cfg.quality_level,
            minDistance=self.cfg.min_distance_px,
            mask=mask,
            blockSize=self.cfg.block_size,
        )
        if corners is None:
            return np.empty((0, 2), np.float32)
        return corners.reshape(-1, 2).astype(np.float32)
