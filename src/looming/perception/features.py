"""Shi-Tomasi corners inside the foreground mask (thesis 4.2, eq. 18)."""

from __future__ import annotations

import cv2
import numpy as np

from looming.config import FeaturesConfig
from looming.perception.base import Stage


class Features(Stage):
    """``process(grey, mask)`` -> ``(N, 2) float32`` corner positions in px (N <= max_corners).

    With a mask, corners are searched only in the mask's bounding box grown by ``CROP_PAD_PX``
    plus the block size: the corner score (Sobel 3x3, then a ``block_size`` box), its 3x3 local
    maximum and the minimum-distance grid see the same pixels there as on the whole frame, so the
    corners are the same, for the cost of the box instead of the frame.
    """

    name = "features"
    #: margin around the mask's bounding box, px (beyond the corner score's reach of 3 px).
    CROP_PAD_PX = 3
    #: crop only when the box is at most this fraction of the frame (else the crop saves little).
    CROP_MAX_FRACTION = 0.8

    def __init__(self, cfg: FeaturesConfig) -> None:
        self.cfg = cfg

    def process(self, grey: np.ndarray, mask: np.ndarray | None = None,
                max_corners: int | None = None) -> np.ndarray:
        ox = oy = 0
        if mask is not None:
            x, y, w, h = cv2.boundingRect(mask)
            if w == 0 or h == 0:
                return np.empty((0, 2), np.float32)
            H, W = grey.shape[:2]
            pad = self.CROP_PAD_PX + self.cfg.block_size
            x0, y0 = max(0, x - pad), max(0, y - pad)
            x1, y1 = min(W, x + w + pad), min(H, y + h + pad)
            if (x1 - x0) * (y1 - y0) <= self.CROP_MAX_FRACTION * W * H:
                grey, mask, ox, oy = grey[y0:y1, x0:x1], mask[y0:y1, x0:x1], x0, y0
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
        out = corners.reshape(-1, 2).astype(np.float32)
        if ox or oy:
            out += np.array([ox, oy], np.float32)
        return out
