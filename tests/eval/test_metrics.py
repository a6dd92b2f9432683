import math

import numpy as np
import pytest

from looming.eval.metrics import Confusion, binary_scores, confusion, roc_auc, roc_curve


def brute_auc(score, truth):
    pos, neg = score[truth], score[~truth]
    wins = (pos[:, None] > neg[None, :]).sum() + 0.5 * (pos[:, None] == neg[None, :]).sum()
    return wins / (pos.size * neg.size)


def test_auc_is_one_when_the_score_rises_exactly_at_the_labels():
    labels = np.array([0, 0, 0, 1, 1, 1, 0, 1], bool)
    assert roc_auc(labels * 0.8 + 0.1, labels) == 1.0
    assert roc_auc(1.0 - labels, labels) == 0.0


def test_auc_counts_ties_as_one_half():
    labels = np.array([0, 1, 0, 1], bool)
    assert roc_auc(np.zeros(4), labels) == 0.5
    assert roc_auc(np.array([0.0, 1.0, 1.0, 1.0]), labels) == 0.75


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_auc_matches_the_pairwise_definition_with_many_ties(seed):
    rng = np.random.default_rng(seed)
    score = rng.integers(0, 5, 200).astype(float)
    truth = rng.random(200) < 0.3
    assert roc_auc(score, truth) == pytest.approx(brute_auc(score, truth))


def test_auc_is_undefined_with_one_class():
    assert math.isnan(roc_auc(np.arange(3.0), np.ones(3, bool)))


def test_roc_curve_runs_from_origin_to_one():
    fpr, tpr = roc_curve(np.array([0.1, 0.9, 0.5, 0.5]), np.array([0, 1, 1, 0], bool))
    assert (fpr[0], tpr[0]) == (0.0, 0.0) and (fpr[-1], tpr[-1]) == (1.0, 1.0)
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)


def test_binary_scores_of_known_counts():
    c = confusion(np.array([1, 1, 0, 0, 1], bool), np.array([1, 0, 0, 1, 1], bool))
    assert c == Confusion(tp=2, fp=1, tn=1, fn=1)
    s = binary_scores(c)
    assert s["precision"] == pytest.approx(2 / 3)
    assert s["recall"] == pytest.approx(2 / 3)
    assert s["f1"] == pytest.approx(2 / 3)
    assert s["accuracy"] == pytest.approx(3 / 5)
    assert s["pwc"] == pytest.approx(40.0)


def test_precision_is_undefined_without_alarms():
    s = binary_scores(Confusion(tp=0, fp=0, tn=5, fn=2))
    assert math.isnan(s["precision"]) and s["recall"] == 0.0 and math.isnan(s["f1"])
