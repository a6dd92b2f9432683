"""Obstacles as the 72 distances of a MAVLink OBSTACLE_DISTANCE message.

The camera's horizontal field of view ``hfov_deg`` is split into 72 equal sectors, sector 0 at
the left edge (MAVLink: angles grow clockwise, i.e. to the right; ``angle_offset`` is the centre
of sector 0, ``-hfov/2 + increment/2``). A pixel column ``x`` of a ``width_px`` frame sees the
angle ``atan((x - width/2) / f)`` with ``f = (width/2) / tan(hfov/2)`` (pinhole). Each obstacle
covers the sectors its box spans, at the distance:

* ``ttc_s * speed_mps`` when it has a finite time to contact (the expansion cue: distance =
  time to contact x closing speed, with the commanded cruise speed as the closing speed);
* otherwise ``max_cm * (1 - threat)`` (the flow cue has no metric depth: a full threat is at
  ``min_cm``, no threat is free space),

clamped to ``[min_cm, max_cm]``; where obstacles overlap the nearest wins. Sectors with no
obstacle are ``max_cm + 1`` ("no obstacle" in MAVLink). Obstacles without threat are ignored.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from looming.types import Obstacle, focal_px

SECTORS = 72


def sector_edges_deg(hfov_deg: float) -> np.ndarray:
    """``(73,) float64`` sector edges, deg, from ``-hfov/2`` (left) to ``+hfov/2`` (right)."""
    return np.linspace(-hfov_deg / 2.0, hfov_deg / 2.0, SECTORS + 1)


def column_angle_deg(x_px: np.ndarray | float, width_px: int, hfov_deg: float) -> np.ndarray:
    """Bearing of pixel columns, deg, positive to the right (pinhole camera)."""
    f = focal_px(width_px, hfov_deg)
    return np.degrees(np.arctan((np.asarray(x_px, np.float64) - width_px / 2.0) / f))


def obstacle_distances_cm(obstacles: Sequence[Obstacle], width_px: int, hfov_deg: float,
                          speed_mps: float, min_cm: int, max_cm: int) -> np.ndarray:
    """``(72,) uint16`` distances, cm, for OBSTACLE_DISTANCE (see the module docstring)."""
    out = np.full(SECTORS, max_cm + 1, np.int64)
    edges = sector_edges_deg(hfov_deg)
    for ob in obstacles:
        if ob.threat <= 0.0:
            continue
        if math.isfinite(ob.ttc_s) and ob.ttc_s > 0 and speed_mps > 0:
            dist = ob.ttc_s * speed_mps * 100.0
        else:
            dist = max_cm * (1.0 - ob.threat)
        dist_cm = int(round(min(max_cm, max(min_cm, dist))))
        x, _, w, _ = ob.bbox_px
        a0, a1 = column_angle_deg(np.array([x, x + w], np.float64), width_px, hfov_deg)
        hit = (edges[1:] > a0) & (edges[:-1] < a1)
        out[hit] = np.minimum(out[hit], dist_cm)
    return out.astype(np.uint16)
