import cv2
import numpy as np
import pytest

from looming.config import ForegroundConfig
from looming.errors import ConfigError
from looming.perception.foreground import Foreground, filter_contours, roi_rect
from looming.sources.synthetic import texture


def test_contour_filter_drops_small_blobs_and_fills_large_rings():
    mask = np.zeros((100, 100), np.uint8)
    cv2.rectangle(mask, (5, 5), (7, 7), 255, -1)            # 9 px blob: < 1% of 10000
    cv2.circle(mask, (60, 60), 20, 255, 2)                  # a ring: its contour encloses ~1250 px
    out = filter_contours(mask, min_area_px=0.01 * mask.size)
    assert out[6, 6] == 0, "small blob must be dropped"
    assert out[60, 60] == 255, "the inside of a large contour must be filled"
    assert out[60, 41] == 255


def test_contour_filter_keeps_only_original_pixels_when_not_filling():
    mask = np.zeros((100, 100), np.uint8)
    cv2.circle(mask, (50, 50), 20, 255, 2)
    out = filter_contours(mask, 10, fill=False)
    assert out[50, 50] == 0 and out[50, 30] == 255


def test_roi_rect_and_empty_roi_error():
    assert roi_rect((360, 640), [0.0, 0.5, 1.0, 0.5]) == (0, 180, 640, 180)
    with pytest.raises(ConfigError):
        roi_rect((360, 640), [0.5, 0.5, 0.0, 0.5])


@pytest.mark.parametrize("method", ["mog", "mog2"])
def test_moving_square_is_foreground_static_background_is_not(method):
    bg = texture((120, 160), seed=0, contrast=0.3)
    patch = texture((40, 30), seed=1, blob_px=4)
    fg = Foreground(ForegroundConfig(method=method))
    for i in range(30):
        frame = bg.copy()
        x = 20 + 3 * i
        frame[40:80, x : x + 30] = patch
        mask = fg.apply(frame)
    assert mask[60, x + 15] == 255, "the moving square must be foreground"
    assert mask[10:30, :].max() == 0, "the static background must not be foreground"


def test_roi_masks_everything_outside():
    cfg = ForegroundConfig(roi=[0.0, 0.0, 0.5, 1.0])
    fg = Foreground(cfg)
    for i in range(10):
        frame = np.full((100, 100), 30 if i < 9 else 220, np.uint8)  # all changes at the end
        mask = fg.apply(frame)
    assert mask[:, 50:].max() == 0
    assert mask[:, :50].max() == 255


def test_unknown_method_is_rejected_with_the_valid_names():
    with pytest.raises(ConfigError, match="mog, mog2"):
        Foreground(ForegroundConfig(method="knn"))
