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
    rep = evaluate_collision(tmp_path / "data", fps=10.0, gap="reset")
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


def test_several_dataset_folders_are_pooled_and_named_dataset_slash_sequence(tmp_path,
                                                                             write_sequence):
    write_sequence(tmp_path / "ds1" / "a", list(range(1, 13)), [0] * 8 + [1] * 4)
    write_sequence(tmp_path / "ds2" / "a", list(range(1, 11)), [0] * 10, seed=3)
    write_sequence(tmp_path / "one", list(range(1, 9)), [0] * 6 + [1] * 2, seed=7)
    rep = evaluate_collision([tmp_path / "ds1", tmp_path / "ds2", tmp_path / "one"], fps=10.0,
                             clear_s=0.2, onsets=False)
    assert list(rep.data["sequences"]) == ["ds1/a", "ds2/a", "one"]
    o = rep.overall
    assert o["frames"] == 30 and o["events"] == 2
    seqs = rep.data["sequences"]
    # clear frames: label 0 more than 0.2 s (2 frames) before contact (frames 1-6 of ds1/a,
    # contact at 9; 1-4 of one, contact at 7), all of the ride
    assert seqs["ds1/a"]["clear_frames"] == 6 and seqs["ds2/a"]["clear_frames"] == 10
    assert seqs["one"]["clear_frames"] == 4
    assert o["clear_frames"] == 20
    assert o["false_alarm_frames"] == sum(d["false_alarm_frames"] for d in seqs.values())
    for key in ("events", "warned", "lead_s_median", "false_alarm_rate"):
        assert key in o and all(key in d for d in seqs.values())
    assert "ds1/a" in rep.text() and "What a pilot needs" in rep.text()


def test_a_sequence_given_twice_is_refused(tmp_path, write_sequence):
    write_sequence(tmp_path / "ds" / "a", [1, 2, 3], [0, 0, 1])
    with pytest.raises(DatasetError, match="given twice"):
        evaluate_collision([tmp_path / "ds", tmp_path / "ds"])


def test_bad_gap_and_clear_window_are_one_sentence(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", [1, 2, 3], [0, 0, 1])
    with pytest.raises(DatasetError, match="--gap must be one of reset, carry"):
        evaluate_collision(tmp_path / "s", gap="skip")
    with pytest.raises(DatasetError, match="--clear-s"):
        evaluate_collision(tmp_path / "s", clear_s=-1.0)


def test_carry_keeps_the_state_across_a_gap(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", list(range(1, 11)) + list(range(15, 21)), [0] * 12 + [1] * 4)
    reset = evaluate_collision(tmp_path / "s", gap="reset", onsets=False)
    carry = evaluate_collision(tmp_path / "s", gap="carry", onsets=False)
    assert reset.data["frames"]["s"]["resets_at"] == [10]
    assert carry.data["frames"]["s"]["resets_at"] == []
    assert reset.data["gap"] == "reset" and carry.data["gap"] == "carry"
    assert reset.data["sequences"]["s"]["gaps"] == 1
    assert evaluate_collision(tmp_path / "s", onsets=False).data["gap"] == "carry"  # default


def test_every_alarm_onset_gets_a_picture_and_each_sequence_a_contact_sheet(tmp_path,
                                                                           write_sequence):
    import cv2

    write_sequence(tmp_path / "ds" / "a", list(range(1, 31)), [0] * 20 + [1] * 10)
    write_sequence(tmp_path / "ds" / "b", list(range(1, 31)), [0] * 20 + [1] * 10, seed=4)
    rep = evaluate_collision(tmp_path / "ds", fps=10.0)
    onsets = rep.data["onsets"]
    alarms = {name: np.array(f["alarm"], bool) for name, f in rep.data["frames"].items()}
    # the growing object makes the pipeline alarm: the test needs onsets to check
    assert sum(len(v) for v in onsets.values()) >= 1
    for name, alarm in alarms.items():
        starts = np.flatnonzero(alarm & ~np.concatenate(([False], alarm[:-1])))
        frames = np.array(rep.data["frames"][name]["frame"])
        assert [o["frame"] for o in onsets[name]] == frames[starts].tolist()
        assert rep.data["sequences"][name]["onsets"] == len(starts)
    # a stale picture from an earlier run is removed
    (tmp_path / "out" / "onsets").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "out" / "onsets" / "a_frame_00099.png"), np.zeros((4, 4), np.uint8))
    written = rep.write(tmp_path / "out")
    folder = tmp_path / "out" / "onsets"
    assert folder in written
    expected = {f"{name}_frame_{o['frame']:05d}.png" for name, v in onsets.items() for o in v}
    expected |= {f"{name}_sheet.png" for name, v in onsets.items() if v}
    assert {p.name for p in folder.iterdir()} == expected
    for name, v in onsets.items():
        for o in v:
            img = cv2.imread(str(folder / f"{name}_frame_{o['frame']:05d}.png"))
            assert img.shape[1] == 128 and img.shape[0] > 96  # the frame plus its caption
            # an onset names its cause, and a box it names lies in the frame
            assert o["cause"] != "none"
            for box in o["boxes"]:
                x, y, w, h = box["bbox"]
                assert 0 <= x < 128 and 0 <= y < 96 and box["centre_share"] >= 0.5
    md = (tmp_path / "out" / "collision.md").read_text()
    assert all(f"onsets/{name}_sheet.png" in md for name, v in onsets.items() if v)


def test_no_onsets_writes_no_pictures(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", list(range(1, 31)), [0] * 20 + [1] * 10)
    rep = evaluate_collision(tmp_path / "s", onsets=False)
    rep.write(tmp_path / "out")
    assert not (tmp_path / "out" / "onsets").exists()
    # the onsets and their causes are still in the JSON
    assert len(rep.data["onsets"]["s"]) == rep.data["sequences"]["s"]["onsets"] >= 1
    assert all(o["cause"] != "none" for o in rep.data["onsets"]["s"])


def test_real_data_pooled_layout_and_clear_frames(shared_data):
    """The pooled sets' approaches, gaps and clear frames (labels only: the pipeline's run on real
    data is test_real_pulp_himax's, and scripts/issue11_check.py's)."""
    from looming.eval.collision import open_collisions
    from looming.eval.pilot import pool, sequence_metrics

    roots = [shared_data("dronet-zurich-bicycle"), shared_data("pulp-himax-collision")]
    seqs = {s.name: s for s in open_collisions(roots)}
    assert sum(len(s.paths) for s in seqs.values()) == 849 + 116
    metrics = {name: sequence_metrics(np.zeros(len(s.labels), bool), s.labels, s.numbers, 10.0, 3.0)
               for name, s in seqs.items()}
    # three bicycle approaches, two PULP ones; GOPR0200 is a ride without a collision
    assert pool(list(metrics.values()), 10.0)["events"] == 5
    assert metrics["dronet-zurich-bicycle/GOPR0200"]["events"] == 0
    assert metrics["dronet-zurich-bicycle/GOPR0200"]["clear_frames"] == 110
    # each approach sequence of the bicycle set has one gap, right after its first label 1
    for name, contact in (("DSCN2571", 181), ("GOPR0255", 265), ("GOPR0366", 175)):
        s = seqs[f"dronet-zurich-bicycle/{name}"]
        gaps = np.flatnonzero(np.diff(s.numbers) != 1)
        assert s.numbers[gaps].tolist() == [contact]
        assert metrics[s.name]["contact_frame"] == contact
    assert pool(list(metrics.values()), 10.0)["clear_frames"] == 645


def test_the_cli_pools_several_folders_with_its_options(tmp_path, write_sequence, capsys):
    from looming._cli.main import main

    write_sequence(tmp_path / "ds1" / "a", list(range(1, 13)), [0] * 8 + [1] * 4)
    write_sequence(tmp_path / "ds2" / "b", list(range(1, 11)), [0] * 10, seed=3)
    out = tmp_path / "out"
    assert main(["eval", "collision", str(tmp_path / "ds1"), str(tmp_path / "ds2"), "--fps", "5",
                 "--clear-s", "1", "--gap", "reset", "--no-onsets", "--out", str(out),
                 "--no-progress"]) == 0
    data = json.loads((out / "collision.json").read_text())
    assert list(data["sequences"]) == ["ds1/a", "ds2/b"]
    assert (data["fps"], data["clear_s"], data["gap"]) == (5.0, 1.0, "reset")
    # contact at frame 9, 5 fps, 1 s: frames 1-3 are clear
    assert data["sequences"]["ds1/a"]["clear_frames"] == 3
    assert "What a pilot needs (5 fps" in capsys.readouterr().out
    assert not (out / "onsets").exists()


def test_a_report_read_for_its_data_only_closes_its_figures(tmp_path):
    import matplotlib.pyplot as plt

    from looming.eval.common import Report, new_figure

    open_before = len(plt.get_fignums())
    reports = []
    for k in range(3):  # as issue11_check --stress builds one report per copy, writes none
        rep = Report("collision", "Collision")
        fig, _ = new_figure()
        rep.plot(f"p{k}.png", fig)
        reports.append(rep)
    assert len(plt.get_fignums()) == open_before + 3
    for rep in reports:
        rep.close()
    assert len(plt.get_fignums()) == open_before and all(not r.plots for r in reports)
