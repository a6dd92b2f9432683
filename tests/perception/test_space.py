"""The space stage: strips of the image expand about the FOE as the camera flies at them."""

import math

import cv2
import numpy as np
import pytest

from looming import Config, Pipeline
from looming.config import load_toml
from looming.sources.synthetic import texture, turning_approach
from looming.types import Attitude, focal_px

W, H, FPS = 320, 240, 15.0


def _config(**space: object) -> Config:
    cfg = load_toml("frame")  # the space stage on its own: no window ahead, no clock
    cfg.space.enabled = True
    cfg.decision.ttc_threat_s = 0.1  # the camera flies on whatever it sees (the zoom goes on)
    for k, v in space.items():
        setattr(cfg.space, k, v)
    return cfg


def _flight(z0_m: float = 8.0, speed_mps: float = 1.0, n: int = 40, plain_middle: bool = False):
    """A camera flying at a wall ``z0_m`` away: the image zooms about the centre by
    ``z0 / z(t)``. With ``plain_middle`` the wall is one grey level but for a band of texture
    along its top (a plain wall's edge against what lies behind it)."""
    wall = texture((H * 2, W * 2), seed=3, blob_px=8.0)
    if plain_middle:  # textured only in the band that starts as the view's top quarter
        band = (np.arange(2 * H) >= H // 2) & (np.arange(2 * H) < H * 3 // 4)
        wall[~band, :] = 128
    for i in range(n):
        t = i / FPS
        s = z0_m / (z0_m - speed_mps * t)
        m = np.array([[s, 0, W / 2 - s * W], [0, s, H / 2 - s * H]], np.float32)
        yield cv2.warpAffine(wall, m, (W, H), flags=cv2.INTER_LINEAR), t, z0_m - speed_mps * t


def _columns(pipe: Pipeline, img: np.ndarray, t: float) -> list:
    return [ob for ob in pipe.process(img, t).obstacles if ob.kind == "column"]


def test_off_by_default_the_obstacles_are_those_of_the_other_stages() -> None:
    pipe = Pipeline(Config())
    for img, t, _ in _flight(n=12):
        assert not _columns(pipe, img, t)


def test_every_strip_measures_the_time_to_contact_of_the_wall_it_shows() -> None:
    pipe = Pipeline(_config(columns=8, bottom=1.0))
    errors, seen = [], 0
    for img, t, z in _flight():
        cols = _columns(pipe, img, t)
        if t < 1.0:
            continue
        seen += len(cols)
        for ob in cols:
            assert ob.approaching, (t, ob)
            errors.append(abs(ob.ttc_s - z) / z)
    assert seen >= 8 * 20
    assert float(np.median(errors)) < 0.25


def test_beside_the_way_a_strip_is_off_the_course_unless_it_is_close() -> None:
    # 90 degrees: f = W / 2; the strip at x = 80-120 px has its nearest edge 40 px from the
    # centre, so at depth z its content lies z / 4 beside the line of flight: on the course
    # (within the footprint, 0.6 m) below 2.4 m
    pipe = Pipeline(_config(columns=8, bottom=1.0))
    on_course: dict[int, list[bool]] = {}
    for img, t, _z in _flight(z0_m=8.0, n=90):
        for ob in _columns(pipe, img, t):
            if ob.approaching:
                on_course.setdefault(ob.bbox_px[0], []).append(ob.on_course)
    centre = [x for x in on_course if x <= W / 2 < x + W / 8]
    assert centre and all(all(on_course[x]) for x in centre)
    assert not any(on_course[0])  # the outer strip: 3/4 of the depth beside, always passed
    near = on_course[80]
    assert not any(near[:10]) and any(near[-10:])  # far: passed; close, within the footprint: on it


def test_a_plain_wall_is_measured_by_its_edge() -> None:
    pipe = Pipeline(_config(columns=8, bottom=1.0))
    found = []
    for img, t, z in _flight(plain_middle=True):
        for ob in _columns(pipe, img, t):
            if t > 1.0 and ob.approaching and math.isfinite(ob.ttc_s):
                found.append(abs(ob.ttc_s - z) / z)
    assert len(found) > 40
    assert float(np.median(found)) < 0.3


def test_moving_sideways_nothing_is_measured() -> None:
    cfg = _config(columns=8, bottom=1.0)
    cfg.decision.ttc_threat_s = 60.0  # anything approaching is a full threat: it sidesteps
    pipe = Pipeline(cfg)
    counts, commands = [], []
    for img, t, _z in _flight(n=60):
        r = pipe.process(img, t)
        counts.append(sum(ob.kind == "column" for ob in r.obstacles))
        commands.append(r.control.command.value)
    first = next(i for i, c in enumerate(commands) if c in ("left", "right", "stop"))
    assert sum(counts[:first + 1]) > 0  # measured while flying forward
    # a frame after 0.8 s of sideways commands (the baseline and the vehicle's lag): nothing
    sideways = [i for i in range(13, len(commands))
                if all(c in ("left", "right") for c in commands[i - 13:i])]
    assert sideways and all(counts[i] == 0 for i in sideways)


def _ttc_errors(cfg: Config, frames, attitude_of) -> list[float]:
    pipe = Pipeline(cfg)
    errors = []
    for img, t, z, att in frames:
        r = pipe.process(img, t, attitude=attitude_of(att))
        if t >= 1.0:
            errors += [abs(ob.ttc_s - z) / z for ob in r.obstacles
                       if ob.kind == "column" and math.isfinite(ob.ttc_s)]
    return errors


def test_attitude_shift_is_the_scene_moving_against_the_turn() -> None:
    sx, sy = Attitude(0.0).image_shift(Attitude(0.1, 0.02), 160.0)
    assert sx == pytest.approx(160.0 * math.tan(0.1)) and sy == pytest.approx(160.0 * math.tan(0.02))
    # across +-pi the turn is the short way round
    sx, _ = Attitude(math.pi - 0.05).image_shift(Attitude(-math.pi + 0.05), 160.0)
    assert sx == pytest.approx(160.0 * math.tan(0.1))


def test_the_rotation_is_taken_from_the_attitude_the_frames_carry() -> None:
    # flying at a wall 8 m away while the body rocks (10 degrees of roll, 6 of pitch): the
    # attitude's homography takes the turn out of the baseline frame
    cfg = _config(columns=8, bottom=1.0)
    frames = list(_rocking(W, H, FPS, 40, 10.0, -6.0, approach_m=8.0))
    right = _ttc_errors(cfg, frames, lambda att: att)
    assert len(right) >= 8 * 20 and float(np.median(right)) < 0.25
    # told that the body does not turn, the stage believes it: the cells match at the wrong
    # place and scale (so it is the attitude, not the image, that took the turn out)
    wrong = _ttc_errors(cfg, frames, lambda att: Attitude(0.0))
    assert len(wrong) < len(right) / 2 or float(np.median(wrong)) > 2 * float(np.median(right))
    # rotation = image ignores the attitude, and finds a turn (a yaw) in the image again
    cfg = _config(columns=8, bottom=1.0, rotation="image")
    image = _ttc_errors(cfg, list(turning_approach(W, H, FPS)), lambda att: Attitude(0.0))
    assert len(image) >= 8 * 20 and float(np.median(image)) < 0.25


def _rocking(w: int, h: int, fps: float, n: int, roll_deg: float, pitch_deg: float,
             approach_m: float | None = None, period_s: float = 1.2):
    """A textured scene seen by a body that rocks (roll and pitch, a sine of ``period_s``), as a
    quadrotor does starting and ending its moves: far away (nothing comes closer), or a wall
    ``approach_m`` away that the camera flies at 1 m/s. Yields ``(image, t, distance or None,
    attitude)``; the frames are the scene turned by the attitude's homography."""
    scene = texture((h * 3, w * 3), seed=5, blob_px=8.0)
    level = Attitude(0.0)
    for i in range(n):
        t = i / fps
        k = math.sin(2 * math.pi * t / period_s)
        att = Attitude(0.0, math.radians(pitch_deg) * k, math.radians(roll_deg) * k)
        turn = level.image_rotation(att, focal_px(w, 90.0), (w / 2.0, h / 2.0))
        z = None if approach_m is None else approach_m - t
        s = 1.0 if z is None else approach_m / z  # type: ignore[operator]
        zoom = np.array([[s, 0.0, w / 2 - s * 1.5 * w], [0.0, s, h / 2 - s * 1.5 * h],
                         [0.0, 0.0, 1.0]])
        img = cv2.warpPerspective(scene, turn @ zoom, (w, h), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REFLECT)
        yield img, t, z, att


@pytest.mark.parametrize("roll_deg, pitch_deg", [(10.0, 0.0), (0.0, -8.0), (10.0, -6.0)])
def test_a_body_that_rocks_before_a_far_scene_sees_no_cell_approach(roll_deg, pitch_deg):
    """The attitude's whole turn is taken out of the baseline frame (its homography): a roll
    turns the image about its centre and a pitch also spreads a wide frame's rows apart, which
    a shift leaves in (it read 21 and 155 cells approaching within 8 s here)."""
    pipe = Pipeline(load_toml("gaps"))
    close = []
    for img, t, _, att in _rocking(W, H, FPS, 60, roll_deg, pitch_deg):
        close += [(round(t, 2), round(ob.ttc_s, 1)) for ob in pipe.process(img, t, attitude=att)
                  .obstacles if ob.kind == "column" and ob.approaching and ob.ttc_s < 8.0]
    assert close == []


def test_the_window_ahead_takes_the_whole_turn_out_with_homography():
    """Flying at a wall 10 m away while the body rocks 10 degrees in roll and 6 in pitch: with
    ``course.rotation = "homography"`` (the gaps preset) the window ahead measures every frame
    and its time to contact is within 10 % (median); with the attitude's shift alone (``auto``)
    it misses some frames or reads them farther off."""
    def errors(rotation: str) -> tuple[int, float]:
        cfg = load_toml("gaps")
        cfg.course.rotation, cfg.course.foe = rotation, "centre"
        pipe = Pipeline(cfg)
        out = []
        for img, t, z, att in _rocking(W, H, FPS, 60, 10.0, -6.0, approach_m=10.0):
            out += [abs(ob.ttc_s - z) / z for ob in pipe.process(img, t, attitude=att).obstacles
                    if ob.kind == "ahead" and t >= 1.0 and math.isfinite(ob.ttc_s)]
        return len(out), float(np.median(out))

    n, err = errors("homography")
    assert n >= 40 and err < 0.1
    n_shift, err_shift = errors("auto")
    assert n_shift < 40 or err_shift > 2 * err


def test_the_stacked_match_scores_each_cell_as_matching_it_alone_at_each_scale():
    # cell_scores matches each cell once against its regions at every scale stacked; each
    # scale's score must be that of matching the cell's template in that scale's region alone
    # (OpenCV's correlation is float32: equal to 1e-4), border cells (a clipped search
    # region) and a cell not measured included
    from looming.perception.space import cell_scores

    now = texture((52, 160), seed=5, blob_px=3.0)
    bigs = [cv2.warpAffine(now, np.array([[1 / s, 0, 80 - 80 / s], [0, 1 / s, 45 - 45 / s]],
                                         np.float32), (160, 52), flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REPLICATE) for s in (1.0, 1.1, 1.2, 1.35)]
    bigs[2][:20, :30] = 90  # a plain patch: no window variance there
    edges, ys, m = np.linspace(0, 160, 17).round().astype(int), [0, 25, 50], 1
    cells = [(edges[i], edges[i + 1], ys[j], ys[j + 1]) for i in range(16) for j in range(2)]
    templs = [now[y0:y1, x0:x1] for x0, x1, y0, y1 in cells]
    ok = [c != 5 for c in range(len(cells))]
    got = cell_scores(bigs, templs, cells, ok, m)
    want = np.full_like(got, -1.0)
    for c, (x0, x1, y0, y1) in enumerate(cells):
        for k, big in enumerate(bigs):
            if ok[c]:
                region = big[max(0, y0 - m):min(52, y1 + m), max(0, x0 - m):min(160, x1 + m)]
                want[c, k] = cv2.matchTemplate(region, templs[c], cv2.TM_CCOEFF_NORMED).max()
    assert np.all(got[5] == -1.0)
    np.testing.assert_allclose(got, want, atol=1e-4)
    assert got[0, 0] > 0.99 and got[:, 3].mean() < got[:, 0].mean()  # what it measures
