"""The pipeline: one frame in, one :class:`~looming.types.FrameResult` out.

    foreground (4.1) -> tracking of the previous frame's points (4.2) -> depth (4.4)
    -> obstacles: tracked points grouped as in Fig. 4.9 -> proximity (4.5) -> decision
    and, for the next frame, features (4.2) inside the mask -> clustering (4.3)

Each stage can be switched off through the config (``foreground.enabled``, ``clustering.enabled``,
``depth.enabled``, ``proximity.enabled``); the thesis's ablations are :class:`~looming.config.Mode`
values that set those switches.
"""

from __future__ import annotations

import logging
import time

import cv2
import numpy as np

from looming import allocator
from looming.config import Config, Mode
from looming.perception.decision import (
    Controller,
    combine,
    lost_track_threat,
    obstacle_threat,
    sector_threat,
)
from looming.perception.clustering import Clustering
from looming.perception.depth import Depth
from looming.perception.features import Features
from looming.perception.foreground import Foreground, roi_rect
from looming.perception.grouping import bbox_of, group_points
from looming.perception.proximity import (
    Proximity,
    TrackHistory,
    constellation_scale,
    similarity_fit,
)
from looming.perception.tracking import Tracking
from looming.raster import paint_circles
from looming.types import Cluster, FrameResult, Obstacle, Threat

log = logging.getLogger(__name__)

STAGES = ("foreground", "tracking", "depth", "features", "clustering", "proximity", "decision")


def to_grey(image: np.ndarray) -> np.ndarray:
    """``(H, W) uint8`` from BGR, BGRA or grey."""
    if image.ndim == 2:
        return image if image.dtype == np.uint8 else cv2.convertScaleAbs(image)
    if image.ndim == 3 and image.shape[2] == 1:
        return image[:, :, 0]
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    raise ValueError(f"unsupported image shape {image.shape}")


def clear_discs(image: np.ndarray, points: np.ndarray, radius_px: int) -> None:
    """Set to 0 the filled circle of ``radius_px`` around each point, in place: the pixels
    ``cv2.circle(image, p, radius_px, 0, -1)`` would clear, for all points at once.

    Args:
        image: ``(H, W) uint8``, C-contiguous, changed in place.
        points: ``(N, 2) float32`` positions, px.
    """
    paint_circles(image, points, radius_px, 0)


class Pipeline:
    """The thesis's obstacle detection and decision, frame by frame.

    Args:
        config: parameters (defaults from :class:`~looming.config.Config`).
        mode: ``proposed``, ``no-foreground``, ``flow-only`` or ``template-only``.

    Creating one applies :func:`looming.allocator.tune` (process-wide; ``LOOMING_MALLOC_TUNING=0``
    turns it off). Call :meth:`process` once per frame in time order. A change of frame size, or time going
    backwards, resets every stage (logged, and ``FrameResult.reset`` is set).
    """

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED) -> None:
        allocator.tune()  # frame-sized buffers from the heap, not fresh pages (looming.allocator)
        self.mode = Mode.parse(mode)
        self.config = self.mode.apply((config or Config()).validate())
        cfg = self.config
        self.foreground = Foreground(cfg.foreground)
        self.features = Features(cfg.features)
        self.clustering = Clustering(cfg.clustering)
        self.tracking = Tracking(cfg.tracking)
        self.depth = Depth(cfg.depth)
        self.proximity = Proximity(cfg.proximity)
        self.controller = Controller(cfg.decision)
        self._shape: tuple[int, int] | None = None
        self._roi_mask: np.ndarray | None = None
        self._prev_grey: np.ndarray | None = None
        self._prev_points = np.empty((0, 2), np.float32)
        self._prev_ids = np.empty(0, np.int64)
        self._next_id = 0
        self.history = TrackHistory(cfg.proximity.baseline_s)
        self._prev_t: float | None = None
        self._count = 0

    def reset(self) -> None:
        """Forget everything carried between frames (the controller too)."""
        for stage in (self.foreground, self.proximity):
            stage.reset()
        self.controller.reset()
        self._shape = None
        self._prev_grey = None
        self._prev_points = np.empty((0, 2), np.float32)
        self._prev_ids = np.empty(0, np.int64)
        self.history.reset()
        self._prev_t = None

    def _reset_for(self, grey: np.ndarray, t_s: float) -> bool:
        shape = grey.shape[:2]
        if self._shape is None:
            self._shape = shape
            self._roi_mask = self._make_roi_mask(shape)
            return True
        reason = None
        if shape != self._shape:
            reason = f"frame size changed from {self._shape[1]}x{self._shape[0]} to {shape[1]}x{shape[0]}"
        elif self._prev_t is not None and t_s <= self._prev_t:
            reason = f"time went from {self._prev_t:.3f} s to {t_s:.3f} s"
        if reason is None:
            return False
        log.info("resetting the pipeline: %s", reason)
        self.reset()
        self._shape = shape
        self._roi_mask = self._make_roi_mask(shape)
        return True

    def _make_roi_mask(self, shape: tuple[int, int]) -> np.ndarray | None:
        roi = self.config.foreground.roi
        if roi == [0.0, 0.0, 1.0, 1.0]:
            return None
        x, y, w, h = roi_rect(shape, roi)
        m = np.zeros(shape, np.uint8)
        m[y : y + h, x : x + w] = 255
        return m

    def process(self, image: np.ndarray, t_s: float, frame: int | None = None) -> FrameResult:
        """Run every stage on one frame (BGR or grey, ``uint8``) taken at ``t_s`` seconds."""
        cfg = self.config
        timings: dict[str, float] = {}
        t_start = time.perf_counter()
        grey = to_grey(image)
        index = self._count if frame is None else frame
        self._count += 1
        reset = self._reset_for(grey, t_s)

        # 1. foreground mask
        t0 = time.perf_counter()
        mask = self.foreground.process(grey) if cfg.foreground.enabled else None
        t1 = time.perf_counter()
        timings["foreground"] = (t1 - t0) * 1e3

        # 2. track the previous frame's (clustered) features into this frame
        prev_pts = np.empty((0, 2), np.float32)
        pts = np.empty((0, 2), np.float32)
        ids = np.empty(0, np.int64)
        lost = Threat()
        if self._prev_grey is not None and self._prev_points.shape[0] > 0:
            ok, nxt = self.tracking.process(self._prev_grey, grey, self._prev_points)
            prev_pts, pts, ids = self._prev_points[ok], nxt[ok], self._prev_ids[ok]
            lost = lost_track_threat(self._prev_points, ok, grey.shape[1], cfg.decision)
        self.history.push(t_s, ids, pts)
        t2 = time.perf_counter()
        timings["tracking"] = (t2 - t1) * 1e3

        # 3. depth: near (fast) and far (slow) points
        dt = (t_s - self._prev_t) if self._prev_t is not None else 0.0
        if cfg.depth.enabled and dt > 0:
            near, speed = self.depth.process(prev_pts, pts, dt)
        else:
            near = np.zeros(pts.shape[0], bool)
        t3 = time.perf_counter()
        timings["depth"] = (t3 - t2) * 1e3

        # 4-5. features for the next frame, inside the mask, then Algorithm 2
        feat_mask = mask if mask is not None else self._roi_mask
        if cfg.tracking.persist and pts.shape[0] > 0:
            feats = self._replenish(grey, feat_mask, pts)
            feat_ids = np.concatenate([ids, self._new_ids(feats.shape[0] - pts.shape[0])])
        else:
            feats = self.features.process(grey, feat_mask)
            feat_ids = self._new_ids(feats.shape[0])
        t4 = time.perf_counter()
        timings["features"] = (t4 - t3) * 1e3
        clusters: tuple[Cluster, ...] = ()
        if cfg.clustering.enabled:
            kept, clusters = self.clustering.process(feats)
            next_points, next_ids = feats[kept], feat_ids[kept]
        else:
            next_points, next_ids = feats, feat_ids
        t5 = time.perf_counter()
        timings["clustering"] = (t5 - t4) * 1e3

        # 6. obstacles from the tracked points, and their expansion
        self.proximity.push(grey, t_s)
        obstacles = self._obstacles(pts, prev_pts, ids, near, grey.shape, dt, t_s)
        t6 = time.perf_counter()
        timings["proximity"] = (t6 - t5) * 1e3

        # 7. decision
        threat = sector_threat(obstacles, grey.shape[1], cfg.decision) if obstacles else Threat()
        threat = combine(threat, lost)
        control = self.controller.decide(threat, obstacles, grey.shape[1], t_s)
        t7 = time.perf_counter()
        timings["decision"] = (t7 - t6) * 1e3
        timings["total"] = (t7 - t_start) * 1e3

        self._prev_grey = grey
        self._prev_points = next_points
        self._prev_ids = next_ids
        self._prev_t = t_s
        return FrameResult(
            frame=index, t_s=t_s, mask=mask, points=pts, prev_points=prev_pts, near=near,
            features=feats, clusters=clusters, obstacles=tuple(obstacles), threat=threat,
            control=control, timings_ms=timings, reset=reset,
        )

    def _new_ids(self, n: int) -> np.ndarray:
        out = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        return out

    def _replenish(self, grey: np.ndarray, mask: np.ndarray | None, pts: np.ndarray) -> np.ndarray:
        """The tracked points plus new corners away from them, up to the corner budget."""
        budget = self.config.features.max_corners - pts.shape[0]
        if budget <= 0:
            return pts[: self.config.features.max_corners]
        free = (np.full(grey.shape[:2], 255, np.uint8) if mask is None else mask.copy())
        r = max(1, int(round(self.config.features.min_distance_px)))
        clear_discs(free, pts, r)
        new = self.features.process(grey, free, max_corners=budget)
        return np.concatenate([pts, new]) if new.shape[0] else pts

    def _obstacles(self, pts: np.ndarray, prev_pts: np.ndarray, ids: np.ndarray,
                   near: np.ndarray, shape: tuple[int, ...], dt: float,
                   t_s: float) -> list[Obstacle]:
        cfg = self.config
        d = cfg.decision
        pc = cfg.proximity
        groups = group_points(pts, shape, d.group_px, d.min_obstacle_points,
                              layers=near if d.group_by_depth and cfg.depth.enabled else None)
        groups = groups[: pc.max_obstacles]
        use_prox = pc.enabled and dt > 0
        base_frame = self.proximity.baseline() if use_prox and pc.method != "tracks" else None
        base_tracks = self.history.baseline(t_s) if use_prox and pc.method != "template" else None
        out: list[Obstacle] = []
        for idx in groups:
            p = pts[idx]
            box = bbox_of(p, d.group_px / 2.0, shape)
            n_near = int(near[idx].sum())
            near_fraction = n_near / len(idx)
            is_near = cfg.depth.enabled and near_fraction >= cfg.depth.near_fraction
            scale = score = float("nan")
            ttc = float("inf")
            approaching = False
            # entirely below the flight altitude: ground passing under, threat 0 whatever its
            # expansion, so it is not measured (a template match can cost milliseconds)
            ground = box[1] > d.ground_row * shape[0]
            done = ground
            if base_tracks is not None and not done:
                tb, ids_b, pts_b = base_tracks
                _, ig, ib = np.intersect1d(ids[idx], ids_b, assume_unique=True,
                                           return_indices=True)
                s_tr, n_pairs = constellation_scale(pts_b[ib], p[ig], pc.min_pair_px)
                if (pc.min_inliers > 0 and n_pairs >= pc.min_track_pairs and np.isfinite(s_tr)
                        and similarity_fit(pts_b[ib], p[ig], pc.inlier_tol_px)[1]
                        < pc.min_inliers):
                    s_tr, done = float("nan"), True  # not one object's motion: no estimate
                if n_pairs >= pc.min_track_pairs and np.isfinite(s_tr):
                    scale, done = s_tr, True
                    ttc = (t_s - tb) / (s_tr - 1.0) if s_tr > 1.0 + 1e-6 else float("inf")
                    approaching = scale >= pc.s_theta
            if not done and base_frame is not None:
                # expected displacement since the baseline frame, from this frame's flow
                flow = (p - prev_pts[idx]).mean(axis=0)
                steps = (t_s - base_frame[0]) / dt
                match = self.proximity.process(box, (float(flow[0] * steps), float(flow[1] * steps)))
                scale, score, ttc = match.scale, match.score, match.ttc_s
                approaching = bool(np.isfinite(scale) and scale >= pc.s_theta
                                   and score >= pc.min_score)
            if not approaching:
                ttc = float("inf")
            threat = obstacle_threat(n_near, near_fraction, is_near, approaching, ttc, d,
                                     use_flow=cfg.depth.enabled, use_expansion=pc.enabled)
            if ground:
                threat = 0.0
            c = p.mean(axis=0)
            out.append(Obstacle(
                bbox_px=box, centre_px=(float(c[0]), float(c[1])), n_points=len(idx),
                near_fraction=near_fraction, near=bool(is_near), scale=scale, score=score,
                approaching=approaching, ttc_s=ttc, threat=threat,
            ))
        return out
