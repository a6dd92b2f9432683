"""Circles at many points in one numpy step (no per-point Python loop).

``paint_circles(image, points, radius_px, value)`` sets the pixels that
``cv2.circle(image, p, radius_px, value, thickness)`` sets, for every point at once (whole-pixel
centres, no anti-aliasing). Used on the hot path to keep new corners away from tracked points,
and by the overlay.
"""

from __future__ import annotations

import cv2
import numpy as np

_OFFSETS: dict[tuple[int, int], np.ndarray] = {}


def circle_offsets(radius_px: int, thickness: int = -1) -> np.ndarray:
    """``(K, 2) int32`` pixel offsets ``(dx, dy)`` of the circle OpenCV draws around (0, 0)
    (``thickness`` -1 = filled, 1 = outline)."""
    key = (radius_px, thickness)
    offs = _OFFSETS.get(key)
    if offs is None:
        pad = radius_px + max(thickness, 0) + 1
        stamp = np.zeros((2 * pad + 1, 2 * pad + 1), np.uint8)
        cv2.circle(stamp, (pad, pad), radius_px, 255, thickness)
        dy, dx = np.nonzero(stamp)
        offs = _OFFSETS[key] = np.stack([dx - pad, dy - pad], axis=1).astype(np.int32)
    return offs


def paint_circles(image: np.ndarray, points: np.ndarray, radius_px: int,
                  value: float | tuple[float, ...], thickness: int = -1) -> None:
    """Draw a circle of ``radius_px`` at each point, in place.

    Args:
        image: ``(H, W)`` or ``(H, W, C)``, C-contiguous; changed in place.
        points: ``(N, 2)`` positions, px (truncated to whole pixels, as ``astype(int32)``).
        value: the pixel value (a scalar, or one value per channel).
        thickness: -1 = filled, 1 = a one-pixel outline (thicker outlines are clipped
            differently by OpenCV at the image border, so they are refused).
    """
    if thickness not in (-1, 1):
        raise ValueError(f"paint_circles draws filled (-1) or 1 px circles, not {thickness}")
    if points.shape[0] == 0:
        return
    if not image.flags.c_contiguous:
        raise ValueError("paint_circles needs a C-contiguous image")
    offs = circle_offsets(radius_px, thickness)
    h, w = image.shape[:2]
    centres = points.astype(np.int32)
    xs = centres[:, None, 0] + offs[None, :, 0]
    ys = centres[:, None, 1] + offs[None, :, 1]
    flat = ys * w + xs
    reach = int(np.abs(offs).max())
    if (centres.min(axis=0) >= reach).all() and centres[:, 0].max() < w - reach \
            and centres[:, 1].max() < h - reach:
        index = flat.ravel()  # every circle inside: no clipping
    else:
        index = flat[(xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)]
    pixels = image.reshape(h * w, -1)
    pixels[index] = value
