import json

import numpy as np
import pytest

from looming.eval.collision import (
    evaluate_collision,
    open_collision,
    read_sequence,
    scores_of,
    warning_lead,
)
from looming.eval.common import DatasetError


def test_a_score_rising_exactly_at_the_labels_scores_auc_one():
    labels = np.array([0] * 10 + [1] * 5, bool)
    score = np.where(labels, 0.9, 0.1)
    d = scores_of(score, score, score >= 0.5, labels)
    assert d["auc"] == 1.0
    assert d["precision"] == d["recall"] == d["f1"] == d["accuracy"] == 1.0


def test_warning_lead_counts_frames_from_the_alarm_onset_to_the_first_label():
    labels = np.array([0, 0, 0, 0, 1, 1, 1], bool)
    assert warning_lead(np.array([0, 0, 1, 1, 1, 1, 1], bool), labels) == 2
    assert warning_lead(np.array([1, 0, 0, 0, 0, 1, 1], bool), labels) == -1  # late
    assert warning_lead(np.array([1, 0, 0, 0, 0, 0, 0], bool), labels) is None
    assert warning_lead(np.zeros(7, bool), np.zeros(7, bool)) is None


def test_frames_are_read_in_numeric_order(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", [1, 2, 10, 11], [0, 0, 1, 1])
    seq = read_sequence(tmp_path / "s")
    assert seq.numbers.tolist() == [1, 2, 10, 11]
    assert [p.name for p in seq.paths] == ["frame_1.pgm", "frame_2.pgm", "frame_10.pgm",
                                           "frame_11.pgm"]


def test_a_label_count_that_does_not_match_the_frames_is_named(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", [1, 2, 3], [0, 1])
    with pytest.raises(DatasetError, match="2 labels but .* 3 frame_N.pgm"):
        open_collision(tmp_path)


def test_a_missing_labels_file_is_named(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", [1, 2, 3], [0, 0, 1])
    (tmp_path / "s" / "labels.txt").unlink()
    with pytest.raises(DatasetError, match="labels.txt"):
        open_collision(tmp_path)


def test_evaluation_resets_at_a_gap_and_writes_the_overall_metrics(tmp_path, write_sequence):
    numbers = list(range(1, 13)) + list(range(20, 32))
    labels = ([0] * 8 + [1] * 4) * 2
    write_sequence(tmp_path / "data" / "a", numbers, labels)
    write_sequence(tmp_path / "data" / "b", list(range(1, 13)), labels[:12], seed=5)
    rep = evaluate_collision(tmp_path / "data", fps=10.0)
    rep.write(tmp_path / "out")
    data = json.loads((tmp_path / "out" / "collision.json").read_text())
    assert set(data["sequences"]) == {"a", "b"}
    assert data["frames"]["a"]["resets_at"] == [12]
    assert data["frames"]["b"]["resets_at"] == []
    assert data["overall"]["frames"] == 36
    for key in ("auc", "precision", "recall", "f1", "accuracy"):
        assert key in data["overall"]
    assert 0.0 <= data["overall"]["auc"] <= 1.0
    assert (tmp_path / "out" / "collision_roc.png").is_file()


def test_real_pulp_himax(shared_data):
    rep = evaluate_collision(shared_data("pulp-himax-collision"))
    o = rep.overall
    assert o["frames"] == 116 and o["positives"] == 56
    assert set(rep.data["sequences"]) == {"test_2", "test_15"}
    assert 0.0 <= o["auc"] <= 1.0 and 0.0 <= o["accuracy"] <= 1.0
    # the contact clock ranks label-1 frames above label-0 frames on both real sequences (the
    # centre threat did not: AUC 0.31 and 0.22 before the clock)
    for name, d in rep.data["sequences"].items():
        assert d["auc"] > 0.5, name
    # the decision beats an alarm on every frame (F1 0.687 against 0.651)
    assert o["f1"] > o["f1_always_alarm"]


def test_the_always_alarm_baseline_is_reported_beside_the_decision():
    labels = np.array([0] * 6 + [1] * 4, bool)
    score = np.linspace(0, 1, 10)
    d = scores_of(score, score, labels.copy(), labels, centre_threat=score[::-1])
    # an alarm on every frame: precision 0.4, recall 1
    assert d["f1_always_alarm"] == pytest.approx(2 * 0.4 / 1.4)
    assert d["accuracy_always_alarm"] == pytest.approx(0.4)
    assert d["f1"] == 1.0
    assert d["auc"] == 1.0 and d["auc_centre_threat"] == 0.0  # each score ranked on its own


def test_the_contact_clock_is_the_score_and_the_centre_threat_is_kept(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", list(range(1, 16)), [0] * 10 + [1] * 5)
    rep = evaluate_collision(tmp_path / "s", fps=10.0)
    o = rep.overall
    assert o["f1_always_alarm"] == pytest.approx(2 * (5 / 15) / (1 + 5 / 15))
    frames = rep.data["frames"]["s"]
    assert len(frames["score"]) == len(frames["centre_threat"]) == 15
    assert rep.data["score"] == "contact-clock risk"
    assert "F1 always-alarm" in rep.text()


def test_the_elapsed_baseline_ranks_frames_by_their_position_in_each_sequence():
    labels = np.array([0, 0, 1, 1, 0, 1], bool)  # two sequences of 4 and 2 frames
    d = scores_of(np.zeros(6), np.zeros(6), np.zeros(6, bool), labels, lengths=[4, 2])
    # positions 0, .25, .5, .75 | 0, .5: the positives (.5, .75, .5) all rank above (0, .25, 0)
    assert d["auc_elapsed"] == 1.0
