"""Proximity by multi-scale template matching (thesis 4.5, Algorithm 3), with a time baseline and
a time to contact.

For each obstacle, the current frame's window around it is matched (TM_CCOEFF_NORMED, eq. 19)
against the frame ``baseline_s`` earlier enlarged by each scale in ``scale_min..scale_max``
(``n_scales`` sizes; 1.1..1.9 in 9 sizes as in the thesis) and, by default, 1.0. The best scale s
says how much the obstacle grew; it is approaching when s >= ``s_theta`` with a score of at least
``min_score``, and its time to contact is ``tau = dt / (s - 1)`` (Lee 1976, thesis ref. [48]), s
refined between the sampled scales by a parabola through the best score and its neighbours.

Growth is measured against smaller scales: when the smallest scale cannot be scored (its
baseline region, the largest, falls off the frame, as it does for a window that fills the frame
and moved sideways), only the larger scales, whose regions are smaller, are compared, and the
smallest of them that can be scored tends to win by default. ``scale_check = "peak"`` then
gives no match when the best scale is that smallest scored one (it beat no smaller scale);
``"unit"`` gives no match whenever the smallest scale could not be scored.

Why the baseline: at 1 m/s and 15 fps an obstacle 2 m away grows by about 3.5% a frame, so
consecutive frames never reach the thesis's scales; a baseline of 0.3 s brings 2 m to about 1.18.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from looming.config import DecisionConfig, DepthConfig, ProximityConfig
from looming.perception.base import FrameState, Stage
from looming.perception.depth import DepthResult
from looming.perception.grouping import bbox_of, group_points
from looming.perception.tracking import TrackingResult
from looming.types import Attitude, Obstacle, focal_px

if TYPE_CHECKING:
    from looming.config import Config


@dataclass(frozen=True)
class ScaleMatch:
    """The result of matching one window.

    Attributes:
        scale: best (refined) scale, 1.0 = no growth; ``nan`` if the window could not be matched.
        score: TM_CCOEFF_NORMED score at the best sampled scale.
        dt_s: time between the baseline frame and the current one, s.
        ttc_s: ``dt_s / (scale - 1)`` when scale > 1, else ``inf``.
    """

    scale: float
    score: float
    dt_s: float
    ttc_s: float


NO_MATCH = ScaleMatch(float("nan"), float("nan"), 0.0, math.inf)


def scales_of(cfg: ProximityConfig) -> np.ndarray:
    """The sampled scales, ascending: 1.0 (if ``include_unit_scale``) then scale_min..scale_max."""
    s = np.linspace(cfg.scale_min, cfg.scale_max, cfg.n_scales)
    if cfg.include_unit_scale and cfg.scale_min > 1.0:
        s = np.concatenate(([1.0], s))
    return s


#: with ``crop_at_edges``, a scale is scored only when at least this fraction of the template's
#: area keeps its counterpart inside the baseline frame.
MIN_VISIBLE_FRACTION = 0.5


def match_scales(prev: np.ndarray, curr: np.ndarray, box: tuple[int, int, int, int],
                 prev_centre: tuple[float, float], scales: np.ndarray, search_px: int,
                 max_side_px: int, coarse: bool = False,
                 crop_at_edges: bool = False, start: int | None = None
                 ) -> tuple[int, np.ndarray] | None:
    """Score each scale: the current window ``box`` against the baseline frame around
    ``prev_centre`` enlarged by the scale.

    With ``coarse``, every other scale is scored first, then the two neighbours of the best
    one (and of a better neighbour, until the best has both neighbours scored): the same best
    scale and refinement whenever the scores rise to one peak and fall, for about 6 of the 10
    matches. Scales not scored are left at -1. With ``start`` as well (a scale index, e.g. the
    best of the last frame: a window's scale changes little from frame to frame), the search
    begins there and climbs to the nearest peak: 3-5 matches.

    With ``crop_at_edges``, when the baseline region of a scale runs off the frame, the template
    is cropped by the same part, so the scale is scored on what both frames show. Without it
    such a scale is scored only if the clipped region still holds the whole template: near the
    frame's edges (a frame-filling window, a turn) the small scales then go unscored and a
    larger one wins by default.

    Returns the index of the best scale and the ``(S,)`` scores, or ``None`` when the window
    falls off the frame.
    """
    x, y, w, h = box
    templ = curr[y : y + h, x : x + w]
    if templ.size == 0:
        return None
    _, std = cv2.meanStdDev(templ)
    if float(std[0, 0]) < 1.0:
        return None
    shrink = min(1.0, max_side_px / max(w, h))
    if shrink < 1.0:
        templ = cv2.resize(templ, (max(8, int(w * shrink)), max(8, int(h * shrink))),
                           interpolation=cv2.INTER_AREA)
    th, tw = templ.shape[:2]
    H, W = prev.shape[:2]
    pcx, pcy = prev_centre
    n = len(scales)
    scores = np.full(n, -1.0)
    done = np.zeros(n, bool)

    def score(i: int) -> None:
        done[i] = True
        s = float(scales[i])
        # Region of the baseline frame that grows onto the window at scale s, plus a search margin
        # (search_px in the current frame's pixels).
        half_w = (w / 2.0 + search_px / shrink) / s
        half_h = (h / 2.0 + search_px / shrink) / s
        x0, x1 = int(round(pcx - half_w)), int(round(pcx + half_w))
        y0, y1 = int(round(pcy - half_h)), int(round(pcy + half_h))
        f = s * shrink
        t = templ
        if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
            # clip: a partly visible region is still matched on what is left
            cut = (max(0, -x0), max(0, x1 - W), max(0, -y0), max(0, y1 - H))  # l, r, t, b
            x0, y0, x1, y1 = max(0, x0), max(0, y0), min(W, x1), min(H, y1)
            if crop_at_edges:
                # the same part of the template has no counterpart in the baseline frame
                cl, cr, ct, cb = (int(np.ceil(c * f)) for c in cut)
                vw, vh = tw - cl - cr, th - ct - cb
                if vw < 8 or vh < 8 or vw * vh < MIN_VISIBLE_FRACTION * tw * th:
                    return
                t = templ[ct : th - cb, cl : tw - cr]
                _, t_std = cv2.meanStdDev(t)
                if float(t_std[0, 0]) < 1.0:
                    return
        if x1 - x0 < 4 or y1 - y0 < 4:
            return
        region = prev[y0:y1, x0:x1]
        big = cv2.resize(region, (max(1, int(round((x1 - x0) * f))), max(1, int(round((y1 - y0) * f)))),
                         interpolation=cv2.INTER_LINEAR)
        if big.shape[0] < t.shape[0] or big.shape[1] < t.shape[1]:
            return
        res = cv2.matchTemplate(big, t, cv2.TM_CCOEFF_NORMED)
        scores[i] = float(cv2.minMaxLoc(res)[1])

    if not coarse or n < 4:
        for i in range(n):
            score(i)
    else:
        for i in ((min(max(0, start), n - 1),) if start is not None else range(0, n, 2)):
            score(i)
        while True:
            best = int(np.argmax(scores))
            todo = [j for j in (best - 1, best + 1) if 0 <= j < n and not done[j]]
            if not todo:
                break
            for j in todo:
                score(j)
    if scores.max() <= -1.0:
        return None
    return int(np.argmax(scores)), scores


def refine(scales: np.ndarray, scores: np.ndarray, best: int) -> float:
    """Sub-sample scale: the vertex of the parabola through the best score and its neighbours."""
    if best == 0 or best == len(scales) - 1:
        return float(scales[best])
    y0, y1, y2 = scores[best - 1], scores[best], scores[best + 1]
    denom = y0 - 2 * y1 + y2
    if denom >= 0 or min(y0, y2) <= -1.0:
        return float(scales[best])
    offset = 0.5 * (y0 - y2) / denom  # in units of the local step, within [-0.5, 0.5]
    step = scales[best + 1] - scales[best] if offset > 0 else scales[best] - scales[best - 1]
    return float(scales[best] + max(-0.5, min(0.5, offset)) * step)


class TemplateMatcher:
    """Keeps a short history of grey frames and matches obstacles against the baseline frame.

    ``push(grey, t_s)`` adds the current frame; ``match(box, shift)`` matches one obstacle:
    ``box`` its window in the current frame, ``shift_px`` its expected displacement from the
    baseline frame to now (from the tracked flow), px.
    """

    #: frames kept at most, whatever the baseline (a bound on memory for a high frame rate).
    MAX_FRAMES = 256

    def __init__(self, cfg: ProximityConfig) -> None:
        self.cfg = cfg
        self.scales = scales_of(cfg)
        self._history: deque[tuple[float, np.ndarray]] = deque(maxlen=self.MAX_FRAMES)

    def reset(self) -> None:
        self._history.clear()

    def push(self, grey: np.ndarray, t_s: float) -> None:
        self._history.append((t_s, grey))
        # keep a little more than the baseline
        while len(self._history) > 2 and self._history[1][0] <= t_s - self.cfg.baseline_s - 1e-9:
            self._history.popleft()

    def baseline(self) -> tuple[float, np.ndarray] | None:
        """The frame closest to ``baseline_s`` before the newest (never the newest itself)."""
        if len(self._history) < 2:
            return None
        t_now = self._history[-1][0]
        target = t_now - self.cfg.baseline_s
        best = min(list(self._history)[:-1], key=lambda item: abs(item[0] - target))
        return best

    def match(self, box: tuple[int, int, int, int], shift_px: tuple[float, float] = (0.0, 0.0)
              ) -> ScaleMatch:
        """The growth of the window ``box`` since the baseline frame (Algorithm 3)."""
        base = self.baseline()
        if base is None:
            return NO_MATCH
        t_prev, prev = base
        t_now, curr = self._history[-1]
        dt = t_now - t_prev
        if dt <= 0:
            return NO_MATCH
        cfg = self.cfg
        x, y, w, h = box
        H, W = curr.shape[:2]
        # grow the window by the margin, to at least the minimum template side
        mw = max(cfg.min_template_px, int(round(w * (1 + 2 * cfg.template_margin))))
        mh = max(cfg.min_template_px, int(round(h * (1 + 2 * cfg.template_margin))))
        cx, cy = x + w / 2.0, y + h / 2.0
        x0 = int(max(0, min(W - mw, round(cx - mw / 2.0))))
        y0 = int(max(0, min(H - mh, round(cy - mh / 2.0))))
        mw, mh = min(mw, W - x0), min(mh, H - y0)
        if mw < 8 or mh < 8:
            return NO_MATCH
        win_cx, win_cy = x0 + mw / 2.0, y0 + mh / 2.0
        prev_centre = (win_cx - shift_px[0], win_cy - shift_px[1])
        found = match_scales(prev, curr, (x0, y0, mw, mh), prev_centre, self.scales,
                             cfg.search_px, cfg.max_template_px, coarse=cfg.scale_search == "coarse",
                             crop_at_edges=cfg.crop_at_edges)
        if found is None:
            return NO_MATCH
        best, scores = found
        if cfg.scale_check != "off" and scores[0] <= -1.0 and (
                cfg.scale_check == "unit" or best == int(np.argmax(scores > -1.0))):
            # the smallest scale (1.0) fell off the frame, and the best one beat no smaller
            # scale ("peak") or nothing was compared with no growth ("unit") (module doc)
            return NO_MATCH
        scale = refine(self.scales, scores, best)
        ttc = dt / (scale - 1.0) if scale > 1.0 + 1e-6 else math.inf
        return ScaleMatch(scale, float(scores[best]), dt, ttc)


def constellation_scale(then: np.ndarray, now: np.ndarray, min_pair_px: float,
                        max_pairs: int = 2000) -> tuple[float, int]:
    """Growth of a set of tracked points between two times: the median ratio of the distances
    between pairs of points now and then.

    Args:
        then: ``(K, 2) float32`` positions at the baseline time, px.
        now: ``(K, 2) float32`` the same points now, px.
        min_pair_px: pairs closer than this at the baseline are ignored (noisy ratio).
        max_pairs: at most this many pairs are used (evenly sampled).

    Returns:
        ``(scale, n_pairs)``; scale is ``nan`` when no pair qualifies.
    """
    k = then.shape[0]
    if k < 2:
        return float("nan"), 0
    i, j = np.triu_indices(k, 1)
    if i.size > max_pairs:
        sel = np.linspace(0, i.size - 1, max_pairs).astype(np.int64)
        i, j = i[sel], j[sel]
    d_then = np.hypot(*(then[i] - then[j]).T)
    ok = d_then >= min_pair_px
    if not ok.any():
        return float("nan"), 0
    d_now = np.hypot(*(now[i[ok]] - now[j[ok]]).T)
    return float(np.median(d_now / d_then[ok])), int(ok.sum())


def turned_as_now(then_img: np.ndarray, before: Attitude, now: Attitude,
                  focal_px: float) -> np.ndarray:
    """The frame ``then_img`` (taken at attitude ``before``) turned as the camera has turned
    since (yaw, pitch and roll, the rotation's homography over the whole frame,
    :meth:`~looming.types.Attitude.image_rotation`, principal point at the centre): what is
    left between it and the frame taken at ``now`` is the translation's."""
    h, w = then_img.shape[:2]
    hom = before.image_rotation(now, focal_px, (w / 2.0, h / 2.0))
    return cv2.warpPerspective(then_img, hom, (w, h), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE)


def rotation_growth(then: np.ndarray, before: Attitude | None, now: Attitude | None,
                    shape: tuple[int, ...], hfov_deg: float, min_pair_px: float) -> float:
    """The growth :func:`constellation_scale` reads for points at ``then`` (px) when the camera
    only rotates from attitude ``before`` to ``now`` (:meth:`~looming.types.Attitude.
    image_rotation`, a pinhole of ``hfov_deg`` across a frame of ``shape``). A wide-angle
    frame's rows spread apart as the nose goes down (a quadrotor accelerating): points in the
    upper rows read 1.1 for 8 degrees at 90 degrees of view, with no depth in it. 1.0 when an
    attitude is unknown or too few pairs are far enough apart."""
    if before is None or now is None or then.shape[0] < 2:
        return 1.0
    h, w = shape[:2]
    hom = before.image_rotation(now, focal_px(w, hfov_deg), (w / 2.0, h / 2.0))
    moved = cv2.perspectiveTransform(then.reshape(-1, 1, 2).astype(np.float64), hom)
    s, _ = constellation_scale(then.astype(np.float64), moved.reshape(-1, 2), min_pair_px)
    return s if np.isfinite(s) else 1.0


class TrackHistory:
    """Positions of tracked points by id over the last ``horizon_s`` seconds (and the
    vehicle's attitude at each time, when the frames carry it)."""

    def __init__(self, horizon_s: float) -> None:
        self.horizon_s = horizon_s
        self._frames: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self._attitudes: dict[float, Attitude] = {}

    def reset(self) -> None:
        self._frames.clear()
        self._attitudes.clear()

    def push(self, t_s: float, ids: np.ndarray, points: np.ndarray,
             attitude: Attitude | None = None) -> None:
        self._frames.append((t_s, ids, points))
        if attitude is not None:
            self._attitudes[t_s] = attitude
        while len(self._frames) > 2 and self._frames[1][0] <= t_s - self.horizon_s - 1e-9:
            self._attitudes.pop(self._frames.popleft()[0], None)

    def attitude(self, t_s: float) -> Attitude | None:
        """The vehicle's attitude pushed with the frame of time ``t_s``, or ``None``."""
        return self._attitudes.get(t_s)

    def baseline(self, t_s: float) -> tuple[float, np.ndarray, np.ndarray] | None:
        """The stored frame closest to ``horizon_s`` before ``t_s`` (not ``t_s`` itself)."""
        older = [f for f in self._frames if f[0] < t_s - 1e-9]
        if not older:
            return None
        target = t_s - self.horizon_s
        return min(older, key=lambda f: abs(f[0] - target))


def similarity_fit(then: np.ndarray, now: np.ndarray, tol_px: float) -> tuple[float, float]:
    """The one similarity (scale, rotation, translation) that most of a group's tracks follow.

    An approaching rigid obstacle's image grows about one point, so its tracked points move by
    one similarity; two depth layers merged into one group (parallax), the scene seen through a
    turning wide-angle (distorting) lens and mismatched tracks do not. Fitted with RANSAC
    (``cv2.estimateAffinePartial2D``, deterministic) and refined on the inliers.

    Args:
        then: ``(K, 2) float32`` positions at the baseline time, px.
        now: ``(K, 2) float32`` the same points now, px.
        tol_px: a point agrees when the fit maps it within this distance of where it is now.

    Returns:
        ``(scale, inlier_fraction)``; ``(nan, 0.0)`` for fewer than 3 points or no fit.
    """
    if then.shape[0] < 3:
        return float("nan"), 0.0
    m, inliers = cv2.estimateAffinePartial2D(
        then.reshape(-1, 1, 2).astype(np.float32), now.reshape(-1, 1, 2).astype(np.float32),
        method=cv2.RANSAC, ransacReprojThreshold=float(tol_px), maxIters=500, confidence=0.995,
    )
    if m is None or inliers is None:
        return float("nan"), 0.0
    return float(math.hypot(m[0, 0], m[1, 0])), float(inliers.mean())


# ---------------------------------------------------------------------------------------------
# The stage: obstacles from the tracked points, and their expansion by a named strategy


@dataclass(frozen=True)
class Expansion:
    """How much one obstacle grew over the baseline, as a strategy measured it.

    Attributes:
        scale: growth since the baseline (1.0 = none); ``nan`` when not measured.
        score: the template match's score (TM_CCOEFF_NORMED); ``nan`` for the tracks.
        ttc_s: time to contact, s; ``inf`` when none.
        approaching: the growth counts as an approach.
    """

    scale: float
    score: float
    ttc_s: float
    approaching: bool


#: a strategy that looked and found no usable estimate (the obstacle gets none; no fallback).
NO_EXPANSION = Expansion(float("nan"), float("nan"), math.inf, False)


@dataclass(frozen=True)
class Group:
    """One obstacle candidate as the expansion strategies see it.

    Attributes:
        points: ``(K, 2) float32`` its tracked points in this frame, px.
        prev_points: ``(K, 2) float32`` the same points in the previous frame, px.
        ids: ``(K,) int64`` their track ids.
        box: ``(x, y, w, h)`` its window in this frame, px.
        t_s: this frame's time, s.
        dt_s: time since the previous frame, s (> 0).
    """

    points: np.ndarray
    prev_points: np.ndarray
    ids: np.ndarray
    box: tuple[int, int, int, int]
    t_s: float
    dt_s: float


#: ``strategy(stage, group)`` -> the group's expansion, or ``None`` when the strategy has no
#: answer (a fused strategy then asks the next one).
ExpansionStrategy = Callable[["Proximity", Group], "Expansion | None"]


def expansion_by_tracks(stage: Proximity, g: Group) -> Expansion | None:
    """The growth of the group's tracked point constellation over the baseline
    (:func:`constellation_scale`); with ``min_inliers``, only when the points follow one
    similarity. ``None`` with fewer than ``min_track_pairs`` pairs tracked over the baseline."""
    pc = stage.cfg
    base = stage.tracks.baseline(g.t_s)
    if base is None:
        return None
    tb, ids_b, pts_b = base
    _, ig, ib = np.intersect1d(g.ids, ids_b, assume_unique=True, return_indices=True)
    s_tr, n_pairs = constellation_scale(pts_b[ib], g.points[ig], pc.min_pair_px)
    if n_pairs < pc.min_track_pairs or not np.isfinite(s_tr):
        return None
    if (pc.min_inliers > 0
            and similarity_fit(pts_b[ib], g.points[ig], pc.inlier_tol_px)[1] < pc.min_inliers):
        return NO_EXPANSION  # not one object's motion: no estimate
    s_tr /= max(1.0, stage.rotation_growth(tb, pts_b[ib]))
    ttc = (g.t_s - tb) / (s_tr - 1.0) if s_tr > 1.0 + 1e-6 else math.inf
    return Expansion(s_tr, float("nan"), ttc, s_tr >= pc.s_theta)


def expansion_by_template(stage: Proximity, g: Group) -> Expansion | None:
    """Algorithm 3: the group's window matched against the baseline frame at each scale, the
    baseline region placed by the group's flow in this frame. ``None`` without a baseline frame."""
    pc = stage.cfg
    base = stage.matcher.baseline()
    if base is None:
        return None
    # expected displacement since the baseline frame, from this frame's flow
    flow = (g.points - g.prev_points).mean(axis=0)
    steps = (g.t_s - base[0]) / g.dt_s
    m = stage.matcher.match(g.box, (float(flow[0] * steps), float(flow[1] * steps)))
    x, y, w, h = g.box
    grid = np.stack(np.meshgrid(np.linspace(x, x + w, 5), np.linspace(y, y + h, 5)), -1)
    s_rot = stage.rotation_growth(base[0], grid.reshape(-1, 2))
    if s_rot > 1.0 and np.isfinite(m.scale):
        scale = m.scale / s_rot
        m = ScaleMatch(scale, m.score, m.dt_s,
                       m.dt_s / (scale - 1.0) if scale > 1.0 + 1e-6 else math.inf)
    approaching = bool(np.isfinite(m.scale) and m.scale >= pc.s_theta and m.score >= pc.min_score)
    return Expansion(m.scale, m.score, m.ttc_s, approaching)


def expansion_fused(stage: Proximity, g: Group) -> Expansion | None:
    """The tracks when enough points were tracked over the baseline, else the template."""
    found = expansion_by_tracks(stage, g)
    return found if found is not None else expansion_by_template(stage, g)


#: the expansion strategies by name (``proximity.method``).
EXPANSION_STRATEGIES: dict[str, ExpansionStrategy] = {
    "template": expansion_by_template,
    "tracks": expansion_by_tracks,
    "fused": expansion_fused,
}


def expansion_strategy(name: str) -> ExpansionStrategy:
    """The strategy called ``name``; a bad name raises ``ValueError`` listing the valid ones."""
    try:
        return EXPANSION_STRATEGIES[name]
    except KeyError:
        raise ValueError(f"unknown expansion strategy '{name}': choose one of "
                         f"{', '.join(EXPANSION_STRATEGIES)}") from None


@dataclass(frozen=True)
class ProximityResult:
    """The proximity stage's result: the obstacle candidates, largest first, with their
    expansion (``threat`` is left at 0 for the decision stage)."""

    obstacles: tuple[Obstacle, ...]


class Proximity(Stage[ProximityResult]):
    """Obstacles from the tracked points (grouped as in Fig. 4.9) and their expansion.

    The tracked points (``tracking``) are grouped into obstacle candidates, near and far points
    apart with ``decision.group_by_depth`` (``depth``); each of the ``max_obstacles`` largest is
    measured by the strategy ``proximity.method`` (:data:`EXPANSION_STRATEGIES`) unless it lies
    entirely below ``decision.ground_row``. Switched off, the groups are still obstacles (for the
    flow cue), with no expansion.
    """

    name = "proximity"
    section = "proximity"

    def __init__(self, cfg: ProximityConfig, decision: DecisionConfig | None = None,
                 depth: DepthConfig | None = None, hfov_deg: float = 90.0) -> None:
        self.cfg = cfg
        self.decision = decision or DecisionConfig()
        self.depth = depth or DepthConfig()
        self.strategy = expansion_strategy(cfg.method)
        self.matcher = TemplateMatcher(cfg)
        self.tracks = TrackHistory(cfg.baseline_s)
        self.hfov_deg = hfov_deg
        self._now: tuple[Attitude | None, tuple[int, ...]] = (None, (0, 0))

    @classmethod
    def from_config(cls, config: Config) -> Proximity:
        return cls(config.proximity, config.decision, config.depth, config.decision.hfov_deg)

    def reset(self) -> None:
        self.matcher.reset()
        self.tracks.reset()
        self._now = (None, (0, 0))

    def rotation_growth(self, t_then: float, points: np.ndarray) -> float:
        """The growth the camera's rotation alone gives ``points`` (px, at time ``t_then``)
        from then to this frame (:func:`rotation_growth`); 1.0 when a frame did not carry the
        vehicle's attitude or ``proximity.rotation`` is ``off``."""
        now, shape = self._now
        if self.cfg.rotation != "auto" or now is None:
            return 1.0
        return rotation_growth(points, self.tracks.attitude(t_then), now, shape, self.hfov_deg,
                               self.cfg.min_pair_px)

    def process(self, frame: FrameState) -> ProximityResult:
        tracks = frame.get("tracking", TrackingResult)
        self.tracks.push(frame.t_s, tracks.ids, tracks.points, frame.attitude)
        self._now = (frame.attitude, frame.grey.shape)
        self.matcher.push(frame.grey, frame.t_s)
        return ProximityResult(self._obstacles(frame, measure=frame.dt_s > 0))

    def off(self, frame: FrameState) -> ProximityResult:
        return ProximityResult(self._obstacles(frame, measure=False))

    def _obstacles(self, frame: FrameState, measure: bool) -> tuple[Obstacle, ...]:
        d = self.decision
        tracks = frame.get("tracking", TrackingResult)
        near = frame.get("depth", DepthResult).near
        pts, shape = tracks.points, frame.grey.shape
        use_depth = self.depth.enabled
        groups = group_points(pts, shape, d.group_px, d.min_obstacle_points,
                              layers=near if d.group_by_depth and use_depth else None)
        out: list[Obstacle] = []
        for idx in groups[: self.cfg.max_obstacles]:
            p = pts[idx]
            box = bbox_of(p, d.group_px / 2.0, shape)
            n_near = int(near[idx].sum())
            near_fraction = n_near / len(idx)
            found = None
            # entirely below the flight altitude: ground passing under (no threat whatever its
            # expansion, decision stage), so it is not measured (a match can cost milliseconds)
            if measure and not box[1] > d.ground_row * shape[0]:
                found = self.strategy(self, Group(p, tracks.prev_points[idx], tracks.ids[idx],
                                                  box, frame.t_s, frame.dt_s))
            e = found if found is not None else NO_EXPANSION
            c = p.mean(axis=0)
            out.append(Obstacle(
                bbox_px=box, centre_px=(float(c[0]), float(c[1])), n_points=len(idx),
                n_near=n_near, near_fraction=near_fraction,
                near=bool(use_depth and near_fraction >= self.depth.near_fraction),
                scale=e.scale, score=e.score, approaching=e.approaching,
                ttc_s=e.ttc_s if e.approaching else math.inf,
            ))
        return tuple(out)
