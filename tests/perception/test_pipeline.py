import numpy as np
import pytest

from looming import Command, Config, Pipeline
from looming.config import Mode
from looming.sources.synthetic import ApproachScene


def _run(scene, mode="proposed", grey=False, config=None):
    pipe = Pipeline(config, mode=mode)
    results = []
    for img, t in scene.frames():
        results.append(pipe.process(img[:, :, 0] if grey else img, t))
    return results


@pytest.mark.parametrize("cx,sector", [(0.2, "left"), (0.5, "centre"), (0.8, "right")],
                         ids=["left", "centre", "right"])
def test_expanding_object_is_found_approaching_in_its_sector(cx, sector):
    scene = ApproachScene(centre_x=cx, z0_m=5.0)
    last = _run(scene)[-1]
    approaching = [o for o in last.obstacles if o.approaching]
    assert approaching, "the object must be reported approaching"
    ob = max(approaching, key=lambda o: o.threat)
    assert abs(ob.centre_px[0] - cx * scene.width) < 20
    threats = last.threat.as_dict()
    assert max(threats, key=threats.get) == sector
    # time to contact within 30% of the truth (Z / v)
    true_ttc = scene.distance_m(last.t_s) / scene.speed_mps
    assert ob.ttc_s == pytest.approx(true_ttc, rel=0.3)


def test_the_similarity_check_keeps_a_real_approach():
    cfg = Config()
    cfg.proximity.min_inliers = 0.75
    scene = ApproachScene(centre_x=0.5, z0_m=5.0)
    results = _run(scene, config=cfg)
    assert any(o.approaching for o in results[-1].obstacles)
    assert results[-1].command in (Command.LEFT, Command.RIGHT)


def test_object_on_the_flight_axis_makes_the_drone_turn():
    results = _run(ApproachScene(centre_x=0.5, z0_m=5.0))
    assert results[-1].command in (Command.LEFT, Command.RIGHT)
    assert results[0].command is Command.FORWARD
    assert results[-1].velocity.vy_mps != 0


@pytest.mark.parametrize("mode", [m.value for m in Mode])
def test_static_scene_gives_no_threat_in_any_mode(mode):
    for r in _run(ApproachScene(static=True), mode=mode):
        assert r.threat.max == 0.0
        assert r.command is Command.FORWARD


@pytest.mark.parametrize("mode", [m.value for m in Mode])
def test_every_mode_runs_and_reports_its_stages(mode):
    results = _run(ApproachScene(n_frames=8), mode=mode)
    assert set(results[-1].timings_ms) >= {"foreground", "tracking", "depth", "features",
                                           "clustering", "proximity", "decision", "total"}
    assert (results[-1].mask is None) == (mode == "no-foreground")


def test_grey_input_gives_the_same_decisions_as_colour():
    scene = ApproachScene(centre_x=0.5, z0_m=5.0)
    a = [r.command for r in _run(scene)]
    b = [r.command for r in _run(scene, grey=True)]
    assert a == b


def test_a_change_of_frame_size_resets_the_stages():
    pipe = Pipeline()
    rng = np.random.default_rng(0)
    r0 = pipe.process(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8), 0.0)
    r1 = pipe.process(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8), 0.1)
    r2 = pipe.process(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8), 0.2)
    assert r0.reset and not r1.reset and r2.reset
    assert r2.n_tracked == 0 and r2.mask.shape == (240, 320)


def test_clustering_switch_keeps_more_points():
    cfg_off = Config()
    cfg_off.clustering.enabled = False
    scene = ApproachScene(z0_m=5.0, n_frames=20)
    on = Pipeline()
    off = Pipeline(cfg_off)
    for img, t in scene.frames():
        a, b = on.process(img, t), off.process(img, t)
    assert b.n_tracked >= a.n_tracked
    assert a.clusters and not b.clusters


def test_frame_record_has_the_documented_fields():
    rec = _run(ApproachScene(z0_m=5.0))[-1].to_json()
    for key in ("frame", "t_s", "command", "velocity", "threat", "obstacles", "n_features",
                "n_tracked", "timings_ms"):
        assert key in rec
    assert set(rec["threat"]) == {"left", "centre", "right"}
    assert len(rec["velocity"]) == 4
    ob = rec["obstacles"][0]
    for key in ("bbox", "centre", "scale", "ttc_s", "near", "n_points"):
        assert key in ob


def test_an_obstacle_record_is_plain_json_whatever_types_a_stage_filled_it_with():
    # a stage computing its flags with numpy (np.bool_, np.int64) must still give a record the
    # standard json module writes: the MCAP / Foxglove recorders use it, not a numpy-aware one
    import json

    from looming.types import Obstacle

    ob = Obstacle(bbox_px=(1, 2, 3, 4), centre_px=(2.5, 4.0), n_points=np.int64(3),
                  near=np.bool_(True), approaching=np.float64(1.2) > 1.0,
                  on_course=np.bool_(False), kind="column")
    rec = json.loads(json.dumps(ob.to_json()))
    assert rec["near"] is True and rec["approaching"] is True and rec["on_course"] is False
    assert rec["n_points"] == 3


def test_a_wide_frame_is_worked_on_at_the_working_width_and_its_results_given_in_its_pixels():
    # the same approach at 640x480 (worked on at image.width_px, 320) and shrunk to 320x240 by
    # hand (worked on as it is): the same decisions, every position twice as large
    import cv2

    scene = ApproachScene(width=640, height=480, focal_px=400.0, centre_x=0.5, z0_m=5.0)
    frames = list(scene.frames())
    wide, small = Pipeline(), Pipeline()
    for img, t in frames:
        a = wide.process(img, t)
        b = small.process(cv2.resize(img, (320, 240), interpolation=cv2.INTER_AREA), t)
        assert a.command is b.command and a.threat == b.threat
        assert a.mask.shape == (480, 640)
        np.testing.assert_allclose(a.points, 2 * b.points)
        np.testing.assert_allclose(a.features, 2 * b.features)
        assert [o.bbox_px for o in a.obstacles] == [tuple(2 * v for v in o.bbox_px)
                                                    for o in b.obstacles]
    assert a.command in (Command.LEFT, Command.RIGHT)
    assert wide._last.grey.shape == (240, 320)


def test_the_full_frame_is_worked_on_when_asked():
    cfg = Config()
    cfg.image.width_px = 0
    scene = ApproachScene(width=640, height=480, focal_px=400.0, n_frames=6)
    pipe = Pipeline(cfg)
    for img, t in scene.frames():
        r = pipe.process(img, t)
    assert r.mask.shape == (480, 640)
    assert pipe._last.grey.shape == (480, 640)  # what the stages saw


def test_a_frame_of_another_aspect_comes_back_in_its_own_pixels():
    # 324x244 (the DroNet and PULP frames) is worked on at 320x241: boxes and points map back
    scene = ApproachScene(width=324, height=244, focal_px=200.0, centre_x=0.5, z0_m=5.0)
    pipe = Pipeline()
    for img, t in scene.frames():
        r = pipe.process(img, t)
    assert pipe._last.grey.shape == (241, 320)
    assert r.mask.shape == (244, 324)
    assert r.points[:, 0].max() < 324 and r.points[:, 1].max() < 244
    ahead = [o for o in r.obstacles if o.kind == "ahead"]
    assert ahead and abs(ahead[0].centre_px[0] - 162) < 3 and abs(ahead[0].centre_px[1] - 122) < 3


def test_a_working_width_too_small_to_hold_the_pipeline_is_refused():
    from looming.errors import ConfigError

    cfg = Config()
    cfg.image.width_px = 40
    with pytest.raises(ConfigError, match="image.width_px must be 0"):
        cfg.validate()


def test_an_under_exposed_frame_asks_for_a_gain_and_a_usual_one_for_none():
    from looming.perception.pipeline import GAIN_TARGET, brightened, exposure_gain

    rng = np.random.default_rng(3)
    usual = rng.integers(0, 256, (120, 160), dtype=np.uint8)
    assert exposure_gain(usual, 4.0) == 1.0 and brightened(usual, 1.0) is usual
    dark = (usual * 0.3).astype(np.uint8)  # p99 about 76
    lit = brightened(dark, exposure_gain(dark, 4.0))
    assert abs(np.percentile(lit[::4, ::4], 99) - GAIN_TARGET) < 4
    assert exposure_gain(dark, 1.0) == 1.0  # off
    assert exposure_gain((usual * 0.1).astype(np.uint8), 4.0) == 4.0  # at most gain_max


def test_the_gain_holds_while_the_exposure_stays_within_its_band():
    # p99 drifting 170-200 asks for gains 1.0-1.18: within GAIN_BAND of 1, so none is applied
    # (a gain that followed each frame would flicker the foreground); a frame at 40 % gets one
    from looming.perception.pipeline import GAIN_BAND

    rng = np.random.default_rng(4)
    base = rng.integers(0, 256, (240, 320), dtype=np.uint8)  # the working size: not resized
    pipe = Pipeline()
    for k, scale in enumerate((0.67, 0.7, 0.75, 0.78, 0.72)):
        pipe.process((base * scale).astype(np.uint8), 0.1 * k)
        assert pipe._gain == 1.0
    pipe.process((base * 0.3).astype(np.uint8), 0.6)
    assert pipe._gain > GAIN_BAND
    pipe.reset()
    assert pipe._gain == 1.0


def test_the_gain_keeps_an_under_exposed_approach_avoided_as_early():
    # the gain must not cost the detection (one that followed every frame lost the alarm of the
    # sweep tests' approach): a dark approach is avoided, no later than without the gain
    def first_avoidance(gain_max: float) -> int | None:
        cfg = Config()
        cfg.image.gain_max = gain_max
        pipe = Pipeline(cfg)
        cmds = [pipe.process((img * 0.35).astype(np.uint8), t).command
                for img, t in ApproachScene(centre_x=0.5, z0_m=5.0).frames()]
        assert pipe._gain > 1.0 or gain_max == 1.0  # the frames did ask for a gain
        return next((i for i, c in enumerate(cmds) if c is not Command.FORWARD), None)

    with_gain, without = first_avoidance(4.0), first_avoidance(1.0)
    assert with_gain is not None and without is not None
    assert with_gain <= without + 1
