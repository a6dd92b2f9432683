"""Collision evaluation on DroNet / PULP-DroNet labelled sequences.

Layout (``DIR``): one folder per sequence (or ``DIR`` itself is one sequence) holding
``frame_N.pgm`` (sorted by the number N, not alphabetically) and ``labels.txt``, one 0/1 label a
line for each frame in that order (1: the vehicle must not continue, DroNet's convention).
Several ``DIR``s are pooled in one run; their sequences are then named ``DIR-name/sequence``.
Frame ``N`` is at ``(N - N_first) / fps`` s (as ``looming run --fps`` reads an image
folder). At a gap in the frame numbers the pipeline and the contact clock carry on, the gap a
jump in time (``gap="carry"``, the default, what ``looming run`` does), or are reset
(``gap="reset"``): docs/eval.md has both measured.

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

Beside those, what a pilot needs (:mod:`looming.eval.pilot`): per approach, whether an alarm
came before contact and how early (frames and seconds), and the false-alarm rate on clear
frames (label 0, more than ``clear_s`` before the first label 1). Each alarm onset is kept
with the boxes that caused it (:mod:`looming.eval.onsets`), written as ``onsets/`` pictures
and one contact sheet per sequence.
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
from looming.eval import onsets as onset_pictures
from looming.eval import pilot
from looming.eval.common import (
    DatasetError,
    Report,
    new_figure,
    numbered,
    read_grey,
    require_dir,
    require_file,
    stopped,
    table,
)
from looming.eval.metrics import binary_scores, confusion, roc_auc, roc_curve
from looming.eval.onsets import Onset
from looming.outputs import prepare_dir
from looming.perception.pipeline import Pipeline
from looming.types import Command

log = logging.getLogger(__name__)

LAYOUT = "DroNet collision"
#: DroNet (Loquercio et al. 2018) on its collision test set.
DRONET = {"accuracy": 0.954, "f1": 0.901}
#: what happens to the pipeline's and the contact clock's state at a gap in the frame numbers
GAPS = ("reset", "carry")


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


def open_collisions(paths: str | Path | list[str | Path] | tuple[str | Path, ...]) -> list[Sequence]:
    """The sequences under one or several dataset folders. With several, each sequence is
    named ``dataset/sequence`` (a folder that is itself a sequence keeps its own name)."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise DatasetError(f"no {LAYOUT} dataset folder given")
    if len(paths) == 1:
        return open_collision(paths[0])
    out: list[Sequence] = []
    for path in paths:
        root = Path(path)
        for seq in open_collision(root):
            name = seq.name if seq.folder == root else f"{root.name}/{seq.name}"
            out.append(Sequence(name, seq.folder, seq.numbers, seq.paths, seq.labels))
    names = [s.name for s in out]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise DatasetError(f"the sequence {dup} is given twice: pass each dataset folder once")
    return out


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
    onsets: list[Onset]


def run_sequence(seq: Sequence, config: Config, mode: Mode | str, fps: float,
                 bar: Any = None, gap: str = "carry", pictures: bool = True) -> SequenceRun:
    """Run the pipeline through ``seq``; at a gap in the frame numbers carry the pipeline's and
    the clock's state on (``gap="carry"``) or reset them (``"reset"``). Each alarm onset is kept
    (:func:`looming.eval.onsets.capture`, with its picture when ``pictures``)."""
    if gap not in GAPS:
        raise DatasetError(f"--gap must be one of {', '.join(GAPS)}, got '{gap}'")
    pipe = Pipeline(config, mode)
    clock = ContactClock(pipe.config)
    n = len(seq.paths)
    score = np.zeros(n)
    centre = np.zeros(n)
    max_threat = np.zeros(n)
    alarm = np.zeros(n, bool)
    commands = []
    resets = []
    found: list[Onset] = []
    prev_num = None
    for i, (num, path) in enumerate(zip(seq.numbers, seq.paths, strict=True)):
        if prev_num is not None and num != prev_num + 1 and gap == "reset":
            log.info("%s: gap from frame %d to %d, resetting the pipeline", seq.name, prev_num, num)
            pipe.reset()
            clock.reset()
            resets.append(i)
        prev_num = num
        grey = read_grey(path)
        res = pipe.process(grey, float(num - seq.numbers[0]) / fps, frame=int(num))
        if res.reset:
            clock.reset()
        score[i] = clock.update(res, grey.shape[1])
        centre[i] = res.threat.centre
        max_threat[i] = res.threat.max
        alarm[i] = res.command is not Command.FORWARD
        if alarm[i] and (i == 0 or not alarm[i - 1]):
            found.append(onset_pictures.capture(grey, res, pipe.config, i, picture=pictures))
        commands.append(res.command.value)
        if bar is not None:
            bar.update(1)
    return SequenceRun(seq, score, centre, max_threat, alarm, commands, resets, found)


def warning_lead(alarm: np.ndarray, labels: np.ndarray) -> int | None:
    """Frames (in sequence order) from the onset of the relevant alarm to the first label 1
    (see module doc); :func:`looming.eval.pilot.lead` counts by frame number."""
    return pilot.lead(alarm, labels, np.arange(len(labels)))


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


def evaluate_collision(path: str | Path | list[str | Path] | tuple[str | Path, ...],
                       config: Config | None = None, mode: Mode | str = Mode.PROPOSED,
                       fps: float = 10.0, progress: bool = False, clear_s: float = 3.0,
                       gap: str = "carry", onsets: bool = True) -> Report:
    """Run the pipeline through every sequence under ``path`` (one dataset folder or several,
    pooled) and score it (see module doc). ``clear_s``: frames more than this before the first
    label 1 are clear (the false-alarm rate's frames); ``gap``: ``carry`` or ``reset`` at a gap
    in the frame numbers; ``onsets``: keep a picture of every alarm onset (written by
    :meth:`CollisionReport.write` into ``onsets/``)."""
    from tqdm import tqdm

    if not (fps > 0 and math.isfinite(fps)):
        raise DatasetError(f"--fps must be a positive number, got {fps}")
    if not (clear_s >= 0 and math.isfinite(clear_s)):
        raise DatasetError(f"--clear-s must be a number of seconds >= 0, got {clear_s}")
    if gap not in GAPS:
        raise DatasetError(f"--gap must be one of {', '.join(GAPS)}, got '{gap}'")
    roots = [path] if isinstance(path, (str, Path)) else list(path)
    seqs = open_collisions(roots)
    cfg = config or Config()
    runs = []
    with tqdm(total=sum(len(s.paths) for s in seqs), desc="collision", unit="frame",
              disable=not progress) as bar:
        try:
            for seq in seqs:
                runs.append(run_sequence(seq, cfg, mode, fps, bar, gap=gap, pictures=onsets))
        except KeyboardInterrupt as exc:  # a stop signal: the report of the finished sequences
            raise stopped(exc, lambda: _report([Path(p) for p in roots], runs, Mode.parse(mode),
                                               fps, clear_s, gap),
                          "collision", "Collision", len(runs), len(seqs), "sequences") from None
    return _report([Path(p) for p in roots], runs, Mode.parse(mode), fps, clear_s, gap)


class CollisionReport(Report):
    """A :class:`Report` that also writes the onset pictures (:meth:`write` lists the folder
    once among the paths it returns): ``onsets/<sequence>_frame_<N>.png``
    for each alarm onset and ``onsets/<sequence>_sheet.png``, all of a sequence's onsets on one
    contact sheet (``/`` in a pooled sequence name becomes ``_``)."""

    def __init__(self, name: str, title: str) -> None:
        super().__init__(name, title)
        #: (file name under onsets/, BGR picture)
        self.pictures: list[tuple[str, np.ndarray]] = []

    def write(self, out_dir: str | Path) -> list[Path]:
        import cv2

        written = super().write(out_dir)
        folder = Path(out_dir) / "onsets"
        if folder.is_dir():  # the pictures of an earlier run would mislead
            prepare_dir(folder, ("*.png",))
        if self.pictures:
            prepare_dir(folder)
            written.append(folder)  # one entry for the folder, not one per picture
        for filename, image in self.pictures:
            p = folder / filename
            if not cv2.imwrite(str(p), image):
                raise DatasetError(f"cannot write {p}")
        return written


def file_label(name: str) -> str:
    """A sequence name as a file-name part (``dataset/seq`` -> ``dataset_seq``)."""
    return name.replace("/", "_").replace("\\", "_")


def _onset_status(r: SequenceRun, o: Onset, fps: float, clear: np.ndarray) -> tuple[str, bool]:
    """What the labels say of an onset's frame, and whether it is a false alarm."""
    labels = r.seq.labels
    if clear[o.index]:
        return "FALSE ALARM (clear frame)", True
    pos = np.flatnonzero(labels)
    dt = (int(r.seq.numbers[pos[0]]) - o.frame) / fps
    if dt > 0:
        return f"{dt:.1f} s before contact", False
    return f"{-dt:.1f} s after contact" + (" (label 1)" if labels[o.index] else ""), False


def _pictures(rep: CollisionReport, runs: list[SequenceRun], fps: float,
              clear_s: float) -> None:
    red, green = (60, 60, 255), (80, 220, 80)
    for r in runs:
        clear = pilot.clear_frames(r.seq.labels, r.seq.numbers, fps, clear_s)
        shown = []
        for o in r.onsets:
            if o.image is None:
                continue
            status, false_alarm = _onset_status(r, o, fps, clear)
            pic = onset_pictures.captioned(
                o.image, [f"#{o.frame} t={o.t_s:.1f}s {status}",
                          f"{o.command}, centre {o.centre_threat:.2f}: {o.cause}"],
                red if false_alarm else green)
            rep.pictures.append((f"{file_label(r.seq.name)}_frame_{o.frame:05d}.png", pic))
            shown.append(pic)
        if shown:
            n_false = sum(_onset_status(r, o, fps, clear)[1] for o in r.onsets)
            sheet = onset_pictures.contact_sheet(
                f"{r.seq.name}: {len(r.onsets)} alarm onsets, {n_false} on clear frames "
                f"(red), {fps:g} fps", shown)
            rep.pictures.append((f"{file_label(r.seq.name)}_sheet.png", sheet))


def _report(roots: list[Path], runs: list[SequenceRun], mode: Mode, fps: float,
            clear_s: float = 3.0, gap: str = "carry") -> Report:
    names = " + ".join(r.name for r in roots)
    rep = CollisionReport("collision", f"Collision detection on {names} ({mode.value})")
    per_seq = {}
    for r in runs:
        d = scores_of(r.score, r.max_threat, r.alarm, r.seq.labels, r.centre_threat)
        d["warning_lead_frames"] = warning_lead(r.alarm, r.seq.labels)
        d.update(pilot.sequence_metrics(r.alarm, r.seq.labels, r.seq.numbers, fps, clear_s))
        d["gaps"] = int(np.count_nonzero(np.diff(r.seq.numbers) != 1))
        per_seq[r.seq.name] = d
    score = np.concatenate([r.score for r in runs])
    centre = np.concatenate([r.centre_threat for r in runs])
    mx = np.concatenate([r.max_threat for r in runs])
    alarm = np.concatenate([r.alarm for r in runs])
    labels = np.concatenate([r.seq.labels for r in runs])
    overall = scores_of(score, mx, alarm, labels, centre, [len(r.score) for r in runs])
    leads = [d["warning_lead_frames"] for d in per_seq.values() if d["warning_lead_frames"] is not None]
    overall["mean_warning_lead_frames"] = float(np.mean(leads)) if leads else None
    overall.update(pilot.pool(list(per_seq.values()), fps))
    rep.overall.update(overall)
    rep.data.update({
        "dataset": str(roots[0]) if len(roots) == 1 else [str(p) for p in roots],
        "mode": mode.value, "fps": fps, "clear_s": clear_s, "gap": gap,
        "score": "contact-clock risk", "decision": "command != forward",
        "sequences": per_seq, "dronet": DRONET,
        "onsets": {r.seq.name: [o.to_json() for o in r.onsets] for r in runs},
        "frames": {r.seq.name: {"frame": r.seq.numbers.tolist(), "label": r.seq.labels.astype(int).tolist(),
                                "score": np.round(r.score, 4).tolist(),
                                "centre_threat": np.round(r.centre_threat, 4).tolist(),
                                "alarm": r.alarm.astype(int).tolist(),
                                "command": r.commands, "resets_at": r.resets} for r in runs},
    })
    pcols = ["sequence", "event", "warned", "lead frames", "lead s", "clear frames",
             "false alarms", "false-alarm rate", "false onsets", "onsets", "F1"]

    def prow(name: str, d: dict[str, Any], pooled: bool = False) -> list[Any]:
        warned: str | None
        if pooled:
            warned = f"{d['warned']} of {d['events']}"
            lead_s: Any = d["lead_s_median"]
            if lead_s is None and d["events"]:
                lead_s = "missed"
            lead_f: Any = None if lead_s is None or isinstance(lead_s, str) else f"{lead_s * fps:.1f}"
        else:
            warned = ("yes" if d["warned"] else "late" if d["late"] else "missed") \
                if d["events"] else None
            lead_s, lead_f = d["lead_s"], d["lead_frames"]
        return [name, d["events"], warned, lead_f, lead_s, d["clear_frames"],
                d["false_alarm_frames"], d["false_alarm_rate"], d["false_onsets"],
                sum(x["onsets"] for x in per_seq.values()) if pooled else d["onsets"], d["f1"]]

    prows = [prow(name, d) for name, d in per_seq.items()]
    prows.append(prow("overall", overall, pooled=True))
    rep.section(f"What a pilot needs ({fps:g} fps, clear = label 0 and more than {clear_s:g} s "
                f"before contact, gaps: {gap})", table(pcols, prows))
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
    rep.section(f"Frame metrics per sequence and pooled, {fps:g} fps assumed", table(cols, rows))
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
        f"are reset at gaps in the frame numbers (--gap reset) or carry on (--gap carry; this "
        f"run: {gap}); cuts inside a numbered run are not detected (docs/eval.md). DroNet's figures are on its own test set (a CNN trained on "
        "labelled collisions); looming is not trained.",
    )
    rep.section(
        "What a pilot needs: definitions",
        "Event = a sequence with a label 1; contact = its first label-1 frame. Warned = the "
        "alarm is on at the contact frame; lead = contact minus that alarm's onset, in frame "
        "numbers and in seconds (/ fps); late = not on at contact but coming on after it "
        "(negative lead, not warned); missed = no alarm from contact on. Pooled lead s = the "
        "median over all events, late ones negative, missed ones minus infinity ('missed' "
        "when half or more are). Clear frames = label 0 and more than the clear window before "
        "contact (every frame of a sequence without a label 1); false-alarm rate = clear "
        "frames with the alarm on / clear frames; false onsets = alarm onsets on clear "
        "frames. Onset pictures: onsets/<sequence>_frame_<N>.png and one "
        "onsets/<sequence>_sheet.png per sequence (docs/eval.md).",
    )
    fig, axes_list = new_figure(7, 2.2 * len(runs), rows=len(runs))
    for ax, r in zip(axes_list, runs, strict=True):
        x = r.seq.numbers  # frame numbers: a gap shows as a jump, onsets match their pictures
        clear = pilot.clear_frames(r.seq.labels, x, fps, clear_s)
        ax.fill_between(x, 0, clear.astype(float), step="mid", color="green", alpha=0.08,
                        label="clear (false alarms counted)")
        ax.fill_between(x, 0, r.seq.labels.astype(float), step="mid", color="red", alpha=0.15,
                        label="label 1")
        ax.plot(x, r.score, label="contact-clock risk", lw=1.2)
        ax.plot(x, r.centre_threat, label="centre threat", lw=0.8, alpha=0.7)
        ax.plot(x, np.where(r.alarm, 0.95, np.nan), "k.", ms=3, label="alarm")
        on = np.array([o.index for o in r.onsets], np.int64)
        if on.size:
            false_on = clear[on]
            ax.plot(x[on[false_on]], np.full(int(false_on.sum()), 1.0), "rv", ms=6,
                    label="false onset")
            ax.plot(x[on[~false_on]], np.full(int((~false_on).sum()), 1.0), "gv", ms=6,
                    label="other onset")
        d = per_seq[r.seq.name]
        state = (("warned" if d["warned"] else "late" if d["late"] else "missed")
                 + (f", lead {d['lead_s']:.1f} s" if d["lead_s"] is not None else "")
                 if d["events"] else "no approach")
        fa = d["false_alarm_rate"]
        ax.set_ylim(-0.05, 1.1)
        ax.set_title(f"{r.seq.name}: {state}; false alarms "
                     f"{'-' if fa is None else f'{fa:.0%}'} of clear frames", fontsize=9)
        ax.set_xlabel("frame number")
    axes_list[0].legend(fontsize=7, loc="upper left", ncol=2)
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
    _pictures(rep, runs, fps, clear_s)
    sheets = [f for f, _ in rep.pictures if f.endswith("_sheet.png")]
    if sheets:
        rep.section("Alarm onsets", "\n\n".join(f"![{f}](onsets/{f})" for f in sheets))
    return rep
