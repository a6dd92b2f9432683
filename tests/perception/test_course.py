import math

import cv2
import numpy as np
import pytest

from looming import Command, Config, Pipeline
from looming.config import load_toml
from looming.perception.course import contains
from looming.sources.synthetic import ApproachScene, texture, turning_approach
from looming.types import Attitude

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
    cfg = load_toml("frame")
    assert not cfg.course.enabled and cfg.decision.trigger == "frame"
    pipe = Pipeline(cfg)
    results = [pipe.process(img, t) for img, t, _ in _forward_flight(n=20)]
    assert all(o.kind == "points" and o.on_course for r in results for o in r.obstacles)


@pytest.mark.parametrize("mode", ["flow-only"])
def test_no_window_ahead_without_the_expansion_cue(mode):
    pipe = Pipeline(load_toml("course"), mode=mode)
    results = [pipe.process(img, t) for img, t, _ in _forward_flight(n=20)]
    assert not any(o.kind == "ahead" for r in results for o in r.obstacles)


def _remap(tex: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, px_per_m: float) -> np.ndarray:
    """``tex`` sampled at the world coordinates ``(x_m, y_m)`` (metres; 0 at its centre)."""
    th, tw = tex.shape[:2]
    return cv2.remap(tex, (x_m * px_per_m + tw / 2).astype(np.float32),
                     (y_m * px_per_m + th / 2).astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REFLECT)


def _split_zoom(t: float, growth_top: float, growth_bottom: float) -> np.ndarray:
    """A textured frame whose rows above the image centre zoom about it by ``growth_top`` every
    0.5 s and whose rows below by ``growth_bottom``: the road below the horizon comes closer row
    by row, faster than what stands above it."""
    tex = texture((H * 2, W * 2), seed=4, blob_px=6.0)
    out = np.empty((H, W), np.uint8)
    for growth, rows in ((growth_top, slice(0, H // 2)), (growth_bottom, slice(H // 2, H))):
        s = growth ** (t / 0.5)
        m = np.array([[s, 0, W / 2 - s * W], [0, s, H / 2 - s * H]], np.float32)
        out[rows] = cv2.warpAffine(tex, m, (W, H), flags=cv2.INTER_LINEAR)[rows]
    return out


@pytest.mark.parametrize(("growth_top", "growth_bottom", "ratio", "clear", "lo", "hi"), [
    (1.04, 1.5, 2.0, 0.0, 8.0, 20.0),   # ground: the upper half's 12.5 s
    (1.04, 1.5, 0.0, 0.0, 0.5, 5.0),    # the rule off: the road's short time to contact
    (1.2, 1.2, 2.0, 0.0, 1.9, 3.1),     # upright: the window's own 2.5 s, rule or not
    # the lower half's growth at 1 m/s puts its surface 0.1 m below the camera: a crate's top,
    # not the ground, when the ground must be 0.5 m below; at 0.05 m it is ground again
    (1.04, 1.5, 2.0, 0.5, 0.5, 5.0),
    (1.04, 1.5, 2.0, 0.05, 8.0, 20.0),
])
def test_the_window_on_the_road_reads_what_stands_above_it(growth_top, growth_bottom, ratio,
                                                           clear, lo, hi):
    """course.ground_ratio: when the window ahead's lower half expands this many times faster
    than its upper half (the road), its time to contact is the upper half's; with
    course.ground_clear_m, only when the surface it implies is that far below the camera."""
    cfg = load_toml("course")
    cfg.course.ground_ratio = ratio
    cfg.course.ground_clear_m = clear
    cfg.decision.cruise_mps = 1.0
    pipe = Pipeline(cfg)
    ttc = []
    for i in range(25):
        t = i / 10.0
        for ob in pipe.process(_split_zoom(t, growth_top, growth_bottom), t).obstacles:
            if ob.kind == "ahead":
                ttc.append(ob.ttc_s)
    assert len(ttc) > 10
    assert lo < float(np.median(ttc)) < hi, ttc


def _pitched_scene(c: np.ndarray, f_px: float = W / 2.0) -> np.ndarray:
    """A camera at ``c`` (x right, y down, z ahead; metres) looking along z: a facade 20 m
    ahead, a panel 4 m ahead on the left and the ground 1.2 m below: depths from 2 to 20 m, as
    in a street (a single depth would leave the travel direction undetermined)."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    x, y = (u - W / 2) / f_px, (v - H / 2) / f_px
    far, near = 20.0 - c[2], 4.0 - c[2]
    img = _remap(texture((900, 900), seed=8, blob_px=5.0), c[0] + x * far, c[1] + y * far, 25.0)
    # the ground: y_world = 1.2, reached at the depth (1.2 - c_y) / y along each ray below
    depth = np.where(y > 1e-3, (1.2 - c[1]) / np.maximum(y, 1e-3), 1e3)
    ground = depth < far
    img[ground] = _remap(texture((900, 900), seed=10, blob_px=5.0), c[0] + x * depth,
                         np.mod(c[2] + depth, 30.0) - 15.0, 25.0)[ground]
    px, py = c[0] + x * near, c[1] + y * near
    panel = (px < -0.8) & (py < 1.2)
    img[panel] = _remap(texture((900, 900), seed=9, blob_px=5.0), px, py, 25.0)[panel]
    return img


def test_the_online_foe_finds_a_camera_pitched_down():
    """Travelling along (0, -0.25, 1) in the camera's frame (a camera pitched down by 14
    degrees): the FOE lies 0.25 f = 40 px above the image centre, and course.foe = "online"
    finds it from the frames alone (the default keeps it at the centre)."""
    cfg = load_toml("course")
    cfg.course.foe_window_s = 10.0
    pipe = Pipeline(cfg)
    d = np.array([0.0, -0.25, 1.0]) / np.linalg.norm([0.0, -0.25, 1.0])
    foes = []
    for i in range(30):
        t = i / 10.0
        pipe.process(_pitched_scene(d * 1.5 * t), t)
        foes.append(pipe.stage("course").foe_px)
    x, y = foes[-1]
    assert abs(x - W / 2) < 25 and abs(y - (H / 2 - 40)) < 15, foes[-1]
    assert foes[0] == (W / 2, H / 2)  # before enough measurements: the image centre


def test_above_20_fps_an_foe_measurement_is_split_over_two_frames_and_gives_the_same_foe():
    """The pitched-down camera at 30 fps: each measurement begun on one frame is finished on
    the next (its cost never falls on one frame whole) and keeps its own time; the FOE found
    is the one the unsplit measurement finds."""
    d = np.array([0.0, -0.25, 1.0]) / np.linalg.norm([0.0, -0.25, 1.0])
    found = {}
    for split in (True, False):
        cfg = load_toml("course")
        pipe = Pipeline(cfg)
        course = pipe.stage("course")
        pending = []
        for i in range(90):
            t = i / 30.0
            pipe.process(_pitched_scene(d * 1.5 * t), t)
            pending.append(course._pending is not None)
            if not split:
                course._pending and course._add_foe(course._pending[0],
                                                    course._foe_finish(course._pending))
                course._pending = None
        found[split] = (course.foe_px, [f[0] for f in course._foes], sum(pending))
    (foe_s, times_s, n_split), (foe_u, times_u, _) = found[True], found[False]
    assert n_split >= 15  # about one frame in three begins one
    assert times_s == times_u and len(times_s) >= 10
    assert np.allclose(foe_s, foe_u, atol=1e-6)
    assert abs(foe_s[1] - (H / 2 - 40)) < 15


def test_a_still_camera_is_measured_at_the_slower_rate():
    """A camera that does not move gives no direction to measure: after the first try, the
    next comes FOE_SETTLED_EVERY_S later, not every FOE_EVERY_S (each try costs milliseconds)."""
    from looming.perception import course as course_mod

    pipe = _course()
    course = pipe.stage("course")
    tries = []
    begin = course._foe_begin
    course._foe_begin = lambda grey, t: (tries.append(t), begin(grey, t))[1]
    scene = _pitched_scene(np.zeros(3))
    for i in range(60):
        pipe.process(scene, i / 30.0)
    gaps = np.diff([t for t in tries if t >= course_mod.FOE_BASELINE_S])
    assert len(gaps) >= 3 and gaps.min() >= course_mod.FOE_SETTLED_EVERY_S - 1e-6
    assert course.foe_px == (W / 2, H / 2)


def test_the_stage_reads_a_frame_twice_as_large_the_same_way():
    """The same flight at 320x240 and at 640x480 (rendered at that size, the texture's detail
    scaling with it): the stage works on frames halved while wider than FOE_MAX_WIDTH_PX, so
    the window ahead's times to contact agree, and its box is in the input's pixels."""
    from looming.perception.course import FOE_MAX_WIDTH_PX, reduced

    assert reduced(np.zeros((480, 640), np.uint8))[0].shape == (240, 320)
    assert reduced(np.zeros((244, 324), np.uint8))[1] == 1.0 and FOE_MAX_WIDTH_PX < 640
    wall = texture((H * 4, W * 4), seed=3, blob_px=16.0)
    ttc: dict[int, list[float]] = {}
    for k in (1, 2):
        cfg = load_toml("course")
        cfg.course.foe = "centre"  # a flat wall leaves the direction of travel undetermined
        pipe = Pipeline(cfg)
        w, h = W * k, H * k
        src = cv2.resize(wall, (w * 2, h * 2), interpolation=cv2.INTER_AREA)
        ttc[k] = []
        for i in range(40):
            t = i / FPS
            s = 8.0 / (8.0 - t)
            m = np.array([[s, 0, w / 2 - s * w], [0, s, h / 2 - s * h]], np.float32)
            img = cv2.warpAffine(src, m, (w, h), flags=cv2.INTER_LINEAR)
            for ob in pipe.process(img, t).obstacles:
                if ob.kind == "ahead":
                    bx, by, bw, bh = ob.bbox_px
                    assert abs(bx + bw / 2 - w / 2) <= 2 * k and bw == pytest.approx(w / 4, abs=2 * k)
                    if ob.approaching:
                        ttc[k].append(ob.ttc_s / (8.0 - t))
        # what the stage measures on: the same 320 x 240 at both sizes
        assert pipe.stage("course")._frames[-1][1].shape == (H, W)
    assert len(ttc[1]) > 20 and len(ttc[2]) > 20
    assert abs(float(np.median(ttc[2])) - float(np.median(ttc[1]))) < 0.1
    assert abs(float(np.median(ttc[2])) - 1.0) < 0.25


def test_the_window_ahead_takes_the_rotation_from_the_attitude_the_frames_carry() -> None:
    def errors(cfg: Config, attitude_of) -> list[float]:  # type: ignore[no-untyped-def]
        pipe = Pipeline(cfg)
        out = []
        for img, t, z, att in turning_approach(yaw_rate_radps=0.3):
            r = pipe.process(img, t, attitude=attitude_of(att))
            out += [abs(ob.ttc_s - z) / z for ob in r.obstacles
                    if ob.kind == "ahead" and t >= 1.0 and math.isfinite(ob.ttc_s)]
        return out

    cfg = Config()
    cfg.course.foe = "centre"  # a turn in front of a plane leaves the essential matrix loose
    right = errors(cfg, lambda att: att)
    assert len(right) >= 20 and float(np.median(right)) < 0.2
    # told that the body does not turn, the window is matched where the turn is not taken out
    wrong = errors(cfg, lambda att: Attitude(0.0))
    assert len(wrong) < len(right) / 2 or float(np.median(wrong)) > 2 * float(np.median(right))
    cfg.course.rotation = "image"  # the tracked points' median, whatever the attitude says
    image = errors(cfg, lambda att: Attitude(0.0))
    assert len(image) >= 20 and float(np.median(image)) < 0.2
