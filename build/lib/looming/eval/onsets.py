"""Pictures of alarm onsets: what made the alarm come on, for a person to look at.

At each onset (the command leaves ``forward``) :func:`capture` keeps a small picture of the
frame with the obstacle boxes that raised the centre threat to ``decision.on_threshold``
and the tracked points inside them (red: expansion, the obstacle is approaching; orange: flow,
near points; the label gives the time to contact, the scale and the number of points), the other obstacles
thin and grey, and the centre sector's edges. When no obstacle reaches the threshold in the
centre, the lost-track cue did (the tracks in the centre were lost): the cause says so.
:func:`captioned` adds a caption strip under a picture and :func:`contact_sheet` lays several
out in a grid, one sheet per sequence. Drawing happens only at onsets (OpenCV, no matplotlib),
so it costs nothing on the other frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from looming.config import Config
from looming.types import Command, FrameResult, Obstacle

#: BGR colours
RED = (40, 40, 230)
ORANGE = (0, 150, 255)
GREY = (150, 150, 150)
WHITE = (255, 255, 255)
#: largest thumbnail width, px (smaller frames are kept at their size)
MAX_WIDTH_PX = 324
#: at most this many pictures on one contact sheet (the rest are still written one by one)
SHEET_MAX = 120
SHEET_COLUMNS = 6


def centre_share(ob: Obstacle, width_px: int, centre_width: float) -> float:
    """The obstacle's threat weighted by how much of it lies in the centre sector (the number
    :func:`looming.perception.decision.sector_threat` takes for the centre)."""
    c0 = width_px * (1.0 - centre_width) / 2.0
    c1 = width_px - c0
    x, _, w, _ = ob.bbox_px
    overlap = max(0.0, min(x + w, c1) - max(x, c0))
    return ob.threat * min(1.0, overlap / max(1.0, min(float(w), c1 - c0)))


@dataclass
class Onset:
    """One alarm onset: where, which command, what caused it, and its picture."""

    index: int
    frame: int
    t_s: float
    command: str
    centre_threat: float
    cause: str
    boxes: list[dict[str, Any]] = field(default_factory=list)
    image: np.ndarray | None = None

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "frame": self.frame, "t_s": round(self.t_s, 4),
                "command": self.command, "centre_threat": round(self.centre_threat, 4),
                "cause": self.cause, "boxes": self.boxes}


def _box_label(ob: Obstacle) -> str:
    if ob.approaching and math.isfinite(ob.ttc_s):
        return f"ttc {ob.ttc_s:.1f}s x{ob.scale:.2f} {ob.n_points}pt"
    return f"near {ob.near_fraction:.0%} {ob.n_points}pt"


def capture(grey: np.ndarray, result: FrameResult, config: Config, index: int,
            picture: bool = True) -> Onset:
    """The onset at ``result`` (frame ``grey``, ``(H, W) uint8``): its cause, the causing
    boxes and (``picture``) a BGR thumbnail at most :data:`MAX_WIDTH_PX` wide."""
    d = config.decision
    h, w = grey.shape[:2]
    shares = [centre_share(ob, w, d.centre_width) for ob in result.obstacles]
    causing = [i for i, s in enumerate(shares) if s >= d.on_threshold]
    if result.command is Command.STOP and not causing:
        causing = [i for i, ob in enumerate(result.obstacles) if ob.threat >= d.stop_threshold]
    cues = []
    if any(result.obstacles[i].approaching for i in causing):
        cues.append("expansion")
    if any(not result.obstacles[i].approaching for i in causing):
        cues.append("flow")
    if max(shares, default=0.0) < result.threat.centre - 1e-6 and (
            result.threat.centre >= d.on_threshold or not causing):
        cues.append("lost tracks")
    boxes = [{"bbox": list(result.obstacles[i].bbox_px),
              "centre_share": round(shares[i], 3),
              **{k: v for k, v in result.obstacles[i].to_json().items()
                 if k in ("ttc_s", "scale", "approaching", "near", "n_points", "threat")}}
             for i in causing]
    onset = Onset(index, result.frame, result.t_s, result.command.value, result.threat.centre,
                  " + ".join(cues) or "none", boxes)
    if picture:
        onset.image = _draw(grey, result, causing, d.centre_width)
    return onset


def _draw(grey: np.ndarray, result: FrameResult, causing: list[int],
          centre_width: float) -> np.ndarray:
    h, w = grey.shape[:2]
    k = min(1.0, MAX_WIDTH_PX / w)
    small = grey if k == 1.0 else cv2.resize(grey, (round(w * k), round(h * k)),
                                             interpolation=cv2.INTER_AREA)
    img = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR) if small.ndim == 2 else small.copy()
    c0 = round(w * (1.0 - centre_width) / 2.0 * k)
    for x in (c0, img.shape[1] - c0):
        cv2.line(img, (x, 0), (x, img.shape[0]), WHITE, 1)
    for i, ob in enumerate(result.obstacles):
        if i in causing or ob.threat <= 0:
            continue
        x, y, bw, bh = (round(v * k) for v in ob.bbox_px)
        cv2.rectangle(img, (x, y), (x + bw, y + bh), GREY, 1)
    pts = result.points
    for i in causing:
        ob = result.obstacles[i]
        colour = RED if ob.approaching else ORANGE
        x0, y0, w0, h0 = ob.bbox_px
        inside = pts[(pts[:, 0] >= x0) & (pts[:, 0] <= x0 + w0) & (pts[:, 1] >= y0)
                     & (pts[:, 1] <= y0 + h0)] if pts.size else pts
        for px, py in (inside * k).astype(int):  # the tracked points the box was made of
            cv2.circle(img, (int(px), int(py)), 2, colour, -1)
        x, y, bw, bh = (round(v * k) for v in ob.bbox_px)
        cv2.rectangle(img, (x, y), (x + bw, y + bh), colour, 2)
        _text(img, _box_label(ob), (x + 2, max(11, y - 3)), colour)
    return img


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour: tuple[int, int, int],
          scale: float = 0.38) -> None:
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x, y = org
    cv2.rectangle(img, (x - 1, y - th - 2), (x + tw + 1, y + base), (0, 0, 0), -1)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def captioned(image: np.ndarray, lines: list[str], colour: tuple[int, int, int] = WHITE) -> np.ndarray:
    """``image`` with a black strip of text ``lines`` under it (BGR)."""
    strip = np.zeros((8 + 14 * len(lines), image.shape[1], 3), np.uint8)
    for j, line in enumerate(lines):
        cv2.putText(strip, line, (4, 14 + 14 * j), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    colour if j == 0 else WHITE, 1, cv2.LINE_AA)
    return np.vstack([image, strip])


def contact_sheet(title: str, images: list[np.ndarray], columns: int = SHEET_COLUMNS) -> np.ndarray:
    """The ``images`` (BGR, any sizes) in a grid under a ``title`` line; at most
    :data:`SHEET_MAX` of them (the title says how many were left off)."""
    shown = images[:SHEET_MAX]
    if len(images) > len(shown):
        title += f" (first {len(shown)} of {len(images)})"
    cw = max((im.shape[1] for im in shown), default=MAX_WIDTH_PX)
    ch = max((im.shape[0] for im in shown), default=0)
    cols = max(1, min(columns, len(shown)))
    rows = math.ceil(len(shown) / cols)
    gap = 4
    title_w = cv2.getTextSize(title, cv2.FONT_HERSHEY_SIMPLEX, 0.55, 1)[0][0] + 12
    sheet = np.full((28 + rows * (ch + gap), max(cols * (cw + gap), title_w), 3), 40, np.uint8)
    cv2.putText(sheet, title, (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.55, WHITE, 1, cv2.LINE_AA)
    for n, im in enumerate(shown):
        r, c = divmod(n, cols)
        y, x = 28 + r * (ch + gap), c * (cw + gap)
        sheet[y : y + im.shape[0], x : x + im.shape[1]] = im
    return sheet
