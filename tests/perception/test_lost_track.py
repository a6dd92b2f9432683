import numpy as np

from looming.config import DecisionConfig
from looming.perception.decision import combine, lost_track_threat
from looming.types import Threat


def _points(xs):
    return np.array([[x, 50.0] for x in xs], np.float32)


def test_the_lost_fraction_is_the_threat_of_its_sector():
    cfg = DecisionConfig(lost_full=1.0, lost_min_points=4)
    xs = [10] * 8 + [100] * 8 + [190] * 8  # 200 px wide: left, centre, right
    ok = np.ones(24, bool)
    ok[8:14] = False  # 6 of 8 centre points lost
    t = lost_track_threat(_points(xs), ok, 200, cfg)
    assert t.centre == 0.75 and t.left == 0.0 and t.right == 0.0


def test_too_few_points_in_a_sector_give_no_threat():
    cfg = DecisionConfig(lost_full=1.0, lost_min_points=10)
    t = lost_track_threat(_points([100] * 5), np.zeros(5, bool), 200, cfg)
    assert t == Threat()


def test_the_cue_is_off_at_zero_and_scales_with_lost_full():
    pts, ok = _points([100] * 10), np.array([False] * 3 + [True] * 7)
    assert lost_track_threat(pts, ok, 200, DecisionConfig(lost_full=0.0)) == Threat()
    assert lost_track_threat(pts, ok, 200, DecisionConfig(lost_full=0.5)).centre == 0.6


def test_points_lost_below_ground_row_are_the_ground_running_out_of_the_frame():
    # 200 x 100: a centre sector whose points near the bottom edge are all lost (the road
    # under the vehicle), while those above ground_row (60 px) keep tracking
    cfg = DecisionConfig(lost_full=1.0, lost_min_points=4, ground_row=0.6)
    low = np.array([[100.0 + i, 90.0] for i in range(8)], np.float32)
    high = np.array([[100.0 + i, 30.0] for i in range(8)], np.float32)
    pts = np.concatenate([low, high])
    ok = np.array([False] * 8 + [True] * 8)
    assert lost_track_threat(pts, ok, 200, cfg, 100).centre == 0.0
    assert lost_track_threat(pts, ok, 200, cfg).centre == 0.5  # no height: every point counts
    # what is lost above ground_row still counts
    ok[8:12] = False
    assert lost_track_threat(pts, ok, 200, cfg, 100).centre == 0.5
    # ground_row = 1 turns the rule off
    assert lost_track_threat(pts, ok, 200, DecisionConfig(lost_full=1.0, lost_min_points=4,
                                                         ground_row=1.0), 100).centre == 0.75


def test_combine_takes_the_larger_threat_per_sector():
    assert combine(Threat(0.2, 0.9, 0.0), Threat(0.5, 0.1, 0.3)) == Threat(0.5, 0.9, 0.3)


def _scrambled_centre(n_frames, seed=0):
    """Frames of a still textured scene whose centre turns into fresh texture every frame from
    frame 5 on: what a near obstacle moving faster than LK follows looks like to the tracker."""
    from looming.sources.synthetic import texture

    rng = np.random.default_rng(seed)
    bg = texture((120, 160), seed=seed)
    for i in range(n_frames):
        img = bg.copy()
        if i >= 5:
            img[30:90, 60:100] = texture((60, 40), seed=int(rng.integers(1 << 30)))
        yield img, i / 15.0


def _run(cfg):
    from looming.perception.pipeline import Pipeline

    pipe = Pipeline(cfg)
    return [pipe.process(img, t) for img, t in _scrambled_centre(12)]


def test_untrackable_centre_raises_the_centre_threat_and_the_pipeline_avoids():
    from looming.config import Config

    cfg = Config()
    cfg.decision.lost_full = 1.0  # threat = lost fraction (the default, 2, halves it)
    res = _run(cfg)
    late = res[7:]
    assert max(r.threat.centre for r in late) >= 0.5
    assert any(r.command.value != "forward" for r in late)
    assert all(r.threat.centre == 0.0 for r in res[:5])


def test_without_the_cue_the_untrackable_centre_is_not_seen():
    from looming.config import Config

    cfg = Config()
    cfg.decision.lost_full = 0.0
    assert all(r.threat.centre < 0.5 for r in _run(cfg))
