"""What a pilot needs from a collision warning: was each approach warned, how early, and how
often does the alarm fire on ordinary, clear flight (numpy only; docs/eval.md defines them).

Per sequence, with ``labels`` the DroNet labels (1: too close to continue), ``alarm`` the
decision per frame and ``numbers`` the frame numbers (frame ``N`` is at ``N / fps`` s):

* **event**: the sequence has a label 1; its **contact** is the first label-1 frame.
* **alarm onset**: a frame whose alarm is on while the previous frame's was off (or the first
  frame, when it is on).
* **warned**: the alarm is on at the contact frame (its onset at or before contact, still on
  then). ``lead_frames`` = ``N[contact] - N[onset]`` of that alarm (0: it came on at the contact
  frame itself), ``lead_s`` = ``lead_frames / fps``.
  ``warning_onset_clear``: that onset lies on a clear frame (below): the alarm was already on
  in clear flight, so its long lead is no real warning (its frames count as false alarms).
* **late**: not warned, and an alarm comes on after contact: the lead is negative (the first
  onset after contact). It does not count as warned.
* **missed**: no alarm at or after contact: no lead (``None``).
* ``events``, ``warned``, ``late`` and ``missed`` are counts (0 or 1 in one sequence), so a
  sequence's dict and the pooled one have the same keys; a sequence's ``lead_s_median`` is its
  one lead.
* **clear frames**: label 0 and more than ``clear_s`` before contact (``N[contact] - N >
  clear_s * fps``); every frame of a sequence without a label 1. **false-alarm rate**: the
  fraction of clear frames with the alarm on; **false onsets**: onsets on clear frames.

Pooled (:func:`pool`): events and warned are counted (``warned_onset_clear``: warned with
the onset on a clear frame), the false-alarm rate is over all clear
frames, ``lead_s_median`` is the median lead over *all* events, a late one with its negative
lead and a missed one as minus infinity (so it is ``None`` when half or more are missed), and
``lead_s_median_warned`` is the median over the warned events only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def onsets(alarm: np.ndarray) -> np.ndarray:
    """Indices where ``alarm`` (``(N,) bool``) turns on: ``(K,) int64``."""
    a = np.asarray(alarm, bool)
    return np.flatnonzero(a & ~np.concatenate(([False], a[:-1])))


def clear_frames(labels: np.ndarray, numbers: np.ndarray, fps: float,
                 clear_s: float) -> np.ndarray:
    """``(N,) bool``: label 0 and more than ``clear_s`` before the first label 1 (all frames
    when there is no label 1)."""
    lab = np.asarray(labels, bool)
    pos = np.flatnonzero(lab)
    if pos.size == 0:
        return ~lab
    before_s = (int(numbers[pos[0]]) - np.asarray(numbers, np.int64)) / fps
    return ~lab & (before_s > clear_s)


def lead(alarm: np.ndarray, labels: np.ndarray, numbers: np.ndarray) -> int | None:
    """Frames (by frame number) from the relevant alarm onset to the first label 1: >= 0 when
    warned, < 0 when late, ``None`` when missed or when there is no label 1 (module doc)."""
    pos = np.flatnonzero(np.asarray(labels, bool))
    if pos.size == 0:
        return None
    first = int(pos[0])
    on = onsets(alarm)
    if alarm[first]:
        return int(numbers[first]) - int(numbers[int(on[on <= first].max())])
    later = on[on > first]
    return int(numbers[first]) - int(numbers[int(later[0])]) if later.size else None


def sequence_metrics(alarm: np.ndarray, labels: np.ndarray, numbers: np.ndarray, fps: float,
                     clear_s: float) -> dict[str, Any]:
    """The pilot's metrics of one sequence (``(N,)`` arrays; see the module doc)."""
    alarm = np.asarray(alarm, bool)
    labels = np.asarray(labels, bool)
    numbers = np.asarray(numbers, np.int64)
    event = bool(labels.any())
    lead_f = lead(alarm, labels, numbers)
    clear = clear_frames(labels, numbers, fps, clear_s)
    onset_clear = None
    if event and lead_f is not None and lead_f >= 0:
        at = np.flatnonzero(numbers == int(numbers[np.flatnonzero(labels)[0]]) - lead_f)
        onset_clear = bool(clear[at[0]])
    n_clear = int(clear.sum())
    fa = int((alarm & clear).sum())
    on = onsets(alarm)
    false_on = int(clear[on].sum())
    clear_min = n_clear / fps / 60.0
    return {
        "events": int(event),
        "warned": int(event and lead_f is not None and lead_f >= 0),
        "late": int(event and lead_f is not None and lead_f < 0),
        "missed": int(event and lead_f is None),
        "contact_frame": int(numbers[np.flatnonzero(labels)[0]]) if event else None,
        "lead_frames": lead_f,
        "lead_s": lead_f / fps if lead_f is not None else None,
        "lead_s_median": lead_f / fps if lead_f is not None else None,
        # a warning whose alarm came on in clear flight: its long lead is no real warning, and
        # its frames are false alarms
        "warning_onset_clear": onset_clear,
        "clear_frames": n_clear,
        "false_alarm_frames": fa,
        "false_alarm_rate": fa / n_clear if n_clear else None,
        "onsets": int(on.size),
        "false_onsets": false_on,
        "false_onsets_per_min": false_on / clear_min if n_clear else None,
    }


def _median(values: list[float]) -> float | None:
    if not values:
        return None
    m = float(np.median(values))
    return m if math.isfinite(m) else None


def pool(per_sequence: list[dict[str, Any]], fps: float) -> dict[str, Any]:
    """The pooled pilot metrics of several :func:`sequence_metrics` results (module doc)."""
    ev = [d for d in per_sequence if d["events"]]
    leads = [d["lead_s"] if d["lead_s"] is not None else -math.inf for d in ev]
    n_clear = sum(d["clear_frames"] for d in per_sequence)
    fa = sum(d["false_alarm_frames"] for d in per_sequence)
    false_on = sum(d["false_onsets"] for d in per_sequence)
    return {
        "events": len(ev),
        "warned": sum(d["warned"] for d in ev),
        "warned_onset_clear": sum(1 for d in ev if d["warning_onset_clear"]),
        "late": sum(d["late"] for d in ev),
        "missed": sum(d["missed"] for d in ev),
        "lead_s_median": _median(leads),
        "lead_s_median_warned": _median([d["lead_s"] for d in ev if d["warned"]]),
        "lead_s_min": min(leads) if leads and math.isfinite(min(leads)) else None,
        "clear_frames": n_clear,
        "false_alarm_frames": fa,
        "false_alarm_rate": fa / n_clear if n_clear else None,
        "false_onsets": false_on,
        "false_onsets_per_min": false_on / (n_clear / fps / 60.0) if n_clear else None,
    }
