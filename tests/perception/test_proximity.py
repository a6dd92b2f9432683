import math

import cv2
import numpy as np
import pytest

from looming.config import DecisionConfig, ProximityConfig
from looming.perception.base import FrameState
from looming.perception.depth import DepthResult
from looming.perception.proximity import (
    Proximity,
    TemplateMatcher,
    constellation_scale,
    match_scales,
    refine,
    rotation_growth,
    scales_of,
    similarity_fit,
)
from looming.perception.tracking import TrackingResult
from looming.sources.synthetic import texture
from looming.types import Attitude


def _zoom(img, s, c):
    m = np.float32([[s, 0, c[0] * (1 - s)], [0, s, c[1] * (1 - s)]])
    return cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), borderMode=cv2.BORDER_REFLECT)


def test_thesis_scales_are_1_1_to_1_9_in_nine_sizes_plus_unit():
    s = scales_of(ProximityConfig())
    np.testing.assert_allclose(s, [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9])
    s = scales_of(ProximityConfig(include_unit_scale=False))
    assert len(s) == 9 and s[0] == pytest.approx(1.1)


@pytest.mark.parametrize("true_scale", [1.0, 1.1, 1.3, 1.6])
@pytest.mark.parametrize("centre", [(160, 120), (90, 80)], ids=["on-axis", "off-axis"])
def test_template_matching_finds_the_growth_and_time_to_contact(true_scale, centre):
    base = cv2.resize(texture((60, 80), seed=7, blob_px=3), (320, 240))
    grown = _zoom(base, true_scale, (160, 120))
    prox = TemplateMatcher(ProximityConfig(baseline_s=0.5))
    prox.push(base, 0.0)
    prox.push(grown, 0.5)
    bx, by = centre
    box = (bx - 30, by - 30, 60, 60)
    shift = (bx - (160 + (bx - 160) / true_scale), by - (120 + (by - 120) / true_scale))
    m = prox.match(box, shift)
    assert m.scale == pytest.approx(true_scale, abs=0.03)
    assert m.score > 0.8
    if true_scale > 1:
        assert m.ttc_s == pytest.approx(0.5 / (true_scale - 1), rel=0.3)
    else:
        assert math.isinf(m.ttc_s)


def test_no_baseline_frame_means_no_match():
    prox = TemplateMatcher(ProximityConfig())
    prox.push(np.zeros((100, 100), np.uint8), 0.0)
    assert math.isnan(prox.match((10, 10, 30, 30)).scale)


def test_flat_window_is_not_matched():
    prox = TemplateMatcher(ProximityConfig())
    flat = np.full((100, 100), 90, np.uint8)
    prox.push(flat, 0.0)
    prox.push(flat, 0.3)
    assert math.isnan(prox.match((20, 20, 40, 40)).scale)


def test_baseline_is_the_frame_closest_to_baseline_s_ago():
    prox = TemplateMatcher(ProximityConfig(baseline_s=0.3))
    for i in range(20):
        prox.push(np.full((10, 10), i, np.uint8), i / 15)
    t, img = prox.baseline()
    assert t == pytest.approx(14 / 15)  # 19/15 - 0.3 = 0.967 -> frame 14 (0.933) or 15 (1.0)
    assert len(prox._history) <= 7       # memory stays bounded


def test_constellation_scale_is_exact_for_scaled_points():
    rng = np.random.default_rng(1)
    then = rng.uniform(0, 100, (30, 2)).astype(np.float32)
    now = (then - 50) * 1.25 + [60, 40]
    s, n = constellation_scale(then, now.astype(np.float32), min_pair_px=5)
    assert s == pytest.approx(1.25, abs=1e-4) and n > 300


def test_constellation_scale_ignores_close_pairs_and_handles_too_few_points():
    assert math.isnan(constellation_scale(np.zeros((1, 2)), np.zeros((1, 2)), 5)[0])
    pts = np.array([[0, 0], [1, 0]], np.float32)
    assert constellation_scale(pts, pts * 3, min_pair_px=5)[1] == 0


def test_refine_interpolates_between_samples():
    scales = np.array([1.0, 1.1, 1.2])
    assert refine(scales, np.array([0.5, 0.9, 0.9]), 1) == pytest.approx(1.15)
    assert refine(scales, np.array([0.5, 0.9, 0.5]), 1) == pytest.approx(1.1)
    assert refine(scales, np.array([0.9, 0.5, 0.4]), 0) == 1.0


def _slid(blob_px, dx_px):
    """A scene and the same scene slid sideways by ``dx_px`` (a turn, no approach)."""
    base = cv2.resize(texture((60, 80), seed=7, blob_px=blob_px), (320, 240))
    m = np.float32([[1, 0, dx_px], [0, 1, 0]])
    return base, cv2.warpAffine(base, m, (320, 240), borderMode=cv2.BORDER_REFLECT)


def _match_slid(check, blob_px, dx_px):
    base, slid = _slid(blob_px, dx_px)
    prox = TemplateMatcher(ProximityConfig(scale_check=check))
    prox.push(base, 0.0)
    prox.push(slid, 0.3)
    # the window fills the frame, so at scale 1.0 its baseline region (window + search margin,
    # displaced by the slide) falls off the frame; only the larger scales, whose regions are
    # smaller, can be scored (PULP test_15 frame 3)
    return prox.match((10, 10, 300, 220), (float(dx_px), 0.0))


@pytest.mark.parametrize("blob_px,dx_px", [(8, 24), (8, 40), (16, 60)])
def test_a_frame_filling_window_that_slides_sideways_is_not_growth(blob_px, dx_px):
    m = _match_slid("off", blob_px, dx_px)
    assert m.scale >= 1.1 and m.score >= 0.2  # without the check a larger scale wins
    assert math.isnan(_match_slid("peak", blob_px, dx_px).scale)
    assert math.isnan(_match_slid("unit", blob_px, dx_px).scale)


@pytest.mark.parametrize("dx_px", [24, 40])
def test_unit_check_also_rejects_a_smooth_slide_that_peaks_above_the_smallest_scored(dx_px):
    # a smooth scene correlates almost as well at every scale, so the best can be one step above
    # the smallest scored scale (which "peak" accepts); "unit" compares nothing without 1.0
    assert _match_slid("off", 16, dx_px).scale > 1.1
    assert math.isnan(_match_slid("unit", 16, dx_px).scale)


@pytest.mark.parametrize("check", ["peak", "unit"])
@pytest.mark.parametrize("true_scale", [1.0, 1.3])
def test_the_scale_checks_keep_real_growth(check, true_scale):
    base = cv2.resize(texture((60, 80), seed=7, blob_px=3), (320, 240))
    prox = TemplateMatcher(ProximityConfig(scale_check=check))
    prox.push(base, 0.0)
    prox.push(_zoom(base, true_scale, (160, 120)), 0.3)
    m = prox.match((110, 70, 100, 100))
    assert m.scale == pytest.approx(true_scale, abs=0.03) and m.score > 0.8


def test_similarity_fit_finds_a_rigid_approach_and_all_its_points():
    rng = np.random.default_rng(3)
    then = rng.uniform(0, 120, (40, 2)).astype(np.float32)
    a = np.radians(4.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    now = ((then - 60) @ rot.T * 1.25 + [70, 55] + rng.normal(0, 0.3, then.shape)).astype(np.float32)
    scale, agree = similarity_fit(then, now, tol_px=2.0)
    assert scale == pytest.approx(1.25, abs=0.01) and agree == 1.0


def test_two_depth_layers_parting_look_like_growth_but_follow_no_similarity():
    # a far cluster that stays and a near one that slides away from it (parallax, PULP test_15
    # frame 10): the pairwise distances grow, but no one similarity moves both
    rng = np.random.default_rng(4)
    far = rng.uniform([0, 0], [40, 40], (20, 2))
    near = rng.uniform([100, 0], [140, 40], (12, 2))
    then = np.vstack([far, near]).astype(np.float32)
    now = np.vstack([far, near + [30, 0]]).astype(np.float32)
    assert constellation_scale(then, now, min_pair_px=8)[0] > 1.1
    assert similarity_fit(then, now, tol_px=2.0)[1] < 0.75


def test_mismatched_tracks_follow_no_similarity():
    rng = np.random.default_rng(5)
    then = rng.uniform(0, 100, (30, 2)).astype(np.float32)
    now = rng.uniform(0, 100, (30, 2)).astype(np.float32)
    assert similarity_fit(then, now, tol_px=2.0)[1] < 0.3
    assert math.isnan(similarity_fit(then[:2], now[:2], tol_px=2.0)[0])


def _match_slid_cropped(blob_px, dx_px):
    base, slid = _slid(blob_px, dx_px)
    prox = TemplateMatcher(ProximityConfig(crop_at_edges=True))
    prox.push(base, 0.0)
    prox.push(slid, 0.3)
    return prox.match((10, 10, 300, 220), (float(dx_px), 0.0))


@pytest.mark.parametrize("blob_px,dx_px", [(8, 24), (8, 40), (16, 60), (16, 24)])
def test_cropping_at_the_edges_scores_the_unit_scale_of_a_sideways_slide(blob_px, dx_px):
    m = _match_slid_cropped(blob_px, dx_px)
    assert m.scale == pytest.approx(1.0, abs=0.05)  # no growth: the scene only slid
    assert m.score > 0.8


@pytest.mark.parametrize("true_scale", [1.2, 1.4])
def test_cropping_at_the_edges_keeps_the_growth_of_an_obstacle_at_the_edge(true_scale):
    base = cv2.resize(texture((60, 80), seed=7, blob_px=3), (320, 240))
    grown = _zoom(base, true_scale, (55, 120))  # an obstacle at the left edge grows
    prox = TemplateMatcher(ProximityConfig(crop_at_edges=True))
    prox.push(base, 0.0)
    prox.push(grown, 0.3)
    m = prox.match((0, 60, 110, 120))  # its window touches the left edge
    assert m.scale == pytest.approx(true_scale, abs=0.05) and m.score > 0.9


@pytest.mark.parametrize("start", [0, 3, 8, 15])
def test_a_search_started_anywhere_climbs_to_the_peak_of_one_growth(start):
    """``match_scales(start=...)`` scores a few scales about ``start`` and climbs: for a
    window that grew by one scale, the same best scale as the search over every other one."""
    base = cv2.resize(texture((60, 80), seed=7, blob_px=3), (320, 240))
    grown = _zoom(base, 1.3, (160, 120))
    scales = np.round(np.arange(1.0, 1.6 + 1e-9, 0.04), 4)
    box = (100, 60, 120, 120)
    full = match_scales(base, grown, box, (160, 120), scales, 8, 96, coarse=True)
    climbed = match_scales(base, grown, box, (160, 120), scales, 8, 96, coarse=True, start=start)
    assert full is not None and climbed is not None
    assert climbed[0] == full[0] and scales[full[0]] == pytest.approx(1.3, abs=0.04)
    if abs(start - full[0]) <= 2:  # started near the peak: fewer matches
        assert (climbed[1] > -1).sum() < (full[1] > -1).sum()


# --- the camera's rotation from the vehicle's attitude ---------------------------------------

F_PX, C_PX = 160.0, (160.0, 90.0)  # 320 x 180 at 90 degrees


def _to(hom: np.ndarray, xy: tuple[float, float]) -> np.ndarray:
    p = hom @ np.array([xy[0], xy[1], 1.0])
    return p[:2] / p[2]


def test_the_rotation_homography_agrees_with_the_shift_at_the_centre_and_rolls_about_it():
    level = Attitude(0.0)
    for later in (Attitude(0.1), Attitude(0.0, 0.1), Attitude(-0.05, -0.08)):
        moved = _to(level.image_rotation(later, F_PX, C_PX), C_PX) - np.array(C_PX)
        # exact for one axis; a yaw and a pitch together are not quite two shifts
        np.testing.assert_allclose(moved, level.image_shift(later, F_PX), atol=0.05)
    for later in (Attitude(0.1), Attitude(0.0, 0.1)):
        moved = _to(level.image_rotation(later, F_PX, C_PX), C_PX) - np.array(C_PX)
        np.testing.assert_allclose(moved, level.image_shift(later, F_PX), atol=1e-9)
    # left side up: the image turns the other way, a point right of the centre goes up
    rolled = _to(level.image_rotation(Attitude(0.0, 0.0, 0.1), F_PX, C_PX), (260.0, 90.0))
    assert rolled[1] == pytest.approx(90.0 - 100.0 * math.sin(0.1), abs=1e-6)
    assert rolled[0] == pytest.approx(160.0 + 100.0 * math.cos(0.1), abs=1e-6)
    # there and back is no motion
    a, b = Attitude(0.3, -0.1, 0.05), Attitude(0.1, 0.12, -0.07)
    there_back = a.image_rotation(b, F_PX, C_PX) @ b.image_rotation(a, F_PX, C_PX)
    np.testing.assert_allclose(there_back / there_back[2, 2], np.eye(3), atol=1e-9)


def test_a_pitch_nose_down_spreads_the_upper_rows_and_a_pitch_up_draws_them_together():
    rng = np.random.default_rng(3)
    top = np.column_stack([rng.uniform(20, 300, 40), rng.uniform(0, 60, 40)]).astype(np.float32)
    level = Attitude(0.0)
    down = rotation_growth(top, level, Attitude(0.0, math.radians(-8.0)), (180, 320), 90.0, 8.0)
    up = rotation_growth(top, level, Attitude(0.0, math.radians(8.0)), (180, 320), 90.0, 8.0)
    assert down > 1.03 and up < 0.99
    # a yaw moves the whole frame alike at its centre row: next to no growth
    mid = top + np.float32([0.0, 60.0])
    assert rotation_growth(mid, level, Attitude(0.05), (180, 320), 90.0, 8.0) == pytest.approx(
        1.0, abs=0.01)
    assert rotation_growth(top, None, Attitude(0.0, -0.1), (180, 320), 90.0, 8.0) == 1.0


def _pitching(method: str, attitudes: bool, rotation: str = "auto") -> list[tuple[float, bool]]:
    """A textured scene and a cluster of its corners in the upper rows, seen by a camera that
    only pitches, nose down by 8 degrees over 0.3 s (a quadrotor accelerating from rest): the
    (scale, approaching) the stage reads for the cluster from 0.3 s on."""
    scene = cv2.resize(texture((60, 100), seed=11, blob_px=2), (320, 180))
    rng = np.random.default_rng(5)
    base = np.column_stack([rng.uniform(60, 260, 30), rng.uniform(2, 50, 30)]).astype(np.float32)
    ids = np.arange(30, dtype=np.int64)
    cfg = ProximityConfig(method=method, baseline_s=0.3, s_theta=1.03, rotation=rotation)
    stage = Proximity(cfg, DecisionConfig(group_px=400.0), hfov_deg=90.0)
    prev, read = base, []
    for i in range(6):
        t = i * 0.1
        att = Attitude(0.0, math.radians(-8.0 * min(1.0, t / 0.3)))
        hom = Attitude(0.0).image_rotation(att, F_PX, C_PX)
        pts = cv2.perspectiveTransform(base.reshape(-1, 1, 2).astype(np.float64), hom)
        pts = pts.reshape(-1, 2).astype(np.float32)
        grey = cv2.warpPerspective(scene, hom, (320, 180), borderMode=cv2.BORDER_REFLECT)
        frame = FrameState(grey, t, 0.1 if i else 0.0, attitude=att if attitudes else None)
        frame.results["tracking"] = TrackingResult(prev, np.ones(30, bool), prev, pts, ids)
        frame.results["depth"] = DepthResult(np.zeros(30, bool), np.zeros(30, np.float32))
        obs = stage.process(frame).obstacles
        if i >= 3:
            read += [(ob.scale, ob.approaching) for ob in obs]
        prev = pts
    return read


def test_the_tracks_of_a_pitching_camera_do_not_approach_once_its_rotation_is_divided_out():
    told, blind = _pitching("tracks", True), _pitching("tracks", False)
    assert told and all(s == pytest.approx(1.0, abs=1e-3) and not a for s, a in told)
    assert blind and max(s for s, _ in blind) > 1.03 and any(a for _, a in blind)
    # switched off, the attitudes are not used
    assert _pitching("tracks", True, rotation="off") == blind


def test_the_template_reading_has_the_rotations_growth_of_its_window_divided_out():
    # a window that grew by 1.25 while the nose went down 8 degrees: the rotation alone spreads
    # the window's upper rows, so the reading left for the approach is the smaller
    scene = cv2.resize(texture((60, 100), seed=11, blob_px=2), (320, 180))
    box = (100, 10, 120, 60)
    centre = (box[0] + box[2] / 2.0, box[1] + box[3] / 2.0)
    grown = _zoom(scene, 1.25, centre)
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(110, 210, 12), rng.uniform(15, 65, 12)]).astype(np.float32)
    ids = np.arange(12, dtype=np.int64)
    nose_down = Attitude(0.0, math.radians(-8.0))

    def read(attitudes: bool) -> tuple[float, float]:
        cfg = ProximityConfig(method="template", baseline_s=0.3)
        stage = Proximity(cfg, DecisionConfig(group_px=60.0), hfov_deg=90.0)
        out = None
        for t, grey, att in ((0.0, scene, Attitude(0.0)), (0.3, grown, nose_down)):
            frame = FrameState(grey, t, 0.3 if t else 0.0, attitude=att if attitudes else None)
            frame.results["tracking"] = TrackingResult(pts, np.ones(12, bool), pts, pts, ids)
            frame.results["depth"] = DepthResult(np.zeros(12, bool), np.zeros(12, np.float32))
            out = stage.process(frame).obstacles[0]
        assert out is not None
        return out.scale, out.ttc_s

    (told, ttc), (blind, _) = read(True), read(False)
    assert blind == pytest.approx(1.25, abs=0.03)
    assert 1.0 < told < blind - 0.03 and ttc == pytest.approx(0.3 / (told - 1.0), rel=1e-6)
