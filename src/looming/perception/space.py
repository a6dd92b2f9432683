"""The free space ahead, column by column, from the expansion of image strips (``[space]``).

The obstacles of the proximity stage are groups of tracked corners. A plain wall, a clipped
hedge or a smooth pillar holds few corners, so it becomes an obstacle late or never, and where
no group stands the view reads as free (docs/simulator.md, the worlds). Yet everything the
camera approaches expands about the focus of expansion (FOE), whether or not it holds corners:
a point at depth ``Z`` images at ``foe + f X / Z``, and moving forward by ``v dt`` enlarges
every offset from the FOE by ``s = Z / (Z - v dt)``. A strip of the image whose content is a
wall's top edge against the sky, a hedge against the tree line or a pillar's sides grows by the
``s`` of that depth, and its time to contact is ``tau = dt / (s - 1)`` (the course stage's window
ahead, measured across the whole width).

This stage cuts the frame above the ground (rows 0 to ``bottom``) into ``columns`` vertical
strips, each of ``rows`` cells (a cell near the horizon holds a low hedge's top edge without
the tree line far behind it), and matches each cell against the frame ``baseline_s`` earlier, enlarged about the FOE (the
image centre) by each scale from 1 to :data:`SCALE_MAX` (normalised cross-correlation, thesis
Alg. 3, at half resolution), after taking out the camera's rotation: from the vehicle's
attitude when the frames carry it (the baseline frame turned by the attitude's change,
:meth:`~looming.types.Attitude.image_rotation`: a roll turns the image about its centre and a
pitch spreads a wide frame's rows, which a shift leaves in; the simulator's flights, a flight
controller's estimate), else from the image (a growth and a shift fitted to the slower half of
the points tracked over the baseline, or the phase correlation of the frame's upper part when
few are tracked). Each cell with enough
contrast that matches some scale (``min_score``) becomes one obstacle, ``kind = "column"``,
with its scale, score and time to contact (a cell not measured is left out: unknown, not free);
it is **on the course** when the depth it measured (``tau`` times the speed) puts its nearest
edge within ``decision.footprint_m`` of the line of flight, so a parked car or a facade
beside the way, expanding as fast as anything at its depth, is passed and carries no threat,
while the columns still tell the ``gaps`` controller how far the free space reaches in every
direction.

The columns are obstacles the decision reads after those of the course stage, so both
controllers see them; ``[space] enabled = false`` (the default) leaves the pipeline as it was.
The FOE and the speed are those of the velocity the decision sent over the baseline (its mean):
sliding sideways while cruising moves the FOE off the centre, to ``-f vy / vx``; moving sideways
or hovering, nothing expands about a point in view, and the stage measures nothing rather than
something wrong.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from looming.config import SpaceConfig
from looming.perception.base import FrameState, Stage
from looming.perception.decision import DecisionResult
from looming.perception.proximity import TrackHistory, refine, turned_as_now
from looming.perception.tracking import TrackingResult
from looming.types import Attitude, Obstacle, focal_px

if TYPE_CHECKING:
    from looming.config import Config

#: scales tried: 1.0 to SCALE_MAX in steps of SCALE_STEP. Over a 0.5 s baseline 1.05 is a time
#: to contact of 10 s, 1.25 of 2 s, 1.5 of 1 s.
SCALE_MAX = 1.5
SCALE_STEP = 0.05
#: the strips are matched at this fraction of the frame's resolution (speed).
RESOLUTION = 0.5
#: search margin around the expected place of a strip in the baseline frame, px at full size.
SEARCH_PX = 2
#: a strip whose grey levels vary less than this (standard deviation) is not measured.
MIN_CONTRAST = 3.0
#: tracks over the baseline needed to estimate the rotation's shift from them; with fewer, the
#: shift is the phase correlation of the top PHASE_ROWS of the frame (the far scene and the sky),
#: and nothing is measured when its response is below MIN_PHASE_RESPONSE.
MIN_SHIFT_TRACKS = 8
PHASE_ROWS = 0.4
MIN_PHASE_RESPONSE = 0.1
#: nothing is measured in the first START_S after a reset (the body pitches to accelerate while
#: nothing has been tracked long enough to tell the rotation).
START_S = 1.0
#: the baseline frame must lie within this fraction of ``baseline_s`` of it.
BASELINE_TOLERANCE = 0.2
#: a cell approaches only when its best score beats that of no growth (scale 1) by this: a smooth
#: gradient (the sky, a plain wall's shading) matches every scale alike and tells no depth.
MIN_PEAK = 0.05
#: no measurement while the forward speed commanded over the baseline is below this fraction of
#: the cruise speed, or the sideways speed exceeds the forward one (the FOE beyond 45 degrees).
MIN_FORWARD = 0.3
#: ... or while the velocity sent over the baseline and LAG_S before it (the vehicle follows a
#: command with a lag) varied by more than STEADY of the cruise speed: the image of a vehicle
#: changing its motion expands about no single point.
LAG_S = 0.3
STEADY = 0.15


@dataclass(frozen=True)
class SpaceResult:
    """The space stage's result.

    Attributes:
        columns: one ``kind = "column"`` obstacle per measured cell, strip by strip from the left.
    """

    columns: tuple[Obstacle, ...]


def cell_scores(bigs: list[np.ndarray], templs: list[np.ndarray],
                cells: list[tuple[int, int, int, int]], ok: list[bool], margin: int
                ) -> np.ndarray:
    """The best ``TM_CCOEFF_NORMED`` score of each cell's template (``now[y0:y1, x0:x1]``) in
    each of ``bigs`` (the baseline frame at each scale, all one size), within ``margin`` px of
    the cell's place: an array ``(cells, scales)``, ``-1`` for a cell not ``ok``. One match per
    cell: its search regions at every scale stacked, each scale's block read where the template
    lies wholly inside it (a call costs far more than the few positions it scores)."""
    h, w = bigs[0].shape[:2]
    k = len(bigs)
    scores = np.full((len(cells), k), -1.0)
    for c, (x0, x1, y0, y1) in enumerate(cells):
        if not ok[c]:
            continue
        ya, yb = max(0, y0 - margin), min(h, y1 + margin)
        xa, xb = max(0, x0 - margin), min(w, x1 + margin)
        block = yb - ya
        res = cv2.matchTemplate(np.concatenate([b[ya:yb, xa:xb] for b in bigs]), templs[c],
                                cv2.TM_CCOEFF_NORMED)
        full = np.full((k * block, res.shape[1]), -1.0, np.float32)
        full[:res.shape[0]] = res
        scores[c] = full.reshape(k, block, -1)[:, :block - (y1 - y0) + 1].max(axis=(1, 2))
    return scores


class Space(Stage[SpaceResult]):
    """The strips' expansion about the FOE and their place on or off the course (module doc)."""

    name = "space"
    section = "space"

    def __init__(self, cfg: SpaceConfig, cruise_mps: float = 1.0, footprint_m: float = 0.6,
                 hfov_deg: float = 90.0, expansion: bool = True) -> None:
        self.cfg = cfg
        self.cruise_mps = cruise_mps
        self.footprint_m = footprint_m
        self.hfov_deg = hfov_deg
        self.expansion = expansion
        self.scales = np.round(np.arange(1.0, SCALE_MAX + 1e-9, SCALE_STEP), 4)
        self._frames: deque[tuple[float, np.ndarray, Attitude | None]] = deque()
        self._sent: deque[tuple[float, float, float]] = deque()  # (t, vx, vy) commanded
        self.tracks = TrackHistory(cfg.baseline_s)
        self._hann: np.ndarray | None = None
        self._t0: float | None = None  # the first frame's time since the reset

    @classmethod
    def from_config(cls, config: Config) -> Space:
        d = config.decision
        return cls(config.space, d.cruise_mps, d.footprint_m, d.hfov_deg,
                   expansion=config.proximity.enabled)

    def reset(self) -> None:
        self._t0 = None
        self._frames.clear()
        self._sent.clear()
        self.tracks.reset()

    def off(self, frame: FrameState) -> SpaceResult:
        return SpaceResult(())

    def process(self, frame: FrameState) -> SpaceResult:
        grey, t = frame.grey, frame.t_s
        if self._t0 is None:
            self._t0 = t
        tracks = frame.get("tracking", TrackingResult)
        self.tracks.push(t, tracks.ids, tracks.points)
        small = cv2.resize(grey, None, fx=RESOLUTION, fy=RESOLUTION, interpolation=cv2.INTER_AREA)
        self._frames.append((t, small, frame.attitude))
        while len(self._frames) > 2 and self._frames[1][0] <= t - self.cfg.baseline_s - 1e-9:
            self._frames.popleft()
        # the motion since the baseline: the velocity the decision sent after each frame
        before = frame.previous.results.get("decision") if frame.previous is not None else None
        if isinstance(before, DecisionResult):
            v = before.control.velocity
            self._sent.append((frame.previous.t_s, v.vx_mps, v.vy_mps))  # type: ignore[union-attr]
        while (len(self._sent) > 1
               and self._sent[1][0] <= t - self.cfg.baseline_s - LAG_S - 1e-9):
            self._sent.popleft()
        columns = self._columns(grey.shape[:2], t, tracks) if self.expansion else ()
        return SpaceResult(columns)

    def _window(self, rows: int, cols: int) -> np.ndarray:
        if self._hann is None or self._hann.shape != (rows, cols):
            self._hann = cv2.createHanningWindow((cols, rows), cv2.CV_32F)
        return self._hann

    def _baseline(self, t: float) -> tuple[float, np.ndarray, Attitude | None] | None:
        older = list(self._frames)[:-1]
        if not older:
            return None
        target = t - self.cfg.baseline_s
        tb, img, att = min(older, key=lambda f: abs(f[0] - target))
        if abs(tb - target) > BASELINE_TOLERANCE * self.cfg.baseline_s:
            return None
        return tb, img, att

    def _shift(self, t_base: float, tracks: TrackingResult, foe: tuple[float, float]
               ) -> tuple[float, float] | None:
        """The rotation's image shift from the baseline to now, px: the translation of the
        least-squares fit ``p_now - foe = s (p_then - foe) + shift`` to the slower half of the
        points tracked over the baseline (the median displacement of them all, the course
        stage's rule, takes in the expansion of a near obstacle on one side of the FOE);
        ``None`` with fewer than MIN_SHIFT_TRACKS."""
        base = self.tracks.baseline(t_base + self.cfg.baseline_s)
        if base is None or tracks.ids.size == 0 or abs(base[0] - t_base) > 1e-6:
            return None
        _, ids_b, pts_b = base
        _, i_now, i_base = np.intersect1d(tracks.ids, ids_b, assume_unique=True,
                                          return_indices=True)
        if i_now.size < MIN_SHIFT_TRACKS:
            return None
        then = pts_b[i_base].astype(np.float64) - foe
        now = tracks.points[i_now].astype(np.float64) - foe
        # the far points move least (a near point's motion adds its fast expansion): fit
        # now = s then + shift to the slower half, by least squares
        mag = np.linalg.norm(now - then, axis=1)
        slow = mag <= np.median(mag)
        k = int(slow.sum())
        a = np.zeros((2 * k, 3))
        a[0::2, 0], a[1::2, 0] = then[slow, 0], then[slow, 1]
        a[0::2, 1], a[1::2, 2] = 1.0, 1.0
        sol = np.linalg.lstsq(a, now[slow].reshape(-1), rcond=None)[0]
        return float(sol[1]), float(sol[2])

    def _columns(self, shape: tuple[int, int], t: float, tracks: TrackingResult
                 ) -> tuple[Obstacle, ...]:
        base = self._baseline(t)
        if base is None or self._t0 is None or t - self._t0 < START_S:
            return ()
        tb, prev, att_then = base
        dt = t - tb
        # the direction of travel over the baseline: the FOE (straight ahead before any command)
        sent = np.asarray([c[1:] for c in self._sent]) if self._sent else np.asarray(
            [[self.cruise_mps, 0.0]])
        vx, vy = (float(v) for v in sent.mean(axis=0))
        cruise = max(self.cruise_mps, 0.1)
        if (vx < MIN_FORWARD * cruise or abs(vy) > vx
                or float(np.abs(sent - sent.mean(axis=0)).max()) > STEADY * cruise):
            return ()  # sideways, hovering or changing: the image expands about no point
        now, att_now = self._frames[-1][1], self._frames[-1][2]
        h, w = shape
        r = RESOLUTION
        focal = focal_px(w, self.hfov_deg)
        foe_x = w / 2.0 - focal * vy / vx  # body y to the left, image x to the right
        sh, sw = now.shape[:2]
        rows = max(8, int(round(self.cfg.bottom * sh)))
        n = self.cfg.columns
        edges = np.linspace(0, sw, n + 1).round().astype(int)
        fx, fy = foe_x * r, sh / 2.0  # the FOE at half resolution
        shift: tuple[float, float] | None
        if self.cfg.rotation == "auto" and att_then is not None and att_now is not None:
            prev = turned_as_now(prev, att_then, att_now, focal * r)  # at half resolution
            shift = (0.0, 0.0)
        else:
            shift = self._shift(tb, tracks, (foe_x, h / 2.0))
        if shift is not None:
            sx, sy = shift[0] * r, shift[1] * r
        else:  # too few tracks: the shift of the upper part of the frame (mostly far)
            top = max(16, int(PHASE_ROWS * sh))
            (sx, sy), response = cv2.phaseCorrelate(prev[:top].astype(np.float32),
                                                    now[:top].astype(np.float32),
                                                    self._window(top, sw))
            if response < MIN_PHASE_RESPONSE:
                return ()
        m = int(math.ceil(SEARCH_PX * r))
        ys = np.linspace(0, rows, self.cfg.rows + 1).round().astype(int)
        cells = [(edges[i], edges[i + 1], ys[j], ys[j + 1]) for i in range(n)
                 for j in range(self.cfg.rows)]
        templs = [now[y0:y1, x0:x1] for x0, x1, y0, y1 in cells]
        ok = [float(cv2.meanStdDev(tp)[1][0, 0]) >= MIN_CONTRAST for tp in templs]
        if not any(ok):
            return ()
        # the baseline frame enlarged by each scale s about the FOE, rotation taken out:
        # now(x) ~ prev(foe + (x - foe) / s - shift); only the strips' rows (and the search
        # margin below them) are made
        out_h = min(sh, rows + m)
        bigs = [cv2.warpAffine(prev, np.array([[1.0 / s, 0.0, fx - fx / s - sx],
                                               [0.0, 1.0 / s, fy - fy / s - sy]], np.float32),
                               (sw, out_h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_REPLICATE) for s in self.scales]
        scores = cell_scores(bigs, templs, cells, ok, m)
        speed = math.hypot(vx, vy)
        out = []
        for c, (x0, x1, y0, y1) in enumerate(cells):
            tried = scores[c][scores[c] > -1.0]
            if (not ok[c] or tried.size < 2 or tried.max() < self.cfg.min_score
                    or tried.max() - tried.min() < 2 * MIN_PEAK):
                continue  # not measured (too plain, no scale matched, or all alike): unknown
            best = int(np.argmax(scores[c]))
            scale = refine(self.scales, scores[c], best)
            score = float(scores[c, best])
            approaching = bool(scale > 1.0 + 1e-3 and score - scores[c, 0] >= MIN_PEAK)
            ttc = dt / (scale - 1.0) if approaching else math.inf
            a0, a1 = x0 / r, x1 / r
            # the cell's edge nearest the line of flight, and the depth it measured
            near_px = 0.0 if a0 <= foe_x <= a1 else min(abs(a0 - foe_x), abs(a1 - foe_x))
            depth = ttc * speed
            on_course = bool(near_px == 0.0 or depth * near_px / focal < self.footprint_m)
            box = (int(a0), int(y0 / r), int(round(a1 - a0)), int(round((y1 - y0) / r)))
            out.append(Obstacle(bbox_px=box, centre_px=((a0 + a1) / 2.0, (y0 + y1) / 2.0 / r),
                                n_points=0, scale=scale, score=score, approaching=approaching,
                                ttc_s=ttc, on_course=on_course, kind="column"))
        return tuple(out)
