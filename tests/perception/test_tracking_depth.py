import cv2
import numpy as np

from looming.config import DepthConfig, FeaturesConfig, TrackingConfig
from looming.perception.depth import Depth
from looming.perception.features import Features
from looming.perception.tracking import Tracking
from looming.sources.synthetic import texture


def _shift(img, dx, dy):
    m = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), borderMode=cv2.BORDER_REFLECT)


def test_known_shift_is_tracked_within_a_tenth_of_a_pixel():
    a = texture((240, 320), seed=3)
    b = _shift(a, 3.0, -2.0)
    pts = Features(FeaturesConfig(max_corners=200)).detect(a)
    assert len(pts) > 50
    ok, nxt = Tracking(TrackingConfig()).track(a, b, pts)
    inner = (pts[:, 0] > 20) & (pts[:, 0] < 300) & (pts[:, 1] > 20) & (pts[:, 1] < 220)
    d = nxt[ok & inner] - pts[ok & inner]
    assert (ok & inner).sum() > 0.9 * inner.sum()
    np.testing.assert_allclose(np.median(d, axis=0), [3.0, -2.0], atol=0.1)


def test_large_motion_needs_the_pyramid():
    a = texture((240, 320), seed=4, blob_px=10)
    b = _shift(a, 18.0, 0.0)
    pts = Features(FeaturesConfig(max_corners=200)).detect(a)
    ok0, n0 = Tracking(TrackingConfig(max_level=0)).track(a, b, pts)
    ok3, n3 = Tracking(TrackingConfig(max_level=3)).track(a, b, pts)
    good0 = (np.abs(n0[ok0] - pts[ok0] - [18, 0]).max(axis=1) < 1).sum()
    good3 = (np.abs(n3[ok3] - pts[ok3] - [18, 0]).max(axis=1) < 1).sum()
    assert good3 > 2 * max(good0, 1)


def test_forward_backward_check_rejects_points_whose_patch_changed():
    a = texture((240, 320), seed=5)
    b = a.copy()
    b[:, 160:] = texture((240, 160), seed=99)  # right half replaced: no true match there
    pts = Features(FeaturesConfig(max_corners=300)).detect(a)
    ok, _ = Tracking(TrackingConfig(fb_max_px=0.5)).track(a, b, pts)
    right = pts[:, 0] > 180
    left = pts[:, 0] < 140
    assert ok[left].mean() > 0.9
    assert ok[right].mean() < 0.5


def test_depth_bins_fast_points_as_near():
    prev = np.array([[0, 0], [10, 0], [20, 0], [30, 0]], np.float32)
    now = prev + np.array([[1, 0], [1, 0], [1, 0], [8, 0]], np.float32)
    near, speed = Depth(DepthConfig(near_ratio=2.0, min_flow_px_s=5.0)).classify(prev, now, 0.1)
    assert near.tolist() == [False, False, False, True]
    np.testing.assert_allclose(speed, [10, 10, 10, 80])


def test_depth_ignores_uniform_jitter_below_the_floor():
    prev = np.zeros((5, 2), np.float32)
    now = prev + np.array([[0.1, 0], [0.1, 0], [0.1, 0], [0.1, 0], [0.5, 0]], np.float32)
    near, _ = Depth(DepthConfig(near_ratio=2.0, min_flow_px_s=20.0)).classify(prev, now, 1 / 15)
    assert not near.any()
