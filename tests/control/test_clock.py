import math

import numpy as np
import pytest

from looming.config import Config
from looming.control.clock import ContactClock
from looming.types import ControlOutput, FrameResult, Obstacle, Threat

WIDTH = 300  # centre sector (width 0.4): x in [90, 210)


def _frame(t_s, obstacles=(), points=None):
    pts = np.empty((0, 2), np.float32) if points is None else np.asarray(points, np.float32)
    return FrameResult(
        frame=0, t_s=t_s, mask=None, points=pts, prev_points=pts.copy(),
        near=np.zeros(pts.shape[0], bool), features=pts.copy(), clusters=(),
        obstacles=tuple(obstacles), threat=Threat(), control=ControlOutput.hover(),
    )


def _approaching(x, ttc_s, w=60):
    return Obstacle(bbox_px=(x, 40, w, 60), centre_px=(x + w / 2, 70), n_points=10, scale=1.2,
                    score=0.9, approaching=True, ttc_s=ttc_s, threat=1.0)


def _centre_texture(n=20):
    return np.column_stack([np.linspace(100, 200, n), np.full(n, 80.0)])


def test_the_risk_rises_through_frames_without_measurements_and_is_full_at_contact():
    cfg = Config()
    cfg.decision.ttc_threat_s = 2.0  # tau
    clock = ContactClock(cfg)
    assert clock.update(_frame(0.0), WIDTH) == 0.0  # nothing predicted yet
    r0 = clock.update(_frame(1.0, [_approaching(120, 4.0)]), WIDTH)
    assert clock.contact_s == pytest.approx(5.0)
    assert r0 == pytest.approx(2.0 / (2.0 + 4.0))
    # the obstacle fills the view, nothing is tracked: the clock keeps running
    risks = [clock.update(_frame(t), WIDTH) for t in (2.0, 3.0, 4.0, 5.0, 6.0)]
    assert risks == sorted(risks) and risks[0] > r0
    assert risks[2] == pytest.approx(2.0 / 3.0)  # one second to go
    assert risks[3] == 1.0 and risks[4] == 1.0  # at and after the predicted contact


def test_the_predicted_contact_is_the_median_of_the_recent_predictions():
    clock = ContactClock(Config())
    clock.update(_frame(0.0, [_approaching(120, 3.0)]), WIDTH)  # contact at 3.0
    clock.update(_frame(0.1, [_approaching(120, 0.2)]), WIDTH)  # a noisy spike: 0.3
    clock.update(_frame(0.2, [_approaching(120, 2.9)]), WIDTH)  # 3.1
    assert clock.contact_s == pytest.approx(3.0)


def test_an_obstacle_beside_the_way_ahead_predicts_no_contact():
    clock = ContactClock(Config())
    assert clock.update(_frame(0.0, [_approaching(0, 0.5)]), WIDTH) == 0.0
    assert clock.contact_s is None


def test_a_visible_way_ahead_without_approach_clears_the_clock_after_memory_s():
    cfg = Config()
    cfg.risk.memory_s = 2.0
    clock = ContactClock(cfg)
    clock.update(_frame(0.0, [_approaching(120, 4.0)]), WIDTH)
    assert clock.update(_frame(1.0, points=_centre_texture()), WIDTH) > 0  # not yet memory_s
    assert clock.update(_frame(2.5, points=_centre_texture(4)), WIDTH) > 0  # too few points
    assert clock.update(_frame(2.6, points=_centre_texture()), WIDTH) == 0.0
    assert clock.contact_s is None
    clock.update(_frame(3.0, [_approaching(120, 1.0)]), WIDTH)
    clock.reset()
    assert clock.contact_s is None and clock.update(_frame(3.1), WIDTH) == 0.0


def test_the_risk_is_a_probability_like_number_for_any_time_to_contact():
    clock = ContactClock(Config())
    for k, ttc in enumerate((0.01, 1.0, 100.0, 1e6)):
        r = clock.update(_frame(k * 0.1, [_approaching(120, ttc)]), WIDTH)
        assert 0.0 <= r <= 1.0 and math.isfinite(r)
