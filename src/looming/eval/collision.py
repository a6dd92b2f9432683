"""Collision evaluation on DroNet / PULP-DroNet labelled sequences.

Layout (``DIR``): one folder per sequence (or ``DIR`` itself is one sequence) holding
``frame_N.pgm`` (sorted by the number N, not alphabetically) and ``labels.txt``, one 0/1 label a
line for each frame in that order (1: the vehicle must not continue, DroNet's convention). A gap
in the frame numbers is a cut: the pipeline is reset there. Frame times are ``N / fps``.

Per frame the evaluation takes:

* the **score**: the contact-clock risk (:class:`~looming.control.clock.ContactClock`): the
  predicted contact time of the approaching obstacles ahead, remembered and running on through
  frames without a measurement; DroNet's label says whether the way ahead is blocked *now*, a
  distance, and the clock turns the pipeline's time-to-contact evidence into "how near is the
  contact". The centre-sector threat (``Threat.centre``, the value the controller compares with
  ``decision.on_threshold``) and the largest sector threat are scored too (``auc_centre_threat``,
  ``auc_max_sector``);
* the **decision**: an alarm when the command is not ``forward`` (avoid left/right or stop).

Reported per sequence and pooled over all frames: ROC AUC of the scores (ties count one half),
precision, recall, F1 and accuracy of the decision, the F1 and accuracy an alarm on every frame
would score (the baseline the decision must beat), and the warning lead in frames: the first
label-1 frame minus the onset of the alarm that is on at that frame (or, if none is, minus the
first onset after it, giving a negative lead); ``None`` when no alarm comes.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from looming.config import Config, Mode
from looming.control.clock import ContactClock
from looming.eval.common import (
    DatasetError,
    Report,
    new_figure,
    numbered,
    read_grey,
    require_dir,
    require_file,
    table,
)
from looming.eval.metrics import binary_scores, confusion, roc_auc, roc_curve
from looming.perception.pipeline import Pipeline
from looming.types import Command

log = logging.getLogger(__name__)

LAYOUT = "DroNet collision"
#: DroNet (Loquercio et al. 2018) on its collision test set.
DRONET = {"accuracy": 0.954, "f1": 0.901}


@dataclass(frozen=True)
class Sequence:
    """One labelled sequence: frame numbers ``(N,)``, paths and labels ``(N,) bool``."""

    name: str
    folder: Path
    numbers: np.ndarray
    paths: tuple[Path, ...]
    labels: np.ndarray


def read_sequence(folder: Path) -> Sequence:
    """Check one sequence folder; :class:`DatasetError` names what is missing or inconsistent."""
    lab_path = require_file(folder, "labels.txt", LAYOUT)
    frames = numbered(folder, "frame_*.pgm")
    if not frames:
        raise DatasetError(f"{folder} has no frame_N.pgm images: a {LAYOUT} sequence needs them")
    tokens = lab_path.read_text().split()
    if any(t not in ("0", "1") for t in tokens):
        bad = next(t for t in tokens if t not in ("0", "1"))
        raise DatasetError(f"{lab_path} must hold one 0 or 1 a line, found '{bad}'")
    if len(tokens) != len(frames):
        raise DatasetError(
            f"{lab_path} has {len(tokens)} labels but {folder} has {len(frames)} frame_N.pgm images"
        )
    numbers = np.array([n for n, _ in frames], np.int64)
    return Sequence(folder.name, folder, numbers, tuple(p for _, p in frames),
                    np.array([t == "1" for t in tokens], bool))


def open_collision(path: str | Path) -> list[Sequence]:
    """The sequences under ``path`` (sub-folders with ``labels.txt``, or ``path`` itself)."""
    root = require_dir(path, f"{LAYOUT} dataset")
    if (root / "labels.txt").is_file():
        return [read_sequence(root)]
    subs = sorted((p for p in root.iterdir() if p.is_dir() and any(p.glob("frame_*.pgm"))),
                  key=lambda p: p.name)
    if not subs:
        raise DatasetError(
            f"{root} has no sequence folders: a {LAYOUT} dataset needs folders of frame_N.pgm "
            "with a labels.txt"
        )
    return [read_sequence(p) for p in subs]


@dataclass
class SequenceRun:
    """The pipeline's per-frame output on one sequence, ``(N,)`` arrays."""

    seq: Sequence
    score: np.ndarray
    centre_threat: np.ndarray
    max_threat: np.ndarray
    alarm: np.ndarray
    commands: list[str]
    resets: list[int]


def run_sequence(seq: Sequence, config: Config, mode: Mode | str, fps: float,
                 bar: Any = None) -> SequenceRun:
    """Run the pipeline through ``seq`` (reset at every gap in the frame numbers)."""
    pipe = Pipeline(config, mode)
    clock = ContactClock(pipe.config)
    n = len(seq.paths)
    score = np.zeros(n)
    centre = np.zeros(n)
    max_threat = np.zeros(n)
    alarm = np.zeros(n, bool)
    commands = []
    resets = []
    prev_num = None
    for i, (num, path) in enumerate(zip(seq.numbers, seq.paths, strict=True)):
        if prev_num is not None and num != prev_num + 1:
            log.info("%s: gap from frame %d to %d, resetting the pipeline", seq.name, prev_num, num)
            pipe.reset()
            clock.reset()
            resets.append(i)
        prev_num = num
        grey = read_grey(path)
        res = pipe.process(grey, float(num) / fps, frame=int(num))
        if res.reset:
            clock.reset()
        score[i] = clock.update(res, grey.shape[1])
        centre[i] = res.threat.centre
        max_threat[i] = res.threat.max
        alarm[i] = res.command is not Command.FORWARD
        commands.append(res.command.value)
        if bar is not None:
            bar.update(1)
    return SequenceRun(seq, score, centre, max_threat, alarm, commands, resets)


def warning_lead(alarm: np.ndarray, labels: np.ndarray) -> int | None:
    """Frames from the onset of the relevant alarm to the first label 1 (see module doc)."""
    pos = np.flatnonzero(labels)
    if pos.size == 0:
        return None
    first = int(pos[0])
    onsets = np.flatnonzero(alarm & ~np.concatenate(([False], alarm[:-1])))
    if alarm[first]:
        return first - int(onsets[onsets <= first].max())
    later = onsets[onsets > first]
    return first - int(later[0]) if later.size else None


def elapsed(lengths: list[int]) -> np.ndarray:
    """Each frame's position in its sequence, ``k / n`` for frame ``k`` of ``n``: a score that
    knows nothing of the images, only that an approach ends closer than it starts."""
    return np.concatenate([np.arange(n) / max(1, n) for n in lengths]) if lengths else np.zeros(0)


def scores_of(score: np.ndarray, max_threat: np.ndarray, alarm: np.ndarray,
              labels: np.ndarray, centre_threat: np.ndarray | None = None,
              lengths: list[int] | None = None) -> dict[str, Any]:
    """AUC of the score (and of the max sector and centre threats), the decision's metrics and
    two baselines that look at no image: an alarm on every frame (``f1_always_alarm``,
    ``accuracy_always_alarm``) and the AUC of the frame's position in its sequence
    (``auc_elapsed``, sequences of ``lengths`` frames; one sequence when not given)."""
    s = binary_scores(confusion(alarm, labels))
    always = binary_scores(confusion(np.ones(labels.size, bool), labels))
    pos = elapsed(lengths if lengths is not None else [int(labels.size)])
    return {
        "frames": int(labels.size), "positives": int(labels.sum()),
        "alarms": int(alarm.sum()),
        "auc": roc_auc(score, labels),
        "auc_centre_threat": roc_auc(score if centre_threat is None else centre_threat, labels),
        "auc_max_sector": roc_auc(max_threat, labels), "auc_elapsed": roc_auc(pos, labels),
        "precision": s["precision"], "recall": s["recall"], "f1": s["f1"],
        "accuracy": s["accuracy"], "tp": s["tp"], "fp": s["fp"], "tn": s["tn"], "fn": s["fn"],
        "f1_always_alarm": always["f1"], "accuracy_always_alarm": always["accuracy"],
    }


def evaluate_collision(path: str | Path, config: Config | None = None,
                       mode: Mode | str = Mode.PROPOSED, fps: float = 10.0,
                       progress: bool = False) -> Report:
    """Run the pipeline through every sequence and score it (see module doc)."""
    from tqdm import tqdm

    if not (fps > 0 and math.isfinite(fps)):
        raise DatasetError(f"--fps must be a positive number, got {fps}")
    seqs = open_collision(path)
    cfg = config or Config()
    runs = []
    with tqdm(total=sum(len(s.paths) for s in seqs), desc="collision", unit="frame",
              disable=not progress) as bar:
        for seq in seqs:
            runs.append(run_sequence(seq, cfg, mode, fps, bar))
    return _report(Path(path), runs, Mode.parse(mode), fps)


def _report(root: Path, runs: list[SequenceRun], mode: Mode, fps: float) -> Report:
    rep = Report("collision", f"Collision detection on {root.name} ({mode.value})")
    per_seq = {}
    for r in runs:
        d = scores_of(r.score, r.max_threat, r.alarm, r.seq.labels, r.centre_threat)
        d["warning_lead_frames"] = warning_lead(r.alarm, r.seq.labels)
        per_seq[r.seq.name] = d
    score = np.concatenate([r.score for r in runs])
    centre = np.concatenate([r.centre_threat for r in runs])
    mx = np.concatenate([r.max_threat for r in runs])
    alarm = np.concatenate([r.alarm for r in runs])
    labels = np.concatenate([r.seq.labels for r in runs])
    overall = scores_of(score, mx, alarm, labels, centre, [len(r.score) for r in runs])
    leads = [d["warning_lead_frames"] for d in per_seq.values() if d["warning_lead_frames"] is not None]
    overall["mean_warning_lead_frames"] = float(np.mean(leads)) if leads else None
    rep.overall.update(overall)
    rep.data.update({
        "dataset": str(root), "mode": mode.value, "fps": fps,
        "score": "contact-clock risk", "decision": "command != forward",
        "sequences": per_seq, "dronet": DRONET,
        "frames": {r.seq.name: {"frame": r.seq.numbers.tolist(), "label": r.seq.labels.astype(int).tolist(),
                                "score": np.round(r.score, 4).tolist(),
                                "centre_threat": np.round(r.centre_threat, 4).tolist(),
                                "alarm": r.alarm.astype(int).tolist(),
                                "command": r.commands, "resets_at": r.resets} for r in runs},
    })
    cols = ["sequence", "frames", "positives", "alarms", "AUC clock", "AUC centre", "AUC max",
            "AUC elapsed", "precision", "recall", "F1", "accuracy", "F1 always-alarm",
            "lead frames"]

    def row(name: str, d: dict[str, Any], lead: Any) -> list[Any]:
        return [name, d["frames"], d["positives"], d["alarms"], d["auc"], d["auc_centre_threat"],
                d["auc_max_sector"], d["auc_elapsed"], d["precision"], d["recall"], d["f1"], d["accuracy"],
                d["f1_always_alarm"], lead]

    rows = [row(name, d, d["warning_lead_frames"]) for name, d in per_seq.items()]
    rows.append(row("overall", overall, overall["mean_warning_lead_frames"]))
    rows.append(["DroNet (paper)", None, None, None, None, None, None, None, None, None, DRONET["f1"],
                 DRONET["accuracy"], None, None])
    rep.section(f"Per sequence and pooled, {fps:g} fps assumed", table(cols, rows))
    rep.section(
        "How it is scored",
        "AUC clock = ROC AUC of the contact-clock risk per frame (the predicted contact of the "
        "approaching obstacles ahead, remembered through frames without a measurement: "
        "looming.control.clock); AUC centre = of the centre-sector threat the controller "
        "compares with its threshold; AUC max = of the largest sector threat; AUC elapsed = of "
        "the frame's position in its sequence, a baseline that sees no image (an approach ends "
        "closer than it starts). Alarm = the command is not forward; F1 always-alarm = the F1 "
        "of an alarm on every frame, the baseline the decision must beat. Lead = first label-1 frame minus the onset of the "
        "alarm active there (negative: the alarm came late). Cuts: the pipeline and the clock "
        "are reset only at gaps in the frame numbers; cuts inside a numbered run are not "
        "detected (docs/eval.md). DroNet's figures are on its own test set (a CNN trained on "
        "labelled collisions); looming is not trained.",
    )
    fig, axes_list = new_figure(7, 2.2 * len(runs), rows=len(runs))
    for ax, r in zip(axes_list, runs, strict=True):
        x = np.arange(len(r.score))
        ax.fill_between(x, 0, r.seq.labels.astype(float), step="mid", color="red", alpha=0.15,
                        label="label 1")
        ax.plot(x, r.score, label="contact-clock risk", lw=1.2)
        ax.plot(x, r.centre_threat, label="centre threat", lw=0.8, alpha=0.7)
        ax.plot(x, r.alarm * 0.95, "k.", ms=3, label="alarm")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(r.seq.name, fontsize=9)
        ax.set_xlabel("frame (order)")
    axes_list[0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    rep.plot("collision_sequences.png", fig)
    fig, ax = new_figure(4.5, 4.5)
    fpr, tpr = roc_curve(score, labels)
    ax.plot(fpr, tpr, label=f"contact clock, AUC {overall['auc']:.3f}")
    fpr, tpr = roc_curve(centre, labels)
    ax.plot(fpr, tpr, label=f"centre threat, AUC {overall['auc_centre_threat']:.3f}")
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.legend(loc="lower right")
    ax.set_title("ROC, all frames")
    rep.plot("collision_roc.png", fig)
    return rep
