import math

import cv2
import numpy as np
import pytest

from looming import Command, Config, Pipeline
from looming.config import load_toml
from looming.perception.course import contains
from looming.sources.synthetic import ApproachScene, texture

W, H, FPS = 320, 240, 15.0


def _course() -> Pipeline:
    """The pipeline of ``--config course`` (the course stage on, the decision on the clock)."""
    return Pipeline(load_toml("course"))


def _forward_flight(z0_m=8.0, speed_mps=1.0, n=40, pan_px_per_frame=0.0):
    """A camera flying at a textured wall ``z0_m`` away: the image zooms about the FOE (the
    centre) by ``z0 / z(t)``; ``pan_px_per_frame`` adds a yaw (the whole image shifts)."""
    wall = texture((H * 2, W * 2), seed=3, blob_px=8.0)
    for i in range(n):
        t = i / FPS
        s = z0_m / (z0_m - speed_mps * t)
        shift = pan_px_per_frame * i
        m = np.array([[s, 0, W / 2 - s * W + shift], [0, s, H / 2 - s * H]], np.float32)
        yield cv2.warpAffine(wall, m, (W, H), flags=cv2.INTER_LINEAR), t, z0_m - speed_mps * t


def test_contains_grows_the_box_by_the_margin():
    assert contains((10, 10, 20, 20), (20.0, 20.0), 0.0)
    assert not contains((10, 10, 20, 20), (35.0, 20.0), 0.0)
    assert contains((10, 10, 20, 20), (35.0, 20.0), 5.0)


def test_in_a_zoom_about_the_foe_what_the_camera_passes_is_off_the_course():
    """Flying at a wall, the image expands about the FOE: the obstacles found away from it
    (the fastest-changing parts of the frame, at its edges) are passed, however fast they
    expand; the window ahead is on the course."""
    pipe = _course()
    off, ahead = [], []
    for img, t, _ in _forward_flight():
        for ob in pipe.process(img, t).obstacles:
            if ob.kind == "ahead":
                ahead.append(ob.on_course)
            elif math.isfinite(ob.scale) and not contains(ob.bbox_px, (W / 2, H / 2), 0.0):
                off.append(ob.on_course)
    assert len(off) > 20 and len(ahead) > 20
    assert np.mean(off) < 0.2
    assert all(ahead)


def test_the_window_ahead_measures_the_time_to_contact_of_what_the_camera_flies_at():
    pipe = _course()
    errors = []
    for img, t, z in _forward_flight():
        for ahead in pipe.process(img, t).obstacles:
            if ahead.kind == "ahead" and ahead.approaching:
                errors.append(ahead.ttc_s / (z / 1.0) - 1.0)
    assert len(errors) > 20
    assert abs(float(np.median(errors))) < 0.25


def test_a_yaw_does_not_look_like_an_approach():
    """The whole image shifting (a turn, 3 px a frame = 45 px/s) moves the window ahead but
    does not grow it: the rotation's shift is taken from the tracks."""
    pipe = _course()
    results = [pipe.process(img, t) for img, t, _ in
               _forward_flight(z0_m=1e6, n=30, pan_px_per_frame=3.0)]
    aheads = [r.obstacles[-1] for r in results[10:] if r.obstacles and r.obstacles[-1].kind == "ahead"]
    assert aheads
    assert all(not a.approaching or a.ttc_s > 10.0 for a in aheads)
    assert all(r.command is Command.FORWARD for r in results)


def test_the_course_preset_turns_the_drone_before_an_object_on_the_axis():
    """60 frames at 15 fps from 5 m at 1 m/s: the clock predicts contact within
    decision.ttc_threat_s (2 s) before the end."""
    pipe = _course()
    results = [pipe.process(img, t) for img, t in ApproachScene(z0_m=5.0, n_frames=60).frames()]
    assert results[0].command is Command.FORWARD
    assert results[-1].command in (Command.LEFT, Command.RIGHT)


def test_an_object_coming_at_a_still_camera_is_on_its_course_wherever_it_is():
    """Relative motion: an object flying at the camera keeps its bearing and expands about its
    own centre, so it is on the collision course at the side of the frame too."""
    pipe = _course()
    last = [pipe.process(img, t) for img, t in ApproachScene(centre_x=0.2, z0_m=5.0).frames()][-1]
    side = [o for o in last.obstacles if o.kind == "points" and o.approaching]
    assert side and all(o.on_course for o in side)
    assert last.threat.left > 0.5


def test_switched_off_every_obstacle_counts_and_there_is_no_window_ahead():
    cfg = Config()
    assert not cfg.course.enabled and cfg.decision.trigger == "frame"  # the defaults
    pipe = Pipeline(cfg)
    results = [pipe.process(img, t) for img, t, _ in _forward_flight(n=20)]
    assert all(o.kind == "points" and o.on_course for r in results for o in r.obstacles)


@pytest.mark.parametrize("mode", ["flow-only"])
def test_no_window_ahead_without_the_expansion_cue(mode):
    pipe = Pipeline(load_toml("course"), mode=mode)
    results = [pipe.process(img, t) for img, t, _ in _forward_flight(n=20)]
    assert not any(o.kind == "ahead" for r in results for o in r.obstacles)
