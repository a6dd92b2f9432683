"""The pilot's metrics on small label/alarm sequences whose answers are known by hand."""

import math

import numpy as np
import pytest

from looming.eval.pilot import clear_frames, lead, onsets, pool, sequence_metrics


def b(s: str) -> np.ndarray:
    """'0011' -> bool array."""
    return np.array([c == "1" for c in s], bool)


LABELS = b("0000000000" "00000" "11111")  # contact at index 15
NUMBERS = np.arange(1, 21)  # frame numbers 1..20


def test_onsets_are_the_frames_where_the_alarm_turns_on():
    assert onsets(b("1100111010")).tolist() == [0, 4, 8]
    assert onsets(b("0000")).tolist() == []


@pytest.mark.parametrize(("alarm", "lead_frames", "warned", "late"), [
    ("00000000000011111111", 3, 1, 0),  # on 3 frames before contact, still on at contact
    ("00000000000000011111", 0, 1, 0),  # comes on at the contact frame itself: lead 0
    ("00000000001111000000", None, 0, 0),  # on before, but off again by contact: missed
    ("00000000001100000111", -2, 0, 1),  # off at contact, re-fires 2 frames after: late
    ("00000000000000000000", None, 0, 0),  # never
], ids=["early", "at-contact", "off-by-contact", "late", "never"])
def test_warned_and_lead_in_frames_and_seconds(alarm, lead_frames, warned, late):
    d = sequence_metrics(b(alarm), LABELS, NUMBERS, fps=10.0, clear_s=0.5)
    assert d["events"] == 1 and d["contact_frame"] == 16
    assert d["lead_frames"] == lead_frames
    assert d["warned"] == warned and d["late"] == late
    assert d["missed"] == int(lead_frames is None)
    if lead_frames is None:
        assert d["lead_s"] is None
    else:
        assert d["lead_s"] == pytest.approx(lead_frames / 10.0)


def test_the_lead_in_seconds_follows_the_frame_rate_and_the_frame_numbers():
    alarm = b("00000000000011111111")
    assert sequence_metrics(alarm, LABELS, NUMBERS, 5.0, 0.5)["lead_s"] == pytest.approx(0.6)
    # frames left out between the onset and contact: the lead counts the frame numbers
    numbers = np.concatenate([np.arange(1, 14), np.arange(20, 27)])  # a gap of 6 after 13
    d = sequence_metrics(alarm, LABELS, numbers, 10.0, 0.5)
    assert d["contact_frame"] == 22 and d["lead_frames"] == 22 - 13
    assert d["lead_s"] == pytest.approx(0.9)


def test_clear_frames_lie_more_than_the_clear_window_before_contact():
    # contact at frame 16; at 10 fps, clear_s = 0.5: frames more than 5 frames before, 1..10
    clear = clear_frames(LABELS, NUMBERS, 10.0, 0.5)
    assert np.flatnonzero(clear).tolist() == list(range(10))
    # exactly clear_s before (frame 11, 0.5 s) is not clear
    assert not clear[10]
    # a longer window at a higher rate: 0.5 s at 20 fps is 10 frames: frames 1..5
    assert np.flatnonzero(clear_frames(LABELS, NUMBERS, 20.0, 0.5)).tolist() == list(range(5))
    # no label 1: every frame is clear; label 1 frames and label 0 after contact never are
    assert clear_frames(b("0000"), np.arange(4), 10.0, 3.0).all()
    assert not clear_frames(b("0000000000001101"), np.arange(16), 10.0, 0.0)[12:].any()


def test_the_false_alarm_rate_counts_alarm_frames_among_clear_frames():
    alarm = b("01100000111111111111")  # 2 clear frames on (1, 2); 8-9 on too, onset 8
    d = sequence_metrics(alarm, LABELS, NUMBERS, 10.0, 0.5)
    assert d["clear_frames"] == 10
    assert d["false_alarm_frames"] == 4  # frames 1, 2, 8, 9
    assert d["false_alarm_rate"] == pytest.approx(0.4)
    assert d["onsets"] == 2 and d["false_onsets"] == 2
    assert d["false_onsets_per_min"] == pytest.approx(2 / (1.0 / 60.0))  # 10 clear frames = 1 s
    # the warning came on at frame 9 (index 8), a clear frame: lead 7 frames, flagged
    assert d["warned"] == 1 and d["lead_frames"] == 7 and d["warning_onset_clear"] is True
    d = sequence_metrics(b("00000000000011111111"), LABELS, NUMBERS, 10.0, 0.5)
    assert d["warning_onset_clear"] is False and d["false_alarm_rate"] == 0.0


def test_a_ride_without_labels_is_no_event_and_all_clear():
    d = sequence_metrics(b("0011000000"), b("0000000000"), np.arange(10), 10.0, 3.0)
    assert d["events"] == d["warned"] == 0
    assert d["lead_frames"] is None and d["contact_frame"] is None
    assert d["false_alarm_rate"] == pytest.approx(0.2) and d["false_onsets"] == 1


def test_pooled_counts_events_and_the_median_lead_counts_misses_as_minus_infinity():
    seqs = [
        sequence_metrics(b("00000000000011111111"), LABELS, NUMBERS, 10.0, 0.5),  # +0.3 s
        sequence_metrics(b("00000000000000001111"), LABELS, NUMBERS, 10.0, 0.5),  # late -0.1 s
        sequence_metrics(b("00000000000000000000"), LABELS, NUMBERS, 10.0, 0.5),  # missed
        sequence_metrics(b("01000000000000000000"), b("0" * 20), NUMBERS, 10.0, 0.5),  # ride
    ]
    p = pool(seqs, 10.0)
    assert (p["events"], p["warned"], p["late"], p["missed"]) == (3, 1, 1, 1)
    assert p["warned_onset_clear"] == 0
    early = sequence_metrics(b("00001111111111111111"), LABELS, NUMBERS, 10.0, 0.5)
    assert pool([early, seqs[0]], 10.0)["warned_onset_clear"] == 1
    # leads 0.3, -0.1, -inf: the median is the late one
    assert p["lead_s_median"] == pytest.approx(-0.1)
    assert p["lead_s_median_warned"] == pytest.approx(0.3)
    # clear frames: 10 + 10 + 10 + 20; one alarm frame, in the ride
    assert p["clear_frames"] == 50 and p["false_alarm_frames"] == 1
    assert p["false_alarm_rate"] == pytest.approx(0.02)
    # two misses of three: the median is minus infinity, reported as None
    p = pool([seqs[0], seqs[2], seqs[2]], 10.0)
    assert p["lead_s_median"] is None and p["lead_s_min"] is None
    assert not math.isnan(p["lead_s_median_warned"])


def test_lead_matches_the_frame_order_lead_when_there_is_no_gap():
    labels = b("0000111")
    assert lead(b("0011111"), labels, np.arange(7)) == 2
    assert lead(b("1000011"), labels, np.arange(7)) == -1
    assert lead(b("0011111"), b("0000000"), np.arange(7)) is None


def test_contact_at_the_first_frame_and_a_sequence_of_only_label_1():
    labels = b("1111")
    d = sequence_metrics(b("1111"), labels, np.arange(1, 5), 10.0, 3.0)
    assert d["warned"] == 1 and d["lead_frames"] == 0 and d["clear_frames"] == 0
    assert d["false_alarm_rate"] is None and d["warning_onset_clear"] is False
    d = sequence_metrics(b("0011"), labels, np.arange(1, 5), 10.0, 3.0)
    assert d["late"] == 1 and d["lead_frames"] == -2


def test_a_second_run_of_label_1_does_not_make_a_second_event():
    # test_2's labels turn 1, back to 0 and 1 again: one approach, its contact the first 1
    labels = b("000011100011")
    d = sequence_metrics(b("000000000011"), labels, np.arange(12), 10.0, 0.1)
    assert d["events"] == 1 and d["contact_frame"] == 4
    assert d["late"] == 1 and d["lead_frames"] == -6
    # label-0 frames after the contact are not clear: no false alarms there
    assert d["clear_frames"] == 3 and d["false_alarm_frames"] == 0
