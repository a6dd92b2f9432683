"""Foreground evaluation on a CDnet 2014 folder (thesis Table 5.1, CDnet's metrics).

Layout (``DIR``): ``input/in%06d.jpg``, ``groundtruth/gt%06d.png``, ``ROI.bmp`` and
``temporalROI.txt`` (first and last scored frame, 1-based). Ground-truth labels: 0 static,
50 shadow, 85 outside the ROI, 170 unknown, 255 moving.

Scoring follows CDnet's rules: only frames in the temporal ROI are scored, only pixels inside
``ROI.bmp`` whose label is neither 85 nor 170; shadow (50) counts as background. The background
model runs on every frame from the first (CDnet's frames before the temporal ROI are for warming
it up). Each variant is the library's :class:`~looming.perception.foreground.Foreground`:

* ``mog+filter``: MOG with the contour filter (the thesis's Algorithm 1),
* ``mog``: the same model's unfiltered mask (``Foreground.raw``, the thesis's "MOG" row),
* ``mog2+filter`` and ``mog2``: Zivkovic's MOG2 with and without the filter.

Metrics: the thesis's pixel error (Table 5.1: percent of scored pixels wrong, averaged over
frames) and CDnet's recall, precision, F-measure, specificity and PWC from the counts summed over
all scored frames (CDnet's per-video convention).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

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
from looming.eval.metrics import Confusion, binary_scores, confusion
from looming.outputs import whole_step
from looming.perception.foreground import Foreground

log = logging.getLogger(__name__)

LAYOUT = "CDnet 2014"
#: thesis Table 5.1, pixel error in percent averaged over 50 frames.
THESIS_PIXEL_ERROR = {"mog+filter": 18.59, "mog": 23.995}


@dataclass(frozen=True)
class CdnetVideo:
    """A checked CDnet folder: frame numbers ``first..last`` exist, ``first_scored..last``
    are scored. ``roi``: ``(H, W) bool``, True where pixels are scored."""

    folder: Path
    first: int
    last: int
    first_scored: int
    roi: np.ndarray

    def input_path(self, n: int) -> Path:
        return self.folder / "input" / f"in{n:06d}.jpg"

    def gt_path(self, n: int) -> Path:
        return self.folder / "groundtruth" / f"gt{n:06d}.png"


def open_cdnet(path: str | Path, limit: int | None = None) -> CdnetVideo:
    """Check a CDnet folder; raise :class:`DatasetError` naming the first missing file."""
    folder = require_dir(path, f"{LAYOUT} video")
    troi = require_file(folder, "temporalROI.txt", LAYOUT)
    roi_path = require_file(folder, "ROI.bmp", LAYOUT)
    require_dir(folder / "input", f"{LAYOUT} input")
    require_dir(folder / "groundtruth", f"{LAYOUT} groundtruth")
    try:
        first_scored, last = (int(v) for v in troi.read_text().split()[:2])
    except ValueError:
        raise DatasetError(f"{troi} must hold two frame numbers (first and last scored)") from None
    if not 1 <= first_scored <= last:
        raise DatasetError(f"{troi} gives an empty temporal ROI {first_scored}..{last}")
    if limit is not None:
        last = min(last, first_scored + limit - 1)
    for n in (1, first_scored, last):
        require_file(folder, f"input/in{n:06d}.jpg", LAYOUT)
    for n in (first_scored, last):
        require_file(folder, f"groundtruth/gt{n:06d}.png", LAYOUT)
    roi = read_grey(roi_path) > 0
    return CdnetVideo(folder, 1, last, first_scored, roi)


def score_mask(mask: np.ndarray, gt: np.ndarray, roi: np.ndarray) -> Confusion:
    """CDnet counts of ``mask`` (non-zero = moving) against the label image ``gt``.

    Pixels outside ``roi`` or labelled 85 (outside ROI) or 170 (unknown) are not counted; 255 is
    moving, everything else (0 static, 50 shadow) background.
    """
    valid = roi & (gt != 85) & (gt != 170)
    return confusion((mask > 0)[valid], (gt == 255)[valid])


@dataclass
class VariantScore:
    """Running scores of one variant."""

    counts: Confusion = field(default_factory=Confusion)
    errors_pct: list[float] = field(default_factory=list)

    def add(self, c: Confusion) -> None:
        self.counts = self.counts + c
        if c.total:
            self.errors_pct.append(100.0 * (c.fp + c.fn) / c.total)

    def summary(self) -> dict[str, float]:
        s = binary_scores(self.counts)
        err = np.asarray(self.errors_pct)
        return {
            "pixel_error_pct": float(err.mean()) if err.size else float("nan"),
            "recall": s["recall"], "precision": s["precision"], "f_measure": s["f1"],
            "specificity": s["specificity"], "pwc": s["pwc"], "frames": len(self.errors_pct),
            "tp": s["tp"], "fp": s["fp"], "tn": s["tn"], "fn": s["fn"],
        }


VARIANTS = ("mog+filter", "mog", "mog2+filter", "mog2")


def evaluate_foreground(path: str | Path, config: Config | None = None,
                        limit: int | None = None, progress: bool = False) -> Report:
    """Run the foreground variants through a CDnet video and score them (see module doc).

    Args:
        path: the CDnet video folder.
        config: parameters (``foreground.*``; the method is set per variant).
        limit: score at most this many frames of the temporal ROI (quick runs).
        progress: show a tqdm bar on stderr.
    """
    from tqdm import tqdm

    video = open_cdnet(path, limit)
    cfg = (config or Config()).copy()
    stages: dict[str, Foreground] = {}
    for method in ("mog", "mog2"):
        fg_cfg = cfg.copy().foreground
        fg_cfg.method = method
        stages[method] = Foreground(fg_cfg)
    scores = {v: VariantScore() for v in VARIANTS}
    curves: dict[str, list[float]] = {v: [] for v in VARIANTS}
    frames = range(video.first, video.last + 1)
    scored = 0
    try:
        for n in tqdm(frames, desc="foreground", unit="frame", disable=not progress):
            with whole_step():  # the four variants score a frame together, or none does
                scored += _frame(video, n, stages, scores, curves)
    except KeyboardInterrupt as exc:  # a stop signal: the report of the frames scored
        raise stopped(exc, lambda: _report(video, cfg, scores, curves), "foreground",
                      "Foreground", scored, video.last - video.first_scored + 1,
                      "frames") from None
    return _report(video, cfg, scores, curves)


def _frame(video: CdnetVideo, n: int, stages: dict[str, Foreground],
           scores: dict[str, VariantScore], curves: dict[str, list[float]]) -> bool:
    """Run frame ``n`` through the stages and score it when it is in the temporal ROI (True)."""
    grey = read_grey(video.input_path(n))
    if grey.shape != video.roi.shape:
        raise DatasetError(
            f"{video.input_path(n)} is {grey.shape[1]}x{grey.shape[0]} but ROI.bmp is "
            f"{video.roi.shape[1]}x{video.roi.shape[0]}"
        )
    masks: dict[str, np.ndarray] = {}
    for method, stage in stages.items():
        masks[f"{method}+filter"] = stage.apply(grey, filter_contours_=True)
        masks[method] = stage.raw if stage.raw is not None else masks[f"{method}+filter"]
    if n < video.first_scored:
        return False
    gt_path = video.gt_path(n)
    if not gt_path.is_file():
        raise DatasetError(f"{gt_path} is missing: a {LAYOUT} folder needs a mask per "
                           f"scored frame")
    gt = read_grey(gt_path)
    if gt.shape != video.roi.shape:
        raise DatasetError(
            f"the ground-truth mask {gt_path} is {gt.shape[1]}x{gt.shape[0]} but the frames "
            f"and ROI.bmp are {video.roi.shape[1]}x{video.roi.shape[0]}"
        )
    for v in VARIANTS:
        c = score_mask(masks[v], gt, video.roi)
        scores[v].add(c)
        if c.total:
            curves[v].append(100.0 * (c.fp + c.fn) / c.total)
    return True


def _report(video: CdnetVideo, cfg: Config, scores: dict[str, VariantScore],
            curves: dict[str, list[float]]) -> Report:
    rep = Report("foreground", "Foreground: MOG with and without the contour filter, and MOG2")
    summaries = {v: scores[v].summary() for v in VARIANTS}
    rep.data.update({
        "dataset": str(video.folder),
        "scored_frames": [video.first_scored, video.last],
        "config": {"learning_rate": cfg.foreground.learning_rate,
                   "history": cfg.foreground.history, "mixtures": cfg.foreground.mixtures,
                   "min_contour_area": cfg.foreground.min_contour_area,
                   "roi": cfg.foreground.roi},
        "variants": summaries,
        "thesis_pixel_error_pct": THESIS_PIXEL_ERROR,
    })
    best = summaries["mog+filter"]
    rep.overall.update({
        "pixel_error_pct": best["pixel_error_pct"], "f_measure": best["f_measure"],
        "recall": best["recall"], "precision": best["precision"], "pwc": best["pwc"],
        "pixel_error_pct_unfiltered": summaries["mog"]["pixel_error_pct"],
        "f_measure_unfiltered": summaries["mog"]["f_measure"],
    })
    rows = [[v, summaries[v]["pixel_error_pct"], THESIS_PIXEL_ERROR.get(v),
             summaries[v]["recall"], summaries[v]["precision"], summaries[v]["f_measure"],
             summaries[v]["pwc"], summaries[v]["frames"]] for v in VARIANTS]
    rep.section(
        f"Scores over frames {video.first_scored}-{video.last} of {video.folder.name}",
        table(["variant", "pixel error %", "thesis %", "recall", "precision", "F-measure",
               "PWC %", "frames"], rows),
    )
    rep.section(
        "How it is scored",
        "CDnet rules: pixels inside ROI.bmp, labels 85 and 170 ignored, 50 (shadow) counted as "
        "background; the model runs from frame 1. Pixel error = percent of scored pixels wrong "
        "per frame, averaged over frames (thesis Table 5.1, 50 frames of its own footage); "
        "recall, precision, F-measure and PWC from counts summed over all scored frames (CDnet).",
    )
    fig, ax = new_figure(7, 3.5)
    first = video.first_scored
    for v in VARIANTS:
        ax.plot(np.arange(first, first + len(curves[v])), curves[v], label=v, lw=0.8)
    ax.set_xlabel("frame")
    ax.set_ylabel("pixels wrong (%)")
    ax.set_title(f"Foreground error per frame, {video.folder.name}")
    ax.legend()
    rep.plot("foreground_error.png", fig)
    return rep
