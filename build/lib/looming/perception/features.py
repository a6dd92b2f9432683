"""Shi-Tomasi corners inside the foreground mask (thesis 4.2, eq. 18)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from looming.config import FeaturesConfig
from looming.perception.base import FrameState, Stage
from looming.perception.foreground import ForegroundResult
from looming.perception.tracking import TrackingResult
from looming.raster import paint_circles

if TYPE_CHECKING:
    from looming.config import Config


def clear_discs(image: np.ndarray, points: np.ndarray, radius_px: int) -> None:
    """Set to 0 the filled circle of ``radius_px`` around each point, in place: the pixels
    ``cv2.circle(image, p, radius_px, 0, -1)`` would clear, for all points at once.

    Args:
        image: ``(H, W) uint8``, C-contiguous, changed in place.
        points: ``(N, 2) float32`` positions, px.
    """
    paint_circles(image, points, radius_px, 0)


@dataclass(frozen=True)
class FeaturesResult:
    """The features stage's result.

    Attributes:
        points: ``(M, 2) float32`` this frame's corners, px (with ``tracking.persist``, the
            tracked points first, then new corners away from them).
        ids: ``(M,) int64`` their track ids (new corners get new ids).
    """

    points: np.ndarray
    ids: np.ndarray


class Features(Stage[FeaturesResult]):
    """Corners for the next frame's tracking, inside the foreground stage's ``search_mask``.

    With ``tracking.persist`` the tracked points are kept and new corners away from them
    (``min_distance_px``) fill the budget; else every frame's corners are new. The corners are
    handed on to the next frame (``FrameState.next_points``).

    ``detect(grey, mask)`` -> ``(N, 2) float32`` corner positions in px (N <= max_corners).
    With a mask, corners are searched only in the mask's bounding box grown by ``CROP_PAD_PX``
    plus the block size: the corner score (Sobel 3x3, then a ``block_size`` box), its 3x3 local
    maximum and the minimum-distance grid see the same pixels there as on the whole frame, so the
    corners are the same, for the cost of the box instead of the frame.
    """

    name = "features"
    section = "features"
    #: margin around the mask's bounding box, px (beyond the corner score's reach of 3 px).
    CROP_PAD_PX = 3
    #: crop only when the box is at most this fraction of the frame (else the crop saves little).
    CROP_MAX_FRACTION = 0.8

    def __init__(self, cfg: FeaturesConfig, persist: bool = True) -> None:
        self.cfg = cfg
        self.persist = persist
        self._next_id = 0  # track ids keep growing across resets (unique over the run)

    @classmethod
    def from_config(cls, config: Config) -> Features:
        return cls(config.features, persist=config.tracking.persist)

    def process(self, frame: FrameState) -> FeaturesResult:
        mask = frame.get("foreground", ForegroundResult).search_mask
        tracks = frame.get("tracking", TrackingResult)
        pts = tracks.points
        if self.persist and pts.shape[0] > 0:
            feats = self._replenish(frame.grey, mask, pts)
            ids = np.concatenate([tracks.ids, self._new_ids(feats.shape[0] - pts.shape[0])])
        else:
            feats = self.detect(frame.grey, mask)
            ids = self._new_ids(feats.shape[0])
        frame.next_points, frame.next_ids = feats, ids
        return FeaturesResult(feats, ids)

    def _new_ids(self, n: int) -> np.ndarray:
        out = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        return out

    def _replenish(self, grey: np.ndarray, mask: np.ndarray | None, pts: np.ndarray) -> np.ndarray:
        """The tracked points plus new corners away from them, up to the corner budget."""
        budget = self.cfg.max_corners - pts.shape[0]
        if budget <= 0:
            return pts[: self.cfg.max_corners]
        free = (np.full(grey.shape[:2], 255, np.uint8) if mask is None else mask.copy())
        r = max(1, int(round(self.cfg.min_distance_px)))
        clear_discs(free, pts, r)
        new = self.detect(grey, free, max_corners=budget)
        return np.concatenate([pts, new]) if new.shape[0] else pts

    def detect(self, grey: np.ndarray, mask: np.ndarray | None = None,
               max_corners: int | None = None) -> np.ndarray:
        """Shi-Tomasi corners of ``grey`` inside ``mask`` (``None`` = everywhere)."""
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
