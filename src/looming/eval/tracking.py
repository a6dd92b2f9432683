"""Feature tracking evaluation on a Middlebury optical-flow folder (thesis Tables 4.1, 5.2, 5.3).

Layout (``DIR``): ``frame10.png``, ``frame11.png`` and ``flow10.flo`` (the true flow from frame 10
to frame 11); earlier frames ``frame07.png`` .. ``frame09.png`` are used when present.

The pipeline's own stages run on frame 10: :class:`Foreground` (when on) gives the mask,
:class:`Features` finds Shi-Tomasi corners inside it, :class:`Clustering` (when on) keeps the
chained ones, and :class:`Tracking` follows them into frame 11. A tracked point is *correct* when
its displacement is within ``tolerance_px`` (1 px) of the true flow at its position (bilinear),
*incorrect* otherwise; points the tracker drops are *lost*; points where the true flow is unknown
are not scored.

The foreground on a two-frame pair: a background model that has seen only frame 10 calls
everything background. Here it is warmed on the earlier frames of the same sequence (07, 08, 09,
learning rate as configured) and then applied to frame 10, so the mask holds what moved in the
last frames, which is what the pipeline sees mid-flight. Without earlier frames the foreground rows
are left out and the report says so.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from looming.config import Config
from looming.eval.common import (
    DatasetError,
    Report,
    new_figure,
    read_grey,
    require_dir,
    require_file,
    stopped,
    table,
)
from looming.perception.clustering import Clustering
from looming.perception.features import Features
from looming.perception.foreground import Foreground
from looming.perception.tracking import Tracking

log = logging.getLogger(__name__)

LAYOUT = "Middlebury flow"
FLO_TAG = 202021.25
#: Middlebury marks unknown flow with values above this.
UNKNOWN_FLOW = 1e9
#: thesis Table 4.1 (features tracked of 62879 detected in 149 frames, per pyramid level).
THESIS_TABLE_4_1 = {0: 27727, 1: 41894, 2: 50475, 3: 50776}
#: thesis Tables 5.2-5.3 (points, correct, incorrect; averages over 50 frames).
THESIS_TABLE_5_2 = {
    "fg+clust": (982, 952, 30),
    "clust": (1624, 1098, 526),
    "fg": (1264, 1155, 145),
}


def read_flo(path: str | Path) -> np.ndarray:
    """A Middlebury ``.flo`` file as ``(H, W, 2) float32`` flow ``(u, v)`` in px.

    Format: float32 tag 202021.25, int32 width, int32 height, then ``H*W*2`` float32, row-major,
    u and v interleaved, little-endian.
    """
    p = Path(path)
    raw = p.read_bytes()
    if len(raw) < 12:
        raise DatasetError(f"{p} is too short to be a .flo file")
    tag = np.frombuffer(raw, "<f4", 1, 0)[0]
    if tag != np.float32(FLO_TAG):
        raise DatasetError(f"{p} is not a .flo file (tag {tag!r}, expected {FLO_TAG})")
    w, h = (int(v) for v in np.frombuffer(raw, "<i4", 2, 4))
    if w <= 0 or h <= 0 or len(raw) != 12 + 8 * w * h:
        raise DatasetError(f"{p}: size {w}x{h} does not match its {len(raw)} bytes")
    return np.frombuffer(raw, "<f4", 2 * w * h, 12).reshape(h, w, 2).copy()


def write_flo(path: str | Path, flow: np.ndarray) -> None:
    """Write ``(H, W, 2)`` flow as a Middlebury ``.flo`` file."""
    h, w = flow.shape[:2]
    with open(path, "wb") as f:
        f.write(np.array([FLO_TAG], "<f4").tobytes())
        f.write(np.array([w, h], "<i4").tobytes())
        f.write(np.ascontiguousarray(flow, "<f4").tobytes())


def sample_flow(flow: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The true flow ``(N, 2)`` at ``points`` ``(N, 2)`` px (bilinear), and ``(N,) bool`` known.

    A point is unknown when any of the four neighbours has unknown flow or it is off the image.
    """
    h, w = flow.shape[:2]
    x, y = points[:, 0].astype(np.float64), points[:, 1].astype(np.float64)
    inside = (x >= 0) & (y >= 0) & (x <= w - 1) & (y <= h - 1)
    x0 = np.clip(np.floor(x).astype(np.int64), 0, w - 2)
    y0 = np.clip(np.floor(y).astype(np.int64), 0, h - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    f00, f01 = flow[y0, x0], flow[y0, x0 + 1]
    f10, f11 = flow[y0 + 1, x0], flow[y0 + 1, x0 + 1]
    known = inside.copy()
    for f in (f00, f01, f10, f11):
        known &= np.all(np.abs(f) < UNKNOWN_FLOW, axis=1) & np.all(np.isfinite(f), axis=1)
    out = (f00 * (1 - fx) * (1 - fy) + f01 * fx * (1 - fy) + f10 * (1 - fx) * fy + f11 * fx * fy)
    out[~known] = np.nan
    return out.astype(np.float32), known


@dataclass(frozen=True)
class FlowPair:
    """A checked Middlebury folder: frames 10 and 11, the true flow, and earlier frames."""

    folder: Path
    frame10: np.ndarray
    frame11: np.ndarray
    flow: np.ndarray
    warmup: tuple[np.ndarray, ...]


def open_middlebury(path: str | Path) -> FlowPair:
    """Check and read a Middlebury folder; :class:`DatasetError` names the missing file."""
    folder = require_dir(path, f"{LAYOUT} sequence")
    f10 = read_grey(require_file(folder, "frame10.png", LAYOUT))
    f11 = read_grey(require_file(folder, "frame11.png", LAYOUT))
    flow = read_flo(require_file(folder, "flow10.flo", LAYOUT))
    if f10.shape != f11.shape or flow.shape[:2] != f10.shape:
        raise DatasetError(
            f"{folder}: frame10 {f10.shape[::-1]}, frame11 {f11.shape[::-1]} and flow10.flo "
            f"{flow.shape[1::-1]} must have the same size"
        )
    warm = []
    for n in (7, 8, 9):
        p = folder / f"frame{n:02d}.png"
        if p.is_file():
            img = read_grey(p)
            if img.shape == f10.shape:
                warm.append(img)
    return FlowPair(folder, f10, f11, flow, tuple(warm))


@dataclass(frozen=True)
class TrackScore:
    """One setting's result (counts of points, errors in px)."""

    detected: int
    tracked: int
    scored: int
    correct: int
    incorrect: int
    lost: int
    median_epe_px: float
    mean_epe_px: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def foreground_mask(pair: FlowPair, cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """The foreground stage's mask of frame 10 after warming on the earlier frames, and the
    unfiltered model output (``(H, W) uint8`` each)."""
    fg = Foreground(cfg.foreground)
    for img in pair.warmup:
        fg.apply(img)
    mask = fg.apply(pair.frame10)
    return mask, (fg.raw if fg.raw is not None else np.zeros_like(mask))


def track_points(pair: FlowPair, cfg: Config, use_foreground: bool, use_clustering: bool,
                 tolerance_px: float) -> tuple[TrackScore, np.ndarray, np.ndarray, np.ndarray]:
    """Detect (and cluster) on frame 10, track into frame 11, score against the true flow.

    Returns the score, the detected points ``(N, 2)``, their tracked positions ``(N, 2)`` and
    ``(N,) int8`` status: 1 correct, -1 incorrect, 0 lost, 2 tracked but unscored.
    """
    mask = foreground_mask(pair, cfg)[0] if use_foreground else None
    pts = Features(cfg.features).detect(pair.frame10, mask)
    if use_clustering and pts.shape[0]:
        kept, _ = Clustering(cfg.clustering).cluster(pts)
        pts = pts[np.sort(kept)]
    ok, nxt = Tracking(cfg.tracking).track(pair.frame10, pair.frame11, pts)
    truth, known = sample_flow(pair.flow, pts) if pts.shape[0] else (np.empty((0, 2)), np.zeros(0, bool))
    epe = np.hypot(*((nxt - pts) - truth).T) if pts.shape[0] else np.empty(0)
    scored = ok & known
    correct = scored & (epe <= tolerance_px)
    status = np.zeros(pts.shape[0], np.int8)
    status[ok & ~known] = 2
    status[scored] = -1
    status[correct] = 1
    e = epe[scored]
    score = TrackScore(
        detected=int(pts.shape[0]), tracked=int(ok.sum()), scored=int(scored.sum()),
        correct=int(correct.sum()), incorrect=int((scored & ~correct).sum()),
        lost=int((~ok).sum()),
        median_epe_px=float(np.median(e)) if e.size else float("nan"),
        mean_epe_px=float(e.mean()) if e.size else float("nan"),
    )
    return score, pts, nxt, status


SETTINGS = {
    # name: (foreground, clustering, thesis label)
    "fg+clust": (True, True, "BS-MOG + LK-clust (proposed)"),
    "clust": (False, True, "LK-clust (no foreground)"),
    "fg": (True, False, "BS-MOG + LK (no clustering)"),
    "none": (False, False, "LK (neither)"),
}


def evaluate_tracking(path: str | Path, config: Config | None = None, tolerance_px: float = 1.0,
                      levels: tuple[int, ...] = (0, 1, 2, 3, 4), progress: bool = False) -> Report:
    """The ablation table (Tables 5.2-5.3) and the pyramid sweep (Table 4.1) on one pair.

    The sweep uses the ``clust`` setting (no foreground), which has the most points, so the
    levels differ on enough of them; the ablation uses the configured pyramid level.
    """
    from tqdm import tqdm

    pair = open_middlebury(path)
    cfg = (config or Config()).copy()
    settings = {k: v for k, v in SETTINGS.items() if pair.warmup or not v[0]}
    jobs = [("setting", name) for name in settings] + [("level", lv) for lv in levels]
    results: dict[str, TrackScore] = {}
    sweep: dict[int, TrackScore] = {}
    overlay = None
    try:
        for kind, key in tqdm(jobs, desc="tracking", unit="run", disable=not progress):
            if kind == "setting":
                fg, cl, _ = settings[key]  # type: ignore[index]
                score, pts, nxt, status = track_points(pair, cfg, fg, cl, tolerance_px)
                results[str(key)] = score
                if key == "fg+clust" or (overlay is None and key == "clust"):
                    overlay = (str(key), pts, nxt, status)
            else:
                c = cfg.copy()
                c.tracking.max_level = int(key)
                sweep[int(key)] = track_points(pair, c, False, True, tolerance_px)[0]
    except KeyboardInterrupt as exc:  # a stop signal: the report of the runs done
        def partial() -> Report | None:  # the headline needs the clust (or fg+clust) run
            if "clust" not in results and "fg+clust" not in results:
                return None
            return _report(pair, cfg, tolerance_px, settings, results, sweep, overlay)

        raise stopped(exc, partial, "tracking", f"Tracking on {pair.folder.name}",
                      len(results) + len(sweep), len(jobs), "runs") from None
    rep = _report(pair, cfg, tolerance_px, settings, results, sweep, overlay)
    if pair.warmup:
        mask, raw = foreground_mask(pair, cfg)
        cover = {"mask": float((mask > 0).mean()), "raw": float((raw > 0).mean())}
        rep.data["foreground_cover_fraction"] = cover
        rep.section("Foreground on frame 10", (
            f"The mask covers {100 * cover['mask']:.2f}% of frame 10 after the contour filter "
            f"(foreground.min_contour_area = {cfg.foreground.min_contour_area:g} of the area); "
            f"the raw {cfg.foreground.method.upper()} output covers {100 * cover['raw']:.2f}%."))
    return rep


def _report(pair: FlowPair, cfg: Config, tol: float, settings: dict, results: dict[str, TrackScore],
            sweep: dict[int, TrackScore], overlay) -> Report:  # type: ignore[no-untyped-def]
    rep = Report("tracking", f"Tracking on {pair.folder.name} (frame 10 -> 11)")
    rep.data.update({
        "dataset": str(pair.folder), "tolerance_px": tol,
        "warmup_frames": len(pair.warmup), "max_level": cfg.tracking.max_level,
        "settings": {k: v.as_dict() for k, v in results.items()},
        "pyramid_sweep": {str(k): v.as_dict() for k, v in sweep.items()},
        "thesis_table_5_2_5_3": {k: dict(zip(("points", "correct", "incorrect"), v, strict=True))
                                 for k, v in THESIS_TABLE_5_2.items()},
        "thesis_table_4_1_tracked_of_62879": THESIS_TABLE_4_1,
    })
    main = results.get("fg+clust") or results["clust"]
    rep.overall.update({
        "setting": "fg+clust" if "fg+clust" in results else "clust",
        "points": main.detected, "tracked": main.tracked, "correct": main.correct,
        "incorrect": main.incorrect,
        "correct_fraction": main.correct / main.scored if main.scored else float("nan"),
        "median_epe_px": main.median_epe_px,
    })

    def frac(s: TrackScore) -> float:
        return s.correct / s.scored if s.scored else float("nan")

    rows = []
    for k, s in results.items():
        th = THESIS_TABLE_5_2.get(k)
        rows.append([settings[k][2], s.detected, s.tracked, s.correct, s.incorrect, s.lost,
                     frac(s), s.median_epe_px,
                     f"{th[0]}/{th[1]}/{th[2]} ({th[1] / th[0]:.3f})" if th else "-"])
    rep.section(
        f"Foreground and clustering (Tables 5.2-5.3), pyramid level {cfg.tracking.max_level}, "
        f"correct within {tol:g} px",
        table(["setting", "points", "tracked", "correct", "incorrect", "lost", "correct/scored",
               "median EPE px", "thesis points/correct/incorrect"], rows),
    )
    rows = [[lv, s.detected, s.tracked, s.correct, s.incorrect, frac(s), s.median_epe_px,
             THESIS_TABLE_4_1.get(lv)] for lv, s in sweep.items()]
    rep.section(
        "Pyramid levels (Table 4.1), no foreground, clustering on",
        table(["max level", "points", "tracked", "correct", "incorrect", "correct/scored",
               "median EPE px", "thesis tracked of 62879"], rows),
    )
    note = (f"Foreground warmed on {len(pair.warmup)} earlier frames of the sequence, then applied "
            "to frame 10." if pair.warmup else
            "No earlier frames (frame07-09.png): the foreground rows are left out, since a "
            "background model that has seen one frame has no foreground.")
    rep.section("Notes", note + " Thesis figures are averages over 50 frames of its own footage, "
                "not this pair; compare the fractions, not the counts.")
    fig, ax = new_figure(6, 3.5)
    lv = list(sweep)
    ax.plot(lv, [sweep[k].tracked for k in lv], "o-", label="tracked")
    ax.plot(lv, [sweep[k].correct for k in lv], "s-", label=f"correct (<= {tol:g} px)")
    ax.set_xlabel("LK pyramid max level")
    ax.set_ylabel("points")
    ax.set_xticks(lv)
    ax.legend()
    ax.set_title(f"Pyramid levels, {pair.folder.name}")
    rep.plot("tracking_levels.png", fig)
    if overlay is not None:
        name, pts, nxt, status = overlay
        img = cv2.cvtColor(pair.frame10, cv2.COLOR_GRAY2RGB)
        fig, ax = new_figure(7, 7 * img.shape[0] / img.shape[1])
        ax.imshow(img)
        colours = {1: "lime", -1: "red", 0: "grey", 2: "yellow"}
        for st, col in colours.items():
            sel = status == st
            if sel.any():
                ax.quiver(pts[sel, 0], pts[sel, 1], (nxt - pts)[sel, 0], (nxt - pts)[sel, 1],
                          color=col, angles="xy", scale_units="xy", scale=0.2, width=0.003)
        ax.set_axis_off()
        ax.set_title(f"{name}: green correct, red incorrect, grey lost (flow x5)")
        rep.plot("tracking_points.png", fig)
    return rep
