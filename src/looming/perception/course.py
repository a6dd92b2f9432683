"""The collision course: what the vehicle is heading at, and which obstacles it will pass.

A camera moving forward sees everything expand from the focus of expansion (FOE), the image of
its direction of travel. Under pure translation a point's image offset from the FOE and an
object's image size both grow as ``Z0 / Z``, so their ratio is constant up to contact: an
obstacle's box contains the FOE now if and only if it will at contact. A facade, a parked car,
a tree beside the road or a shadow on the road below the horizon does not contain the FOE, and
the vehicle passes it, however short its time to contact. This stage

* finds the FOE (``foe = "online"``, the default): the median, over ``foe_window_s``, of the
  travel directions given by the essential matrix of whole-frame corners tracked over
  :data:`FOE_BASELINE_S` (every :data:`FOE_EVERY_S` until :data:`FOE_MIN_MEASURES` stand, the
  image centre until then, every :data:`FOE_SETTLED_EVERY_S` after; split over two frames
  above 20 fps); ``foe = "centre"`` keeps it at the principal point (docs/pipeline.md);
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
  (translation flow is symmetric about the FOE, so the median is the rotation's shift), or,
  when the frames carry the vehicle's attitude (``rotation = "auto"``: the simulator's
  flights), where the attitude's change puts it (one near object beside the way holds most of
  the tracked points and drags their median); with ``rotation = "homography"`` the baseline
  frame is turned by the attitude's whole change instead (``K R K^-1``: a roll turns the image
  about its centre, and a pitch spreads a wide frame's rows, which no shift takes out).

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
from looming.perception.proximity import (
    ProximityResult,
    TrackHistory,
    match_scales,
    refine,
    turned_as_now,
)
from looming.perception.tracking import TrackingResult
from looming.types import Attitude, Obstacle, focal_px

if TYPE_CHECKING:
    from looming.config import Config

#: the first half of an FOE measurement: (t, then frame, now frame, corners then,
#: corners now, tracked forward).
_FoePending = tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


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
#: online FOE: corners tracked over FOE_BASELINE_S needed for one measurement of the travel
#: direction, and the most used (the cost of the essential matrix grows with them).
FOE_MIN_TRACKS = 20
FOE_MAX_TRACKS = 120
FOE_BASELINE_S = 0.3
#: ... a corner counts when tracked back it lands this close to where it started, px.
FOE_FB_PX = 1.0
#: the window ahead and its halves are searched from the last frame's best scale, climbing to
#: the nearest peak, and over the whole range of scales at least this often, s.
FULL_SEARCH_S = 0.5
#: the ground test of the window ahead runs when it reads a time to contact under this, s
#: (beyond, it predicts no contact the decision acts on; the test costs two more matches).
GROUND_CHECK_S = 10.0
#: the stage works on the frames halved (Gaussian pyramid) while wider than this, px.
FOE_MAX_WIDTH_PX = 486
#: ... one measurement at most this often, s, until the median stands (FOE_MIN_MEASURES) ...
FOE_EVERY_S = 0.1
#: ... and then at most this often, s (each costs 2-5 ms; a median over ``foe_window_s`` of a
#: fixed camera's direction of travel needs no more).
FOE_SETTLED_EVERY_S = 0.3
#: ... a direction counts only when its forward component is at least this fraction of it
#: (a sidestep or a turn on the spot puts the FOE outside the view).
FOE_MIN_FORWARD = 0.3
#: ... and the median needs this many of them (else the image centre).
FOE_MIN_MEASURES = 10
#: ... with frames closer than this, s, a measurement is split over two frames (its cost,
#: 2-5 ms, then never falls on one frame whole).
FOE_SPLIT_BELOW_S = 0.05
#: ... and its essential matrix is found by this robust estimator.
FOE_METHOD = cv2.RANSAC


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


def reduced(grey: np.ndarray) -> tuple[np.ndarray, float]:
    """``grey`` halved (Gaussian pyramid) while wider than :data:`FOE_MAX_WIDTH_PX`, and the
    factor: the stage measures the FOE and the window ahead on what a 243-486 px wide frame
    shows, so its template sizes, search margins and thresholds in px mean the same at every
    input size (at twice the bicycle set's size, full-size matching read the road's texture as
    a 2 s contact), and it costs less."""
    k = 1.0
    while grey.shape[1] > FOE_MAX_WIDTH_PX:
        grey, k = cv2.pyrDown(grey), k / 2.0
    return grey, k


def contains(box: tuple[int, int, int, int], point: tuple[float, float], margin_px: float) -> bool:
    """``box`` (x, y, w, h) grown by ``margin_px`` on each side contains ``point``."""
    x, y, w, h = box
    px, py = point
    return (x - margin_px <= px <= x + w + margin_px) and (y - margin_px <= py <= y + h + margin_px)


class Course(Stage[CourseResult]):
    """The FOE, the on-course test of each obstacle and the window ahead (module doc)."""

    name = "course"
    section = "course"

    def __init__(self, cfg: CourseConfig, expansion: bool = True, speed_mps: float = 1.0) -> None:
        self.cfg = cfg
        self.expansion = expansion
        self.speed_mps = speed_mps
        self.scales = np.round(np.arange(1.0, SCALE_MAX + 1e-9, SCALE_STEP), 4)
        self._frames: deque[tuple[float, np.ndarray, Attitude | None]] = deque()
        self.tracks = TrackHistory(cfg.baseline_s)
        self._foes: deque[tuple[float, float, float]] = deque()  # (t, x, y) measured FOEs
        self._foe_at = -math.inf
        self._pending: _FoePending | None = None
        self._last_t = -math.inf
        self._best: dict[str, tuple[float, int]] = {}  # window -> (t, best scale index)
        self._full_at = -math.inf
        self._full, self._t, self._box_y = True, 0.0, 0
        self._started_at: float | None = None
        #: the FOE of the last frame, px (``None`` before the first).
        self.foe_px: tuple[float, float] | None = None

    @classmethod
    def from_config(cls, config: Config) -> Course:
        # the window ahead is an expansion cue: off with the proximity stage (flow-only mode)
        return cls(config.course, expansion=config.proximity.enabled,
                   speed_mps=config.decision.cruise_mps)

    def reset(self) -> None:
        self._frames.clear()
        self.tracks.reset()
        self._foes.clear()
        self._foe_at = -math.inf
        self._pending = None
        self._last_t = -math.inf
        self._best.clear()
        self._full_at = -math.inf
        self._started_at = None

    def margin_px(self, width_px: int) -> float:
        """``margin_deg`` in px at the image centre of a frame ``width_px`` wide."""
        return self.focal_px(width_px) * math.tan(math.radians(self.cfg.margin_deg))

    def process(self, frame: FrameState) -> CourseResult:
        grey, t = frame.grey, frame.t_s
        tracks = frame.get("tracking", TrackingResult)
        self.tracks.push(t, tracks.ids, tracks.points)
        small, k = reduced(grey)  # the stage's images: the same at every frame size
        self._frames.append((t, small, frame.attitude))
        while len(self._frames) > 2 and self._frames[1][0] <= t - self.cfg.baseline_s - 1e-9:
            self._frames.popleft()
        h, w = grey.shape[:2]
        base = self.tracks.baseline(t)
        foe_small = self.foe(small, t)
        foe = self.foe_px = (foe_small[0] / k, foe_small[1] / k)
        margin = self.margin_px(w)
        obstacles = tuple(
            dataclasses.replace(ob, on_course=contains(ob.bbox_px, self._centre(ob, tracks, base, foe),
                                                       margin + self.footprint_px(ob, w)))
            for ob in frame.get("proximity", ProximityResult).obstacles)
        ahead = self._ahead(small, t, foe_small, tracks, k) if self.expansion else None
        return CourseResult(foe, ahead, obstacles + ((ahead,) if ahead is not None else ()))

    def off(self, frame: FrameState) -> CourseResult:
        h, w = frame.grey.shape[:2]
        return CourseResult((w / 2.0, h / 2.0), None,
                            frame.get("proximity", ProximityResult).obstacles)

    def footprint_px(self, ob: Obstacle, width_px: int) -> float:
        """``footprint_m`` seen at ``ob``'s depth (its time to contact times the cruise speed),
        px: at most the focal length (45 degrees); 0 for an obstacle not approaching."""
        if self.cfg.footprint_m <= 0 or not (ob.approaching and math.isfinite(ob.ttc_s)):
            return 0.0
        f = self.focal_px(width_px)
        depth = max(1e-6, ob.ttc_s * self.speed_mps)
        return min(f, f * self.cfg.footprint_m / depth)

    def focal_px(self, width_px: int) -> float:
        """The focal length in px of a frame ``width_px`` wide with ``hfov_deg``."""
        return focal_px(width_px, self.cfg.hfov_deg)

    def foe(self, grey: np.ndarray, t: float) -> tuple[float, float]:
        """The FOE: the image centre, or with ``foe = "online"`` the median of the travel
        directions measured over the last ``foe_window_s`` (module doc), px."""
        h, w = grey.shape[:2]
        centre = (w / 2.0, h / 2.0)
        if self.cfg.foe != "online":
            return centre
        if self._pending is not None:  # the second half of a measurement begun last frame
            self._add_foe(self._pending[0], self._foe_finish(self._pending))
            self._pending = None
        every = FOE_EVERY_S if len(self._foes) < FOE_MIN_MEASURES else FOE_SETTLED_EVERY_S
        if t - self._foe_at >= every - 1e-9:
            begun = self._foe_begin(grey, t)
            self._foe_at = t
            if begun == "still":  # no motion to measure: try again at the slower rate
                self._foe_at += FOE_SETTLED_EVERY_S - FOE_EVERY_S
            elif isinstance(begun, tuple):
                if t - self._last_t < FOE_SPLIT_BELOW_S:
                    self._pending = begun  # finished next frame (halves the peak cost)
                else:
                    self._add_foe(t, self._foe_finish(begun))
        self._last_t = t
        while self._foes and self._foes[0][0] <= t - self.cfg.foe_window_s - 1e-9:
            self._foes.popleft()
        if len(self._foes) < FOE_MIN_MEASURES:
            return centre
        xs = np.fromiter((f[1] for f in self._foes), float)
        ys = np.fromiter((f[2] for f in self._foes), float)
        return (float(np.clip(np.median(xs), 0, w - 1)), float(np.clip(np.median(ys), 0, h - 1)))

    def _add_foe(self, t: float, found: tuple[float, float] | None) -> None:
        if found is not None:
            self._foes.append((t, found[0], found[1]))

    def _foe_begin(self, grey: np.ndarray, t: float) -> _FoePending | str | None:
        """The first half of one measurement of the travel direction (:meth:`_foe_finish`
        the second): corners of the whole frame :data:`FOE_BASELINE_S` back tracked into this
        one (pyramidal Lucas-Kanade; the pipeline's own tracks lie on the foreground only).
        ``"still"`` when they hardly moved, ``None`` when too few were found."""
        base = self._baseline(t, FOE_BASELINE_S)
        if base is None:
            return None
        prev = base[1]  # the stage's frames are reduced already (reduced())
        then = cv2.goodFeaturesToTrack(prev, FOE_MAX_TRACKS, 0.01, 8)
        if then is None or len(then) < FOE_MIN_TRACKS:
            return None
        now, status, _ = cv2.calcOpticalFlowPyrLK(prev, grey, then, None, winSize=(15, 15),
                                                  maxLevel=3)
        tracked = status[:, 0] == 1
        if (not tracked.any()
                or float(np.median(np.linalg.norm((now - then)[tracked, 0], axis=1))) < 0.5):
            return "still"
        return (t, prev, grey, then, now, tracked)

    def _foe_finish(self, begun: _FoePending) -> tuple[float, float] | None:
        """The second half: the corners tracked back (forward-backward check), the essential
        matrix of the two views (RANSAC), its translation as a point of the image, px, or
        ``None`` when no one forward motion explains most of the corners."""
        _, prev, grey, then, now, tracked = begun
        back, status_b, _ = cv2.calcOpticalFlowPyrLK(grey, prev, now, None, winSize=(15, 15),
                                                     maxLevel=3)
        ok = (tracked & (status_b[:, 0] == 1)
              & (np.linalg.norm((back - then)[:, 0], axis=1) < FOE_FB_PX))
        if int(ok.sum()) < FOE_MIN_TRACKS:
            return None
        p0 = then[ok, 0].astype(np.float64)
        p1 = now[ok, 0].astype(np.float64)
        h, w = grey.shape[:2]
        f = self.focal_px(w)
        k = np.array([[f, 0.0, w / 2.0], [0.0, f, h / 2.0], [0.0, 0.0, 1.0]])
        e, mask = cv2.findEssentialMat(p0, p1, k, method=FOE_METHOD, prob=0.999, threshold=1.0,
                                       maxIters=200)
        if e is None or e.shape != (3, 3):
            return None
        inliers, _, tr, _ = cv2.recoverPose(e, p0, p1, k, mask=mask)
        if inliers < max(FOE_MIN_TRACKS, 0.5 * len(p0)):
            return None  # no one motion explains most of the corners
        d = tr[:, 0] if tr[2, 0] >= 0 else -tr[:, 0]
        if d[2] < FOE_MIN_FORWARD * float(np.linalg.norm(d)):
            return None
        p = k @ (d / d[2])
        if not (0 <= p[0] < w and 0 <= p[1] < h):
            return None
        return float(p[0]), float(p[1])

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

    def _baseline(self, t: float, span_s: float | None = None
                  ) -> tuple[float, np.ndarray, Attitude | None] | None:
        """The stored frame closest to ``span_s`` (default ``baseline_s``) before ``t`` (its
        time, image and attitude), or ``None`` when none lies within BASELINE_TOLERANCE of
        that span."""
        span = self.cfg.baseline_s if span_s is None else span_s
        older = list(self._frames)[:-1]
        if not older:
            return None
        target = t - span
        tb, grey, att = min(older, key=lambda f: abs(f[0] - target))
        if abs(tb - target) > BASELINE_TOLERANCE * span:
            return None
        return tb, grey, att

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

    def _match(self, name: str, prev: np.ndarray, grey: np.ndarray,
               box: tuple[int, int, int, int], prev_centre: tuple[float, float]
               ) -> tuple[int, np.ndarray] | None:
        """:func:`match_scales` of window ``name``, from its best scale of the last frame when
        that is recent and no full search is due (FULL_SEARCH_S)."""
        last = self._best.get(name)
        start = (last[1] if last is not None and not self._full and self._t - last[0] <= 0.25
                 else None)
        found = match_scales(prev, grey, box, prev_centre, self.scales, SEARCH_PX,
                             MAX_TEMPLATE_PX, coarse=True, crop_at_edges=True, start=start)
        if found is None:
            self._best.pop(name, None)
        else:
            self._best[name] = (self._t, found[0])
        return found

    def _half_scale(self, prev: np.ndarray, grey: np.ndarray, box: tuple[int, int, int, int],
                    shift: tuple[float, float]) -> float | None:
        """The scale of one half of the window ahead, or ``None`` (no match or a poor one)."""
        x, y, w, h = box
        found = self._match("top" if y == self._box_y else "bottom", prev, grey, box,
                            (x + w / 2.0 - shift[0], y + h / 2.0 - shift[1]))
        if found is None or float(found[1][found[0]]) < self.cfg.min_score:
            return None
        return refine(self.scales, found[1], found[0])

    def _off_ground(self, prev: np.ndarray, grey: np.ndarray, box: tuple[int, int, int, int],
                    shift: tuple[float, float], scale: float, dt: float = 0.0,
                    foe_y: float = 0.0) -> float:
        """The window's scale, or its upper half's when the window is ground.

        The road ahead seen below the horizon comes closer row by row (its distance is
        ``f h / (y - y_horizon)``), so the lower half of a window on it expands faster than the
        upper half, while an upright obstacle expands as one. When the lower half's time to
        contact is ``ground_ratio`` times shorter than the upper half's, the window's time to
        contact is the upper half's: what stands above the road.

        With ``ground_clear_m``, the lower half is ground only when the surface it shows lies
        that far below the camera: a horizontal surface ``h`` below, seen ``dy`` rows below the
        FOE, is ``f h / dy`` away and grows by ``s - 1 = v dt dy / (f h)`` over ``dt`` at the
        speed ``v``, so ``h = v dt dy / (f (s - 1))``. A crate's top 0.2 m below the camera
        expands five times faster than the ground 1 m below, and is what the vehicle hits."""
        x, y, w, h = box
        top = self._half_scale(prev, grey, (x, y, w, h // 2), shift)
        bottom = self._half_scale(prev, grey, (x, y + h // 2, w, h - h // 2), shift)
        if top is None or bottom is None or bottom <= 1.0 + 1e-3:
            return scale
        if self.cfg.ground_clear_m > 0 and dt > 0:
            dy = max(1.0, y + h // 2 + (h - h // 2) / 2.0 - foe_y)  # the lower half's centre
            below_m = self.speed_mps * dt * dy / (self.focal_px(grey.shape[1]) * (bottom - 1.0))
            if below_m < self.cfg.ground_clear_m:
                return scale  # too close below the camera to be the ground
        # tau = dt / (s - 1): tau_bottom * ratio < tau_top  <=>  (s_top - 1) * ratio < s_bottom - 1
        if (top - 1.0) * self.cfg.ground_ratio < bottom - 1.0:
            return top
        return scale

    def _ahead(self, grey: np.ndarray, t: float, foe: tuple[float, float],
               tracks: TrackingResult, k: float = 1.0) -> Obstacle | None:
        """The window ahead in the reduced frame ``grey`` (``k`` times the input's size), as an
        obstacle in the input's pixels."""
        base = self._baseline(t)
        if base is None:
            return None
        tb, prev, att_then = base
        dt = t - tb
        h, w = grey.shape[:2]
        bw = max(16, int(round(w * self.cfg.window_fraction)))
        bh = max(16, int(round(h * self.cfg.window_fraction)))
        x0 = int(round(min(max(0.0, foe[0] - bw / 2.0), w - bw)))
        y0 = int(round(min(max(0.0, foe[1] - bh / 2.0), h - bh)))
        box = (x0, y0, bw, bh)
        att_now = self._frames[-1][2]
        if self.cfg.rotation == "homography" and att_then is not None and att_now is not None:
            prev = turned_as_now(prev, att_then, att_now, self.focal_px(w))
            sx = sy = 0.0
        elif self.cfg.rotation == "auto" and att_then is not None and att_now is not None:
            sx, sy = att_then.image_shift(att_now, self.focal_px(w))
        else:
            sx, sy = self._shift(tb, tracks)
            sx, sy = sx * k, sy * k  # the tracks are in the input's pixels
        centre = (x0 + bw / 2.0, y0 + bh / 2.0)
        self._t, self._box_y = t, y0
        if self._started_at is None:
            self._started_at = t
        # in full: every FULL_SEARCH_S, and over the first FULL_SEARCH_S after a start
        self._full = (t - self._full_at >= FULL_SEARCH_S - 1e-9
                      or t - self._started_at < FULL_SEARCH_S - 1e-9)
        if self._full:
            self._full_at = t
        found = self._match("ahead", prev, grey, box, (centre[0] - sx, centre[1] - sy))
        if found is None:
            return None
        best, scores = found
        scale = refine(self.scales, scores, best)
        score = float(scores[best])
        if self.cfg.ground_ratio > 0 and scale > 1.0 + dt / GROUND_CHECK_S:
            scale = self._off_ground(prev, grey, box, (sx, sy), scale, dt, foe[1])
        approaching = score >= self.cfg.min_score and scale > 1.0 + 1e-3
        ttc = dt / (scale - 1.0) if approaching else math.inf
        box_in = (int(round(x0 / k)), int(round(y0 / k)), int(round(bw / k)), int(round(bh / k)))
        return Obstacle(bbox_px=box_in, centre_px=(centre[0] / k, centre[1] / k), n_points=0,
                        scale=scale, score=score, approaching=approaching, ttc_s=ttc,
                        on_course=True, kind="ahead")

