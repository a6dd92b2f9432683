"""Group clustered points into obstacle candidates, as in thesis Fig. 4.9: each point is drawn as
a filled square and the joint contours of the squares are the obstacles."""

from __future__ import annotations

import cv2
import numpy as np


def group_points(points: np.ndarray, shape: tuple[int, ...], side_px: float,
                 min_points: int, layers: np.ndarray | None = None) -> list[np.ndarray]:
    """Connected groups of points whose squares of side ``side_px`` touch.

    Args:
        points: ``(N, 2) float32`` positions, px.
        shape: the frame's shape ``(H, W, ...)``.
        side_px: side of the square drawn around each point, px.
        min_points: groups with fewer points are dropped.
        layers: ``(N,) bool`` depth class of each point (near = True), or None: points of
            different classes never share a group (thesis 4.4: the depth bins split closer
            from further objects).

    Returns:
        One ``(K,) int64`` index array into ``points`` per group, largest first.
    """
    if layers is not None and layers.any() and not layers.all():
        groups: list[np.ndarray] = []
        for layer in (np.flatnonzero(layers), np.flatnonzero(~layers)):
            groups += [layer[g] for g in group_points(points[layer], shape, side_px, min_points)]
        groups.sort(key=len, reverse=True)
        return groups
    n = points.shape[0]
    if n == 0:
        return []
    h, w = shape[:2]
    # Work on a grid of cells of side/2 px: two points are joined when their squares overlap.
    cell = max(1.0, side_px / 2.0)
    gw, gh = int(np.ceil(w / cell)) + 2, int(np.ceil(h / cell)) + 2
    grid = np.zeros((gh, gw), np.uint8)
    cx = np.clip((points[:, 0] / cell).astype(np.int64) + 1, 0, gw - 1)
    cy = np.clip((points[:, 1] / cell).astype(np.int64) + 1, 0, gh - 1)
    grid[cy, cx] = 255
    grid = np.asarray(cv2.dilate(grid, np.ones((3, 3), np.uint8)), np.uint8)
    _, labels = cv2.connectedComponents(grid, connectivity=8)  # (gh, gw) int32
    point_label = labels[cy, cx]
    order = np.argsort(point_label, kind="stable")
    uniq, starts, counts = np.unique(point_label[order], return_index=True, return_counts=True)
    groups = [order[s : s + c] for s, c in zip(starts, counts, strict=True) if c >= min_points]
    groups.sort(key=len, reverse=True)
    return groups


def bbox_of(points: np.ndarray, pad_px: float, shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    """``(x, y, w, h)`` around ``points`` grown by ``pad_px``, clipped to the frame."""
    h, w = shape[:2]
    x0 = int(max(0, np.floor(points[:, 0].min() - pad_px)))
    y0 = int(max(0, np.floor(points[:, 1].min() - pad_px)))
    x1 = int(min(w, np.ceil(points[:, 0].max() + pad_px)))
    y1 = int(min(h, np.ceil(points[:, 1].max() + pad_px)))
    return x0, y0, max(1, x1 - x0), max(1, y1 - y0)
