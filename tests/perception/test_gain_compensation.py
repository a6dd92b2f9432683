import cv2
import numpy as np
import pytest

from looming.config import FeaturesConfig, TrackingConfig
from looming.perception.features import Features
from looming.perception.tracking import Tracking, match_gain
from looming.sources.synthetic import texture

SHIFT = (2.0, 1.0)


def _pair(gain):
    """A texture and the same texture shifted by SHIFT px with its brightness times ``gain``."""
    a = texture((160, 200), seed=4, contrast=0.6)
    m = np.float32([[1, 0, SHIFT[0]], [0, 1, SHIFT[1]]])
    b = cv2.warpAffine(a, m, (200, 160), borderMode=cv2.BORDER_REFLECT)
    return a, cv2.convertScaleAbs(b, alpha=gain)


def test_match_gain_scales_to_the_current_mean():
    a, b = _pair(1.3)
    assert abs(match_gain(a, b).mean() - b.mean()) < 1.0
    assert match_gain(a, a) is a


@pytest.mark.parametrize("gain", [0.7, 1.5])
def test_an_exposure_change_no_longer_breaks_the_tracks(gain):
    a, b = _pair(gain)
    pts = Features(FeaturesConfig()).detect(a)

    def track(on):
        ok, nxt = Tracking(TrackingConfig(gain_compensation=on)).track(a, b, pts)
        return ok, np.hypot(*(nxt - pts - SHIFT).T)

    ok_off, err_off = track(False)
    ok_on, err_on = track(True)
    # measured: without compensation 84-86% kept, median error 0.5-0.7 px; with it 100%, < 0.02
    assert ok_on.mean() == 1.0 and ok_on.mean() > ok_off.mean()
    assert np.median(err_on) < 0.1 < np.median(err_off[ok_off])
