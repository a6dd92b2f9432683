"""The overlay shows what the collision course does: the window ahead in magenta with a cross
at the FOE, obstacles off the course thin and grey."""

import math

import numpy as np

from looming.types import Command, ControlOutput, FrameResult, Obstacle, Threat, Velocity
from looming.viz.overlay import GREY, MAGENTA, draw


def _result(obstacles):
    empty = np.empty((0, 2), np.float32)
    return FrameResult(frame=0, t_s=0.0, mask=None, points=empty, prev_points=empty,
                       near=np.zeros(0, bool), features=empty, clusters=(),
                       obstacles=tuple(obstacles), threat=Threat(),
                       control=ControlOutput(Command.FORWARD, Velocity(1.0, 0.0, 0.0, 0.0)),
                       timings_ms={}, reset=False)


def _has(img, colour, box):
    x, y, w, h = box
    edge = np.concatenate([img[y, x:x + w], img[y + h, x:x + w], img[y:y + h, x], img[y:y + h, x + w]])
    return bool((edge == colour).all(axis=1).mean() > 0.6)  # labels may cover an edge


def test_the_window_ahead_and_what_is_passed_are_drawn_apart():
    ahead = Obstacle(bbox_px=(120, 90, 80, 60), centre_px=(160.0, 120.0), n_points=0, scale=1.1,
                     score=0.9, approaching=True, ttc_s=5.0, on_course=True, kind="ahead")
    passed = Obstacle(bbox_px=(240, 40, 60, 50), centre_px=(270.0, 65.0), n_points=12,
                      scale=1.3, score=0.9, approaching=True, ttc_s=1.5, on_course=False)
    hit = Obstacle(bbox_px=(20, 150, 50, 40), centre_px=(45.0, 170.0), n_points=12, scale=1.3,
                   score=0.9, approaching=True, ttc_s=1.5, on_course=True)
    img = draw(np.full((240, 320), 90, np.uint8), _result([ahead, passed, hit]))
    assert _has(img, MAGENTA, ahead.bbox_px)
    # the cross at the FOE (anti-aliased: near magenta)
    assert (np.abs(img[120, 154:167].astype(int) - MAGENTA).max(axis=1) < 80).sum() >= 10
    assert _has(img, GREY, passed.bbox_px) and not _has(img, MAGENTA, passed.bbox_px)
    assert _has(img, (0, 0, 255), hit.bbox_px)  # on the course and approaching: red
    assert math.isfinite(ahead.ttc_s)
