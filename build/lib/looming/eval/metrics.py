"""Metrics written for looming's evaluations (numpy only).

* :func:`confusion` / :func:`binary_scores`: counts and recall, precision, F1, accuracy, and
  CDnet's specificity, FPR, FNR and PWC (percentage of wrong classifications).
* :func:`roc_auc`: the area under the ROC curve as the Mann-Whitney U statistic with average ranks
  for ties (a tie between a positive and a negative counts one half), and :func:`roc_curve`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Confusion:
    """Counts of a binary decision against binary truth."""

    tp: int = 0
    fp: int = 0
    tn: int = 0
    fn: int = 0

    def __add__(self, other: Confusion) -> Confusion:
        return Confusion(self.tp + other.tp, self.fp + other.fp, self.tn + other.tn,
                         self.fn + other.fn)

    @property
    def total(self) -> int:
        return self.tp + self.fp + self.tn + self.fn


def confusion(decision: np.ndarray, truth: np.ndarray) -> Confusion:
    """Counts of ``decision`` (bool array) against ``truth`` (bool array of the same shape)."""
    d = np.asarray(decision, bool).ravel()
    t = np.asarray(truth, bool).ravel()
    if d.shape != t.shape:
        raise ValueError(f"decision {d.shape} and truth {t.shape} differ in size")
    tp = int(np.count_nonzero(d & t))
    fp = int(np.count_nonzero(d & ~t))
    fn = int(np.count_nonzero(~d & t))
    return Confusion(tp, fp, int(d.size) - tp - fp - fn, fn)


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else math.nan


def binary_scores(c: Confusion) -> dict[str, float]:
    """Recall, precision, F1 (F-measure), accuracy, specificity, FPR, FNR and PWC (in %).

    Undefined ratios (a zero denominator) are ``nan``; F1 is 0 when precision and recall are
    both 0, and ``nan`` when either is undefined.
    """
    recall = _ratio(c.tp, c.tp + c.fn)
    precision = _ratio(c.tp, c.tp + c.fp)
    if math.isnan(recall) or math.isnan(precision):
        f1 = math.nan
    else:
        f1 = 0.0 if recall + precision == 0 else 2 * recall * precision / (recall + precision)
    return {
        "recall": recall,
        "precision": precision,
        "f1": f1,
        "accuracy": _ratio(c.tp + c.tn, c.total),
        "specificity": _ratio(c.tn, c.tn + c.fp),
        "fpr": _ratio(c.fp, c.fp + c.tn),
        "fnr": _ratio(c.fn, c.tp + c.fn),
        "pwc": 100.0 * _ratio(c.fn + c.fp, c.total),
        **{k: float(v) for k, v in asdict(c).items()},
    }


def _average_ranks(values: np.ndarray) -> np.ndarray:
    """1-based ranks of ``values``, tied values sharing the mean of their ranks."""
    order = np.argsort(values, kind="mergesort")
    sorted_v = values[order]
    # boundaries of runs of equal values
    new_run = np.concatenate(([True], sorted_v[1:] != sorted_v[:-1]))
    run_id = np.cumsum(new_run) - 1
    starts = np.flatnonzero(new_run)
    ends = np.concatenate((starts[1:], [len(values)]))
    mean_rank = (starts + ends + 1) / 2.0  # mean of ranks starts+1 .. ends
    ranks = np.empty(len(values))
    ranks[order] = mean_rank[run_id]
    return ranks


def roc_auc(score: np.ndarray, truth: np.ndarray) -> float:
    """Area under the ROC curve of ``score`` for the binary ``truth``; ``nan`` when one class
    is absent. Equals the probability that a random positive scores above a random negative,
    ties counting one half."""
    s = np.asarray(score, float).ravel()
    t = np.asarray(truth, bool).ravel()
    if s.shape != t.shape:
        raise ValueError(f"score {s.shape} and truth {t.shape} differ in size")
    n_pos = int(t.sum())
    n_neg = t.size - n_pos
    if n_pos == 0 or n_neg == 0:
        return math.nan
    ranks = _average_ranks(s)
    u = ranks[t].sum() - n_pos * (n_pos + 1) / 2.0
    return float(u / (n_pos * n_neg))


def roc_curve(score: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """False and true positive rates ``(K,)`` at every distinct threshold, from (0, 0) to (1, 1)."""
    s = np.asarray(score, float).ravel()
    t = np.asarray(truth, bool).ravel()
    n_pos, n_neg = max(1, int(t.sum())), max(1, int((~t).sum()))
    order = np.argsort(-s, kind="mergesort")
    s_sorted, t_sorted = s[order], t[order]
    last_of_run = np.concatenate((s_sorted[1:] != s_sorted[:-1], [True]))
    tps = np.cumsum(t_sorted)[last_of_run]
    fps = np.cumsum(~t_sorted)[last_of_run]
    fpr = np.concatenate(([0.0], fps / n_neg))
    tpr = np.concatenate(([0.0], tps / n_pos))
    return fpr, tpr
