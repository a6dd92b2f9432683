"""Draw a :class:`~looming.types.FrameResult` on its frame (for ``annotated.mp4`` and videos).

Colours follow the thesis: the previous position of a tracked point red, the current green, the
flow between them blue (Fig. 4.6); near points red-filled and far points blue-filled (Fig. 4.8);
approaching obstacles in red with their time to contact, other obstacles in yellow (Fig. 4.9).
With the course stage, an obstacle off the collision course is drawn thin and grey ("pass":
the vehicle will pass it, it carries no threat), and the window ahead in magenta with a cross
where the vehicle is heading (the FOE) and its time to contact ("clear" when it does not
grow). The mask outline is drawn in cyan, sector boundaries and threats at the top, the command
at the bottom.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from looming.raster import paint_circles
from looming.types import Command, FrameResult

RED = (0, 0, 255)
GREEN = (0, 200, 0)
BLUE = (255, 80, 0)
CYAN = (255, 255, 0)
YELLOW = (0, 220, 255)
WHITE = (255, 255, 255)
GREY = (160, 160, 160)
MAGENTA = (255, 0, 255)
BLACK = (0, 0, 0)

_ARROWS = {Command.FORWARD: "^ FORWARD", Command.LEFT: "< LEFT", Command.RIGHT: "RIGHT >",
           Command.STOP: "STOP", Command.HOVER: "HOVER", Command.LAND: "LAND"}


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float, colour: tuple[int, ...],
          thickness: int = 1) -> None:
    # A dark box behind the text (an outline drawn thicker would not line up: Hershey glyphs get
    # wider with the thickness).
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)
    x, y = org
    cv2.rectangle(img, (x - 2, y - th - 3), (x + tw + 2, y + base), BLACK, -1)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thickness, cv2.LINE_AA)


def draw(image: np.ndarray, result: FrameResult, centre_width: float = 0.4) -> np.ndarray:
    """A BGR copy of ``image`` (BGR or grey) with ``result`` drawn on it."""
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    h, w = out.shape[:2]
    s = max(1.0, w / 640.0)  # text scale: readable on small frames, larger on HD

    if result.mask is not None and result.mask.shape[:2] == (h, w):
        contours, _ = cv2.findContours(result.mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, CYAN, 1, cv2.LINE_AA)

    prev = result.prev_points.astype(np.int32)
    curr = result.points.astype(np.int32)
    if len(curr):
        lines = np.concatenate([prev, curr], axis=1).reshape(-1, 2, 2)
        cv2.polylines(out, list(lines), False, BLUE, 1, cv2.LINE_AA)
        near = result.near.astype(bool)
        paint_circles(out, prev, 2, RED)
        paint_circles(out, curr[near], 3, RED)
        paint_circles(out, curr[~near], 3, GREEN, thickness=1)

    for ob in result.obstacles:
        x, y, bw, bh = ob.bbox_px
        if ob.kind == "ahead":
            thick = 2 if ob.threat >= 0.5 else 1
            cv2.rectangle(out, (x, y), (x + bw, y + bh), MAGENTA, thick)
            cx, cy = int(round(ob.centre_px[0])), int(round(ob.centre_px[1]))
            arm = max(4, int(6 * s))
            cv2.line(out, (cx - arm, cy), (cx + arm, cy), MAGENTA, 1, cv2.LINE_AA)
            cv2.line(out, (cx, cy - arm), (cx, cy + arm), MAGENTA, 1, cv2.LINE_AA)
            label = (f"ahead ttc {ob.ttc_s:.1f}s" if ob.approaching and math.isfinite(ob.ttc_s)
                     else "ahead clear")
            _text(out, label, (x, min(h - 4, y + bh + int(14 * s))), 0.45 * s, MAGENTA)
            continue
        if not ob.on_course:  # passed by: no threat
            cv2.rectangle(out, (x, y), (x + bw, y + bh), GREY, 1)
            _text(out, "pass", (x, max(12, y - 4)), 0.4 * s, GREY)
            continue
        colour = RED if ob.approaching else (YELLOW if ob.near else GREY)
        thick = 2 if ob.threat >= 0.5 else 1
        cv2.rectangle(out, (x, y), (x + bw, y + bh), colour, thick)
        label = f"{ob.threat:.2f}"
        if ob.approaching and math.isfinite(ob.ttc_s):
            label = f"ttc {ob.ttc_s:.1f}s x{ob.scale:.2f}"
        elif ob.near:
            label = f"near {ob.near_fraction:.0%}"
        _text(out, label, (x, max(12, y - 4)), 0.45 * s, colour)

    c0 = int(w * (1 - centre_width) / 2)
    c1 = w - c0
    for x in (c0, c1):
        cv2.line(out, (x, 0), (x, h), WHITE, 1, cv2.LINE_AA)
    for (a, b), value in zip(((0, c0), (c0, c1), (c1, w)),
                             (result.threat.left, result.threat.centre, result.threat.right),
                             strict=True):
        bar = int((b - a - 8) * value)
        colour = RED if value >= 0.5 else (YELLOW if value >= 0.25 else GREEN)
        cv2.rectangle(out, (a + 4, 4), (a + 4 + bar, 10), colour, -1)

    cmd = result.control.command
    v = result.control.velocity
    _text(out, f"{_ARROWS.get(cmd, cmd.value)}  vx {v.vx_mps:+.1f} vy {v.vy_mps:+.1f} m/s",
          (8, h - 10), 0.6 * s, RED if cmd is not Command.FORWARD else GREEN, 1 + int(s > 1.5))
    _text(out, f"#{result.frame} t={result.t_s:.2f}s feat {result.n_features} trk {result.n_tracked}",
          (8, 28), 0.45 * s, WHITE)
    return out
