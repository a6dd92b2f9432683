"""Background/foreground classification with contour filtering (thesis 4.1, Algorithm 1).

The background model is OpenCV's ``BackgroundSubtractorMOG`` (KaewTraKulPong & Bowden, from
opencv-contrib ``cv2.bgsegm``), learning rate 0.1, or MOG2 by name. Inside an optional region of
interest, contours with an area under ``min_contour_area`` (1%) of the region are dropped and the
rest are filled, giving a binary mask.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from looming.config import ForegroundConfig
from looming.errors import ConfigError
from looming.perception.base import FrameState, Stage


def _make_mog(cfg: ForegroundConfig) -> cv2.BackgroundSubtractor:
    if not hasattr(cv2, "bgsegm"):
        raise ConfigError(
            "foreground.method = mog needs cv2.bgsegm from opencv-contrib-python-headless; "
            "uninstall opencv-python and reinstall opencv-contrib-python-headless"
        )
    return cv2.bgsegm.createBackgroundSubtractorMOG(
        history=cfg.history, nmixtures=cfg.mixtures, backgroundRatio=0.7,
        noiseSigma=cfg.noise_sigma,
    )


def _make_mog2(cfg: ForegroundConfig) -> cv2.BackgroundSubtractor:
    sub = cv2.createBackgroundSubtractorMOG2(history=cfg.history, varThreshold=cfg.var_threshold,
                                             detectShadows=False)
    sub.setNMixtures(cfg.mixtures)
    return sub


#: background models by name (``foreground.method``).
BACKGROUND_MODELS: dict[str, Callable[[ForegroundConfig], cv2.BackgroundSubtractor]] = {
    "mog": _make_mog,
    "mog2": _make_mog2,
}


def roi_rect(shape: tuple[int, ...], roi: list[float]) -> tuple[int, int, int, int]:
    """The ROI ``[x, y, w, h]`` (fractions) as a pixel rectangle ``(x, y, w, h)`` of ``shape``."""
    h, w = shape[:2]
    fx, fy, fw, fh = roi
    x0 = int(round(fx * w))
    y0 = int(round(fy * h))
    x1 = min(w, int(round((fx + fw) * w)))
    y1 = min(h, int(round((fy + fh) * h)))
    if x1 <= x0 or y1 <= y0:
        raise ConfigError(f"foreground.roi {roi} leaves no pixels of a {w}x{h} frame")
    return x0, y0, x1 - x0, y1 - y0


def contour_areas(contours: Sequence[np.ndarray]) -> np.ndarray:
    """``(N,) float64`` area of each contour, as ``cv2.contourArea`` gives it (the shoelace
    formula on the integer vertices, exact in float64), for all contours in one numpy pass.

    Args:
        contours: ``findContours`` output, each ``(K, 1, 2) int32``.
    """
    n = len(contours)
    if n == 0:
        return np.zeros(0)
    lengths = np.fromiter((len(c) for c in contours), np.int64, n)
    pts = np.concatenate(contours).reshape(-1, 2).astype(np.float64)
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    nxt = np.arange(1, pts.shape[0] + 1)
    nxt[starts + lengths - 1] = starts  # each contour's last vertex joins its first
    x, y = pts[:, 0], pts[:, 1]
    cross = x * y[nxt] - x[nxt] * y
    return np.abs(np.add.reduceat(cross, starts)) / 2.0


def filter_contours(mask: np.ndarray, min_area_px: float, fill: bool = True) -> np.ndarray:
    """Drop contours with an area under ``min_area_px`` and fill the others (Algorithm 1).

    Args:
        mask: ``(H, W) uint8`` binary mask (non-zero = foreground).
        min_area_px: contour area threshold in px^2 (theta).
        fill: fill each kept contour (True, the thesis) or keep only its original pixels.

    Returns:
        ``(H, W) uint8`` mask, 255 inside kept contours.
    """
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = np.zeros_like(mask)
    areas = contour_areas(contours)
    kept = [contours[int(i)] for i in np.flatnonzero(areas >= min_area_px)]
    if kept:
        cv2.drawContours(out, kept, -1, 255, thickness=cv2.FILLED)
        if not fill:
            out = cv2.bitwise_and(out, np.where(mask > 0, 255, 0).astype(np.uint8))
    return out


@dataclass(frozen=True)
class ForegroundResult:
    """The foreground stage's result.

    Attributes:
        mask: ``(H, W) uint8`` foreground mask (255 = foreground, 0 outside the ROI), or ``None``
            when the stage is off.
        search_mask: where the features stage looks for corners: ``mask``, or with the stage off
            the ROI (``None`` = the whole frame).
    """

    mask: np.ndarray | None
    search_mask: np.ndarray | None


class Foreground(Stage[ForegroundResult]):
    """MOG foreground mask with contour filtering.

    ``apply(grey)`` returns the ``(H, W) uint8`` mask of the whole frame (0 outside the ROI).
    ``raw`` holds the last unfiltered MOG mask (for evaluation and the overlay).
    """

    name = "foreground"
    section = "foreground"

    def __init__(self, cfg: ForegroundConfig) -> None:
        if cfg.method not in BACKGROUND_MODELS:
            raise ConfigError(
                f"unknown foreground.method '{cfg.method}': choose one of "
                f"{', '.join(BACKGROUND_MODELS)}"
            )
        self.cfg = cfg
        self.raw: np.ndarray | None = None
        self._model: cv2.BackgroundSubtractor | None = None
        self._kernel_cache: np.ndarray | None = None
        self._roi_mask: tuple[tuple[int, ...], np.ndarray | None] | None = None

    def reset(self) -> None:
        self._model = None
        self.raw = None

    def process(self, frame: FrameState) -> ForegroundResult:
        mask = self.apply(frame.grey)
        return ForegroundResult(mask, mask)

    def off(self, frame: FrameState) -> ForegroundResult:
        return ForegroundResult(None, self.roi_mask(frame.grey.shape[:2]))

    def roi_mask(self, shape: tuple[int, ...]) -> np.ndarray | None:
        """``(H, W) uint8`` 255 inside the ROI of a frame of ``shape``; ``None`` when the ROI is
        the whole frame."""
        if self._roi_mask is None or self._roi_mask[0] != shape:
            m = None
            if self.cfg.roi != [0.0, 0.0, 1.0, 1.0]:
                x, y, w, h = roi_rect(shape, self.cfg.roi)
                m = np.zeros(shape, np.uint8)
                m[y : y + h, x : x + w] = 255
            self._roi_mask = (shape, m)
        return self._roi_mask[1]

    def _kernel(self) -> np.ndarray:
        if self._kernel_cache is None:
            k = self.cfg.close_px
            self._kernel_cache = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        return self._kernel_cache

    def sampling_for(self, width_px: int) -> str:
        """The pixels that feed the background model for a region ``width_px`` wide: the
        configured ``model_sampling`` when the region is at least twice ``model_width_px`` wide,
        else ``all``."""
        cfg = self.cfg
        if cfg.model_width_px <= 0 or cfg.downscale > 1.0:
            return "all"
        return cfg.model_sampling if width_px >= 2 * cfg.model_width_px else "all"

    def _apply(self, region: np.ndarray, sampling: str) -> np.ndarray:
        """The raw model mask of ``region`` at its full size, the model fed per ``sampling``.

        Each sampled pixel always feeds the same Gaussian mixture, so the model of every pixel
        it sees is exact; the pixels it does not see take the label of their sampled neighbour
        to the left (``checkerboard``, ``columns``), above (``rows``) or both (``grid``).
        """
        model = self._model
        assert model is not None
        lr = self.cfg.learning_rate
        if sampling == "all":
            return model.apply(region, learningRate=lr)
        h, w = region.shape[:2]
        if sampling == "grid":
            small = np.ascontiguousarray(region[::2, ::2])
            return cv2.resize(model.apply(small, learningRate=lr), (w, h),
                              interpolation=cv2.INTER_NEAREST)
        if sampling == "rows":
            small = np.ascontiguousarray(region[::2])
            return np.repeat(model.apply(small, learningRate=lr), 2, axis=0)[:h]
        if sampling == "columns":
            small = np.ascontiguousarray(region[:, ::2])
            return np.repeat(model.apply(small, learningRate=lr), 2, axis=1)[:, :w]
        # checkerboard: even rows feed their even columns, odd rows their odd columns
        hw = w // 2
        q = np.empty((h, hw), np.uint8)
        q[0::2] = region[0::2, 0 : 2 * hw : 2]
        q[1::2] = region[1::2, 1 : 2 * hw : 2]
        mq = model.apply(q, learningRate=lr)
        raw = np.empty((h, w), np.uint8)
        raw[0::2, 0 : 2 * hw : 2] = mq[0::2]
        raw[0::2, 1 : 2 * hw : 2] = mq[0::2]
        raw[1::2, 1 : 2 * hw : 2] = mq[1::2]
        raw[1::2, 0 : 2 * hw : 2] = mq[1::2]
        if w % 2:
            raw[:, -1] = raw[:, -2]
        return raw

    def apply(self, grey: np.ndarray, filter_contours_: bool = True) -> np.ndarray:
        """The foreground mask of ``grey`` (contours filtered unless ``filter_contours_`` is off)."""
        cfg = self.cfg
        if self._model is None:
            self._model = BACKGROUND_MODELS[cfg.method](cfg)
        x, y, w, h = roi_rect(grey.shape, cfg.roi)
        whole = (x, y, w, h) == (0, 0, grey.shape[1], grey.shape[0])
        region = grey if whole else grey[y : y + h, x : x + w]
        if cfg.downscale > 1.0:
            small = cv2.resize(region, (max(1, int(w / cfg.downscale)), max(1, int(h / cfg.downscale))),
                               interpolation=cv2.INTER_AREA)
            raw_small = self._model.apply(small, learningRate=cfg.learning_rate)
            raw = cv2.resize(raw_small, (w, h), interpolation=cv2.INTER_NEAREST)
        else:
            raw = self._apply(region, self.sampling_for(w))
        # MOG2 shadows (127) count as background
        cv2.threshold(raw, 127, 255, cv2.THRESH_BINARY, dst=raw)
        if filter_contours_ and cfg.close_px > 1:
            raw_closed = cv2.morphologyEx(raw, cv2.MORPH_CLOSE, self._kernel())
        else:
            raw_closed = raw
        if filter_contours_:
            region_mask = filter_contours(raw_closed, cfg.min_contour_area * w * h, cfg.fill)
        else:
            region_mask = raw
        if whole:
            self.raw = raw
            return region_mask if filter_contours_ else raw.copy()
        full = np.zeros(grey.shape[:2], np.uint8)
        full[y : y + h, x : x + w] = region_mask
        raw_full = np.zeros(grey.shape[:2], np.uint8)
        raw_full[y : y + h, x : x + w] = raw
        self.raw = raw_full
        return full
