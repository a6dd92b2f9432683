"""The collision course: what the vehicle is heading at, and which obstacles it will pass.

A camera moving forward sees everything expand from the focus of expansion (FOE), the image of
its direction of travel. Under pure translation a point's image offset from the FOE and an
object's image size both grow as ``Z0 / Z``, so their ratio is constant up to contact: an
obstacle's box contains the FOE now if and only if it will at contact. A facade, a parked car,
a tree beside the road or a shadow on the road below the horizon does not contain the FOE, and
the vehicle passes it, however short its time to contact. This stage

* places the FOE at the principal point (the image centre): on the bicycle sequences of
  ``dronet-zurich-bicycle`` the essential-matrix estimate of the FOE (``cv2.findEssentialMat``,
  90 degree field of view, 0.3 s baselines) has its median within 15 px of the centre of the
  324 x 244 frames on the rides that go straight (docs/pipeline.md);
* marks each obstacle of the proximity stage ``on_course`` when its box, grown by
  ``margin_deg``, contains the point its image expands about; the decision gives the others no
  threat. For an obstacle with :data:`MIN_COURSE_TRACKS` points tracked over ``baseline_s``
  that point is the fixed point of the similarity its tracks follow (``p_now = A p_then + b``,
  fixed point ``(I - A)^-1 b``): in a static world it is the FOE, and for an obstacle that
  moves it is the image of the relative motion, so a person walking at the camera is on the
  course wherever they are in the frame, and the same person crossing it is not. Other
  obstacles are tested against the FOE;
* measures the **window ahead**: the window of ``window_fraction`` of the frame centred on the
  FOE is matched against the frame ``baseline_s`` earlier at scales 1.0 to :data:`SCALE_MAX`
  (multi-scale template matching, thesis Alg. 3, with the crop at the frame's edges). Its scale
  ``s`` gives the time to contact of exactly what the vehicle is heading at,
  ``tau = dt / (s - 1)``, whether or not it holds trackable features: a close, dark, smooth car
  ahead expands as a whole while its points vanish. The camera's rotation (yaw, pitch,
  handlebar vibration) shifts the whole image and carries no depth: the baseline window is
  taken where the median of the tracked points' displacements over the baseline puts it
  (translation flow is symmetric about the FOE, so the median is the rotation's shift).

The window ahead is passed on as one more obstacle, ``kind = "ahead"``, on the course.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from looming.config import CourseConfig
from looming.perception.base import FrameState, Stage
from looming.perception.proximity import ProximityResult, TrackHistory, match_scales, refine
from looming.perception.tracking import TrackingResult
from looming.types import Obstacle

if TYPE_CHECKING:
    from looming.config import Config


#: scales tried for the window ahead: 1.0 to SCALE_MAX in steps of SCALE_STEP. At a baseline of
#: 0.5 s, 1.04 is a time to contact of 12.5 s (riding with the road ahead clear), 1.6 of 0.8 s.
SCALE_MAX = 1.6
SCALE_STEP = 0.04
#: the baseline frame must lie within this fraction of ``baseline_s`` of it (a gap in the
#: frames or a low frame rate gives no measurement rather than a wrong time base).
BASELINE_TOLERANCE = 0.5
#: search margin around the expected place of the window in the baseline frame, px.
SEARCH_PX = 8
#: templates are shrunk to at most this side (speed).
MAX_TEMPLATE_PX = 96
#: tracks needed to estimate the rotation's shift (else no shift is assumed).
MIN_SHIFT_TRACKS = 8
#: an obstacle's tracks over the baseline needed to find the point its image expands about.
MIN_COURSE_TRACKS = 6
#: ... and the growth of their similarity must differ from 1 by at least this (else the fixed
#: point is undetermined and the obstacle, not expanding, is not on a collision course).
MIN_GROWTH = 0.02
#: a track follows the similarity when it lies within this distance of it, px (RANSAC).
FIT_TOL_PX = 2.0


@dataclass(frozen=True)
class CourseResult:
    """The course stage's result.

    Attributes:
        foe_px: ``(x, y)`` the focus of expansion, px.
        ahead: the window ahead (``kind = "ahead"``) with its scale and time to contact, or
            ``None`` when it was not measured (the first ``baseline_s`` after a reset).
        obstacles: the proximity stage's obstacles with ``on_course`` set, then ``ahead``.
    """

    foe_px: tuple[float, float]
    ahead: Obstacle | None
    obstacles: tuple[Obstacle, ...]


def contains(box: tuple[int, int, int, int], point: tuple[float, float], margin_px: float) -> bool:
    """``box`` (x, y, w, h) grown by ``margin_px`` on each side contains ``point``."""
    x, y, w, h = box
    px, py = point
    return (x - margin_px <= px <= x + w + margin_px) and (y - margin_px <= py <= y + h + margin_px)


class Course(Stage[CourseResult]):
    """The FOE, the on-course test of each obstacle and the window ahead (module doc)."""

    name = "course"
    section = "course"

    def __init__(self, cfg: CourseConfig, expansion: bool = True) -> None:
        self.cfg = cfg
        self.expansion = expansion
        self.scales = np.round(np.arange(1.0, SCALE_MAX + 1e-9, SCALE_STEP), 4)
        self._frames: deque[tuple[float, np.ndarray]] = deque()
        self.tracks = TrackHistory(cfg.baseline_s)

    @classmethod
    def from_config(cls, config: Config) -> Course:
        # the window ahead is an expansion cue: off with the proximity stage (flow-only mode)
        return cls(config.course, expansion=config.proximity.enabled)

    def reset(self) -> None:
        self._frames.clear()
        self.tracks.reset()

    def margin_px(self, width_px: int) -> float:
        """``margin_deg`` in px at the image centre of a frame ``width_px`` wide."""
        focal = width_px / 2.0 / math.tan(math.radians(self.cfg.hfov_deg) / 2.0)
        return focal * math.tan(math.radians(self.cfg.margin_deg))

    def process(self, frame: FrameState) -> CourseResult:
        grey, t = frame.grey, frame.t_s
        tracks = frame.get("tracking", TrackingResult)
        self.tracks.push(t, tracks.ids, tracks.points)
        self._frames.append((t, grey))
        while len(self._frames) > 2 and self._frames[1][0] <= t - self.cfg.baseline_s - 1e-9:
            self._frames.popleft()
        h, w = grey.shape[:2]
        foe = (w / 2.0, h / 2.0)
        margin = self.margin_px(w)
        base = self.tracks.baseline(t)
        obstacles = tuple(
            dataclasses.replace(ob, on_course=contains(ob.bbox_px, self._centre(ob, tracks, base, foe),
                                                       margin))
            for ob in frame.get("proximity", ProximityResult).obstacles)
        ahead = self._ahead(grey, t, foe, tracks) if self.expansion else None
        return CourseResult(foe, ahead, obstacles + ((ahead,) if ahead is not None else ()))

    def off(self, frame: FrameState) -> CourseResult:
        h, w = frame.grey.shape[:2]
        return CourseResult((w / 2.0, h / 2.0), None,
                            frame.get("proximity", ProximityResult).obstacles)

    def _centre(self, ob: Obstacle, tracks: TrackingResult,
                base: tuple[float, np.ndarray, np.ndarray] | None,
                foe: tuple[float, float]) -> tuple[float, float]:
        """The point ``ob``'s image expands about: the fixed point of its tracks' similarity
        over the baseline, or the FOE when too few were tracked (module doc)."""
        if base is None or tracks.ids.size == 0:
            return foe
        x, y, w, h = ob.bbox_px
        p = tracks.points
        inside = (p[:, 0] >= x) & (p[:, 0] <= x + w) & (p[:, 1] >= y) & (p[:, 1] <= y + h)
        _, i_now, i_base = np.intersect1d(tracks.ids[inside], base[1], assume_unique=True,
                                          return_indices=True)
        if i_now.size < MIN_COURSE_TRACKS:
            return foe
        m, _ = cv2.estimateAffinePartial2D(
            base[2][i_base].reshape(-1, 1, 2).astype(np.float32),
            p[inside][i_now].reshape(-1, 1, 2).astype(np.float32),
            method=cv2.RANSAC, ransacReprojThreshold=FIT_TOL_PX, maxIters=200, confidence=0.99)
        if m is None:
            return foe
        growth = math.hypot(m[0, 0], m[1, 0])
        if abs(growth - 1.0) < MIN_GROWTH:
            return (math.inf, math.inf)  # not expanding: no collision course
        c = np.linalg.solve(np.eye(2) - m[:, :2], m[:, 2])
        return float(c[0]), float(c[1])

    def _baseline(self, t: float) -> tuple[float, np.ndarray] | None:
        older = list(self._frames)[:-1]
        if not older:
            return None
        target = t - self.cfg.baseline_s
        tb, grey = min(older, key=lambda f: abs(f[0] - target))
        if abs(tb - target) > BASELINE_TOLERANCE * self.cfg.baseline_s:
            return None
        return tb, grey

    def _shift(self, t_base: float, tracks: TrackingResult) -> tuple[float, float]:
        """The rotation's image shift from the baseline to now: the median displacement of the
        points tracked over the baseline, px (0 with fewer than MIN_SHIFT_TRACKS)."""
        base = self.tracks.baseline(t_base + self.cfg.baseline_s)
        if base is None or tracks.ids.size == 0 or abs(base[0] - t_base) > 1e-6:
            return 0.0, 0.0
        _, ids_b, pts_b = base
        _, i_now, i_base = np.intersect1d(tracks.ids, ids_b, assume_unique=True,
                                          return_indices=True)
        if i_now.size < MIN_SHIFT_TRACKS:
            return 0.0, 0.0
        d = np.median(tracks.points[i_now] - pts_b[i_base], axis=0)
        return float(d[0]), float(d[1])

    def _ahead(self, grey: np.ndarray, t: float, foe: tuple[float, float],
               tracks: TrackingResult) -> Obstacle | None:
        base = self._baseline(t)
        if base is None:
            return None
        tb, prev = base
        dt = t - tb
        h, w = grey.shape[:2]
        bw = max(16, int(round(w * self.cfg.window_fraction)))
        bh = max(16, int(round(h * self.cfg.window_fraction)))
        x0 = int(round(min(max(0.0, foe[0] - bw / 2.0), w - bw)))
        y0 = int(round(min(max(0.0, foe[1] - bh / 2.0), h - bh)))
        box = (x0, y0, bw, bh)
        sx, sy = self._shift(tb, tracks)
        centre = (x0 + bw / 2.0, y0 + bh / 2.0)
        found = match_scales(prev, grey, box, (centre[0] - sx, centre[1] - sy), self.scales,
                             SEARCH_PX, MAX_TEMPLATE_PX, coarse=True, crop_at_edges=True)
        if found is None:
            return None
        best, scores = found
        scale = refine(self.scales, scores, best)
        score = float(scores[best])
        approaching = score >= self.cfg.min_score and scale > 1.0 + 1e-3
        ttc = dt / (scale - 1.0) if approaching else math.inf
        return Obstacle(bbox_px=box, centre_px=centre, n_points=0, scale=scale, score=score,
                        approaching=approaching, ttc_s=ttc, on_course=True, kind="ahead")

