"""Onboard video of a simulated run with the pipeline's overlays.

Uses :func:`looming.viz.overlay.draw` when it exists; otherwise :func:`draw_minimal` (points,
obstacle boxes with their time to contact, threat per sector, the command).
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from looming.errors import LoomingError, OutputError
from looming.outputs import DiskGuard
from looming.types import FrameResult


def draw_minimal(frame_bgr: np.ndarray, result: FrameResult | None) -> np.ndarray:
    """``frame_bgr`` with the result drawn on a copy: ``(H, W, 3) uint8`` BGR."""
    out = frame_bgr.copy()
    if result is None:
        return out
    h, w = out.shape[:2]
    for (x, y), near in zip(result.points, result.near, strict=True):
        cv2.circle(out, (int(x), int(y)), 2, (0, 0, 255) if near else (0, 255, 0), -1)
    for ob in result.obstacles:
        x, y, bw, bh = ob.bbox_px
        col = (0, 0, 255) if ob.threat >= 0.5 else (0, 200, 255) if ob.threat > 0 else (255, 200, 0)
        cv2.rectangle(out, (x, y), (x + bw, y + bh), col, 2)
        label = f"{ob.threat:.2f}"
        if math.isfinite(ob.ttc_s):
            label += f" ttc {ob.ttc_s:.1f}s"
        if math.isfinite(ob.scale):
            label += f" s{ob.scale:.2f}"
        cv2.putText(out, label, (x, max(12, y - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, col, 1,
                    cv2.LINE_AA)
    t = result.threat
    for i, v in enumerate((t.left, t.centre, t.right)):
        x0 = int(i * w / 3) + 10
        cv2.rectangle(out, (x0, h - 14), (x0 + int(v * (w / 3 - 20)), h - 6), (0, 0, 255), -1)
        cv2.rectangle(out, (x0, h - 14), (x0 + int(w / 3 - 20), h - 6), (255, 255, 255), 1)
    cv2.putText(out, f"{result.command.value.upper()}  t={result.t_s:.2f}s", (10, 22),
                cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
    return out


def _overlay():  # type: ignore[no-untyped-def]
    try:
        from looming.viz.overlay import draw  # the lead's overlay, when present
    except ImportError:
        return draw_minimal
    return draw


class VideoWriter:
    """Writes annotated frames to an ``.mp4`` (``mp4v``) as they come (``on_frame`` of a run).

    With a ``guard`` (:class:`~looming.outputs.DiskGuard`) the free space is checked before each
    frame: on a disk about to fill up the video is finished there (playable, ``frames`` long)
    and :attr:`error` holds the sentence; later frames are not written. (The flight loop keeps
    flying when an output fails: the caller reads :attr:`error` after the run.)
    """

    def __init__(self, path: str | Path, fps: float, guard: DiskGuard | None = None) -> None:
        self.path = Path(path)
        self.fps = fps
        self.guard = guard
        self._writer: cv2.VideoWriter | None = None
        self._draw = _overlay()
        #: frames written
        self.frames = 0
        #: why the video was cut short (a full disk), ``None`` if it was not
        self.error: OutputError | None = None

    def __call__(self, frame_bgr: np.ndarray, result: FrameResult | None) -> None:
        if self.error is not None:
            return
        if self.guard is not None:
            try:
                self.guard.check(f"frame {self.frames} of {self.path.name}")
            except OutputError as exc:
                self.error = exc
                self.close()  # while there is room for the index
                return
        img = self._draw(frame_bgr, result) if result is not None else frame_bgr
        if self._writer is None:
            h, w = img.shape[:2]
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter.fourcc(*"mp4v"),
                                           self.fps, (w, h))
            if not self._writer.isOpened():
                raise LoomingError(f"cannot write the video {self.path}")
        self._writer.write(img)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
