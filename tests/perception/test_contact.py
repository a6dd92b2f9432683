import math

import pytest

from looming.perception.contact import MIN_FRAMES, ContactWatch
from looming.types import Obstacle


def _ob(ttc_s=math.inf, approaching=True, on_course=True, kind="points", scale=1.2):
    return Obstacle(bbox_px=(0, 0, 10, 10), centre_px=(5.0, 5.0), n_points=5, scale=scale,
                    approaching=approaching, ttc_s=ttc_s, on_course=on_course, kind=kind)


def _primed(ttc_s: float, window_s: float = 0.5) -> ContactWatch:
    """A watch that saw MIN_FRAMES frames (0.0, 0.1, ...) predicting contact at ``ttc_s``."""
    w = ContactWatch(window_s)
    for k in range(MIN_FRAMES):
        w.update(0.1 * k, [_ob(ttc_s - 0.1 * k)])
    return w


def test_the_prediction_is_the_median_of_the_window():
    w = ContactWatch(window_s=0.5)
    assert w.update(0.0, [_ob(3.0)]) is None  # fewer than MIN_FRAMES frames: no contact yet
    w.update(0.1, [_ob(2.0)])
    assert w.update(0.2, [_ob(10.0)]) == pytest.approx(3.0)  # median of 3.0, 2.1, 10.2
    # the predictions made at 0.0 and 0.1 have left the window at 0.65: two frames remain,
    # too few for a new contact time, so the last one stands
    assert w.update(0.65, [_ob(1.0)]) == pytest.approx(3.0)
    assert w.update(0.7, [_ob(1.0)]) == pytest.approx(1.7)  # median of 10.2, 1.65, 1.7


def test_one_frame_s_glitch_makes_no_contact():
    w = ContactWatch(window_s=0.5)
    w.update(0.0, [_ob(0.4), _ob(0.5), _ob(0.6)])  # three predictions from one frame
    assert w.contact_s is None
    assert w.risk(0.0, 2.0) == 0.0


def test_obstacles_off_the_course_predict_nothing():
    w = ContactWatch(window_s=1.0)
    for t in (0.0, 0.1, 0.2):
        assert w.update(t, [_ob(0.5, on_course=False)]) is None
    assert w.risk(0.2, 2.0) == 0.0


def test_the_last_prediction_stands_and_the_risk_rises_without_measurements():
    w = _primed(4.0)
    assert w.contact_s == pytest.approx(4.0)
    risks = []
    for t in (2.0, 4.0, 5.0):
        assert w.update(t, []) == pytest.approx(4.0)
        risks.append(w.risk(t, 2.0))
    assert risks == pytest.approx([0.5, 1.0, 1.0])


def test_the_window_ahead_seen_not_growing_clears_the_way():
    w = _primed(1.0)
    assert w.risk(0.2, 2.0) == pytest.approx(2 / 2.8)
    for t in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8):
        w.update(t, [_ob(approaching=False, kind="ahead", scale=1.0)])
    assert w.contact_s == math.inf
    assert w.risk(0.8, 2.0) == 0.0
    # a window ahead that could not be matched (scale nan) says nothing
    w = _primed(1.0)
    w.update(0.3, [_ob(approaching=False, kind="ahead", scale=math.nan)])
    assert w.contact_s == pytest.approx(1.0)
