"""The speed-ups keep the method: the same corners, the same cleared discs, the same best scale,
and what the pipeline carries between frames stays bounded on a long run."""

import cv2
import numpy as np
import pytest

from looming import Config, Pipeline
from looming.config import FeaturesConfig, ForegroundConfig
from looming.eval.bench import bookkeeping, synthetic_input
from looming.perception.features import Features, clear_discs
from looming.perception.foreground import Foreground
from looming.perception.proximity import match_scales, scales_of
from looming.sources.synthetic import ApproachScene, texture


def _frame(seed=0, shape=(180, 320)):
    return texture(shape, seed, blob_px=5.0)


@pytest.mark.parametrize("box", [(40, 30, 60, 50), (0, 0, 30, 40), (250, 120, 70, 60)],
                         ids=["inside", "top-left-corner", "bottom-right-corner"])
def test_corners_in_a_mask_are_the_full_frame_corners(box):
    grey = _frame()
    mask = np.zeros_like(grey)
    x, y, w, h = box
    mask[y : y + h, x : x + w] = 255
    cfg = FeaturesConfig()
    full = cv2.goodFeaturesToTrack(grey, cfg.max_corners, cfg.quality_level, cfg.min_distance_px,
                                   mask=mask, blockSize=cfg.block_size).reshape(-1, 2)
    got = Features(cfg).detect(grey, mask)
    assert got.shape[0] > 5
    np.testing.assert_array_equal(got, full)


def test_an_empty_mask_gives_no_corners():
    grey = _frame()
    assert Features(FeaturesConfig()).detect(grey, np.zeros_like(grey)).shape == (0, 2)


@pytest.mark.parametrize("radius", [1, 3, 5, 9])
def test_cleared_discs_are_the_circles_opencv_draws(radius):
    rng = np.random.default_rng(radius)
    pts = (rng.random((80, 2)) * [140, 100] - [10, 10]).astype(np.float32)  # some off the image
    want = np.full((80, 120), 255, np.uint8)
    for x, y in pts.astype(np.int32):
        cv2.circle(want, (int(x), int(y)), radius, 0, -1)
    got = np.full((80, 120), 255, np.uint8)
    clear_discs(got, pts, radius)
    np.testing.assert_array_equal(got, want)


def test_coarse_scale_search_finds_the_same_scale_as_the_full_search():
    base = _frame(3, (240, 320))
    cfg = Config().proximity
    scales = scales_of(cfg)
    for true_scale in (1.0, 1.25, 1.5, 1.8):
        grown = cv2.resize(base, None, fx=true_scale, fy=true_scale, interpolation=cv2.INTER_LINEAR)
        cy, cx = grown.shape[0] // 2, grown.shape[1] // 2
        curr = grown[cy - 120 : cy + 120, cx - 160 : cx + 160]
        box = (110, 70, 100, 100)
        centre = (160.0, 120.0)
        full = match_scales(base, curr, box, centre, scales, cfg.search_px, cfg.max_template_px)
        coarse = match_scales(base, curr, box, centre, scales, cfg.search_px,
                              cfg.max_template_px, coarse=True)
        assert full is not None and coarse is not None
        assert coarse[0] == full[0]
        assert coarse[1][coarse[0]] == full[1][full[0]]
        assert (coarse[1] > -1).sum() < len(scales)  # it did skip scales


SAMPLINGS = ("checkerboard", "rows", "columns", "grid")


@pytest.mark.parametrize("sampling", SAMPLINGS)
def test_small_frames_get_the_background_model_at_full_resolution(sampling):
    frames = [f for f, _ in ApproachScene(width=320, height=240, n_frames=12).frames()]
    fast_cfg = ForegroundConfig(model_sampling=sampling, model_width_px=320)
    a, b = Foreground(fast_cfg), Foreground(ForegroundConfig(model_sampling="all"))
    for f in frames:
        g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)
        np.testing.assert_array_equal(a.apply(g), b.apply(g))


def test_model_width_zero_always_models_every_pixel():
    fg = Foreground(ForegroundConfig(model_sampling="checkerboard", model_width_px=0))
    assert fg.sampling_for(1280) == "all"
    assert Foreground(ForegroundConfig(model_sampling="grid")).sampling_for(1280) == "grid"
    assert Foreground(ForegroundConfig(model_sampling="grid")).sampling_for(639) == "all"


def _moving_square(n=12, shape=(360, 640), odd_width=False):
    """A static textured background and a bright textured square that moves right 6 px a frame."""
    h, w = shape[0], shape[1] + (1 if odd_width else 0)
    bg = texture((h, w), 3, blob_px=6.0)
    sq = np.clip(texture((80, 80), 4, blob_px=4.0).astype(np.int16) + 60, 0, 255).astype(np.uint8)
    out = []
    for k in range(n):
        f = bg.copy()
        x = 200 + 6 * k
        f[140:220, x : x + 80] = sq
        out.append((f, (x, 140, 80, 80)))
    return out


@pytest.mark.parametrize("odd_width", [False, True], ids=["640", "641"])
@pytest.mark.parametrize("sampling", SAMPLINGS)
def test_a_sampled_model_finds_what_the_full_model_finds(sampling, odd_width):
    frames = _moving_square(odd_width=odd_width)
    full = Foreground(ForegroundConfig(model_sampling="all"))
    fast = Foreground(ForegroundConfig(model_sampling=sampling, model_width_px=320))
    for f, _ in frames:
        m_full, m_fast = full.apply(f), fast.apply(f)
    f, box = frames[-1]
    assert m_fast.shape == f.shape and fast.raw.shape == f.shape
    assert set(np.unique(m_fast)) <= {0, 255}
    x, y, w, h = box
    inside_full = (m_full[y : y + h, x : x + w] > 0).mean()
    inside_fast = (m_fast[y : y + h, x : x + w] > 0).mean()
    assert inside_full > 0.5  # the moving square is foreground for the full model
    assert inside_fast > 0.8 * inside_full
    union = np.count_nonzero((m_full > 0) | (m_fast > 0))
    inter = np.count_nonzero((m_full > 0) & (m_fast > 0))
    assert inter / union > 0.7


def test_what_the_pipeline_carries_stays_bounded_on_a_long_run():
    data = synthetic_input((160, 96), n_frames=45, fps=30.0)
    pipe = Pipeline()
    sizes = []
    for image, t_s, i in data.stream(1500):
        pipe.process(image, t_s, i)
        if i % 100 == 99:
            sizes.append(bookkeeping(pipe))
    horizon = int(pipe.config.proximity.baseline_s * data.fps) + 3
    for s in sizes:
        assert s["track_history_frames"] <= horizon
        assert s["proximity_history_frames"] <= horizon
        assert s["carried_points"] <= pipe.config.features.max_corners
    assert sizes[-1]["track_history_frames"] == sizes[0]["track_history_frames"]
    assert sizes[-1]["next_point_id"] < 2**62  # int64 ids cannot overflow in any flight


@pytest.mark.parametrize("thickness", [-1, 1], ids=["filled", "outline"])
def test_painted_circles_on_a_colour_image_match_opencv(thickness):
    from looming.raster import paint_circles

    rng = np.random.default_rng(7)
    pts = (rng.random((30, 2)) * [100, 70]).astype(np.float32)
    want = np.zeros((70, 100, 3), np.uint8)
    for x, y in pts.astype(np.int32):
        cv2.circle(want, (int(x), int(y)), 3, (0, 200, 255), thickness)
    got = np.zeros((70, 100, 3), np.uint8)
    paint_circles(got, pts, 3, (0, 200, 255), thickness=thickness)
    np.testing.assert_array_equal(got, want)


def test_contour_areas_are_opencvs():
    from looming.perception.foreground import contour_areas

    rng = np.random.default_rng(0)
    for k in range(20):
        mask = (rng.random((120, 160)) > rng.uniform(0.6, 0.99)).astype(np.uint8) * 255
        if k % 2:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        assert len(contours) > 0
        expected = np.array([cv2.contourArea(c) for c in contours])
        np.testing.assert_array_equal(contour_areas(contours), expected)
    assert contour_areas([]).shape == (0,)


def test_gain_compensation_uses_each_frames_mean_once_and_right():
    from looming.config import TrackingConfig
    from looming.perception.tracking import Tracking, match_gain

    a = _frame(1)
    b = cv2.convertScaleAbs(a, alpha=1.2)  # exposure up by 20%
    pts = cv2.goodFeaturesToTrack(a, 50, 0.05, 5).reshape(-1, 2)
    tr = Tracking(TrackingConfig())
    ok, nxt = tr.track(a, b, pts)
    assert ok.mean() > 0.9 and np.abs(nxt[ok] - pts[ok]).max() < 0.5
    # the cached mean of b is b's: the next call gives what a fresh stage gives
    c = cv2.convertScaleAbs(a, alpha=0.9)
    ok2, nxt2 = tr.track(b, c, pts)
    ok3, nxt3 = Tracking(TrackingConfig()).track(b, c, pts)
    np.testing.assert_array_equal(ok2, ok3)
    np.testing.assert_array_equal(nxt2, nxt3)
    np.testing.assert_array_equal(match_gain(a, b), match_gain(a, b, float(a.mean()), float(b.mean())))
