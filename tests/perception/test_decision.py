import dataclasses
import math

import pytest

from looming.config import DecisionConfig
from looming.perception.decision import Controller, obstacle_threat, sector_threat
from looming.types import Command, Obstacle, Threat


def _ob(x, w, threat, width=300):
    return Obstacle(bbox_px=(x, 10, w, 50), centre_px=(x + w / 2, 35), n_points=10, threat=threat)


def test_sector_threat_follows_the_obstacle_position():
    cfg = DecisionConfig(centre_width=1 / 3)
    t = sector_threat([_ob(10, 40, 0.8)], 300, cfg)
    assert t.left == pytest.approx(0.8) and t.centre == 0 and t.right == 0
    t = sector_threat([_ob(130, 40, 0.8)], 300, cfg)
    assert t.centre == pytest.approx(0.8) and t.left == 0 and t.right == 0
    t = sector_threat([_ob(180, 40, 0.6)], 300, cfg)  # straddles centre and right
    assert t.centre == pytest.approx(0.3) and t.right == pytest.approx(0.3)  # half in each


def test_obstacle_threat_uses_only_the_cues_that_are_on():
    cfg = DecisionConfig(ttc_threat_s=2.0, flow_points_full=10)
    assert obstacle_threat(10, 1.0, True, False, float("inf"), cfg, True, True) == 1.0
    assert obstacle_threat(10, 1.0, True, False, float("inf"), cfg, False, True) == 0.0
    assert obstacle_threat(0, 0.0, False, True, 4.0, cfg, True, True) == pytest.approx(0.5)
    assert obstacle_threat(0, 0.0, False, True, 4.0, cfg, True, False) == 0.0


def test_clear_way_means_forward_at_cruise_speed():
    c = Controller(DecisionConfig(cruise_mps=1.0))
    out = c.decide(Threat(), [], 300, 0.0)
    assert out.command is Command.FORWARD and out.velocity.vx_mps == 1.0


def test_avoids_away_from_the_obstacle_and_holds_direction_then_returns():
    cfg = DecisionConfig(on_threshold=0.5, off_threshold=0.2, hold_s=1.0)
    c = Controller(cfg)
    obstacle_on_the_left_of_centre = [_ob(110, 30, 0.9)]
    out = c.decide(Threat(0.0, 0.9, 0.0), obstacle_on_the_left_of_centre, 300, 0.0)
    assert out.command is Command.RIGHT and out.velocity.vy_mps < 0  # FLU: right is -y
    # threat flickers between sides: no flip-flop while the centre is still threatened
    out = c.decide(Threat(0.3, 0.6, 0.4), [_ob(150, 30, 0.6)], 300, 0.1)
    assert out.command is Command.RIGHT
    # clear, but not for hold_s yet
    assert c.decide(Threat(), [], 300, 0.2).command is Command.RIGHT
    assert c.decide(Threat(), [], 300, 1.0).command is Command.RIGHT
    assert c.decide(Threat(), [], 300, 1.25).command is Command.FORWARD


@pytest.mark.parametrize("dx", [-1e-9, 0.0, 1e-9, -2.5, 2.5])
def test_a_threat_centred_in_the_frame_leaves_the_side_to_the_sectors(dx):
    # two obstacles whose centre of mass is the middle to rounding (as one time base against
    # another gives it): the freer sector decides, not the last digit
    obs = [_ob(100 + dx, 20, 0.6), _ob(180 + dx, 20, 0.6)]  # centres 110 and 190: mean 150
    for left, right, side in ((0.1, 0.2, Command.LEFT), (0.2, 0.1, Command.RIGHT)):
        c = Controller(DecisionConfig())
        assert c.decide(Threat(left, 0.9, right), obs, 300, 0.0).command is side


def test_switches_side_only_when_the_target_side_is_blocked_and_the_other_free():
    c = Controller(DecisionConfig())
    c.decide(Threat(0.0, 0.9, 0.0), [_ob(160, 30, 0.9)], 300, 0.0)
    assert c.state is Command.LEFT
    assert c.decide(Threat(0.9, 0.6, 0.0), [], 300, 0.1).command is Command.RIGHT


def test_stops_when_every_sector_is_blocked():
    c = Controller(DecisionConfig(stop_threshold=0.9))
    out = c.decide(Threat(0.95, 1.0, 0.92), [], 300, 0.0)
    assert out.command is Command.STOP and out.velocity.is_zero


def test_velocities_are_clamped_to_the_limits():
    c = Controller(DecisionConfig(cruise_mps=5.0, max_speed_mps=2.0))
    assert c.decide(Threat(), [], 300, 0.0).velocity.vx_mps == pytest.approx(2.0)


def test_by_default_one_frame_at_on_threshold_starts_an_avoidance():
    c = Controller(DecisionConfig())
    assert c.decide(Threat(0.0, 0.9, 0.0), [_ob(110, 30, 0.9)], 300, 0.0).command is Command.RIGHT


def test_confirm_needs_k_of_the_last_m_frames_at_on_threshold():
    cfg = DecisionConfig(confirm_frames=2, confirm_window=3)
    c = Controller(cfg)
    spike, calm = Threat(0.0, 0.9, 0.0), Threat(0.0, 0.1, 0.0)
    obs = [_ob(110, 30, 0.9)]
    assert c.decide(spike, obs, 300, 0.0).command is Command.FORWARD  # a single spike
    assert c.decide(calm, [], 300, 0.1).command is Command.FORWARD
    assert c.decide(calm, [], 300, 0.2).command is Command.FORWARD
    assert c.decide(spike, obs, 300, 0.3).command is Command.FORWARD  # the first spike is 3 ago
    assert c.decide(calm, [], 300, 0.4).command is Command.FORWARD
    assert c.decide(spike, obs, 300, 0.5).command is Command.RIGHT  # 2 of the last 3
    c.reset()
    assert c.decide(spike, obs, 300, 1.0).command is Command.FORWARD  # reset forgets them


def test_the_confirm_memory_holds_only_the_window():
    c = Controller(DecisionConfig())
    for k in range(50):
        c.decide(Threat(0.0, 0.9, 0.0), [_ob(110, 30, 0.9)], 300, 0.1 * k)
    assert len(c._above) == 1  # a long flight does not grow it


def _clock_frames(decision, obstacles_at, n, fps=10.0):
    """Run ``decision`` on ``n`` frames (300 x 200) whose course stage found
    ``obstacles_at(i)``; the commands."""
    import numpy as np

    from looming.perception.base import FrameState
    from looming.perception.course import CourseResult
    from looming.perception.tracking import _no_tracks

    out = []
    for i in range(n):
        frame = FrameState(np.zeros((200, 300), np.uint8), i / fps, 1 / fps)
        frame.results["tracking"] = _no_tracks()
        frame.results["course"] = CourseResult((150.0, 100.0), None, tuple(obstacles_at(i)))
        out.append(decision.process(frame).control.command)
    return out


@pytest.mark.parametrize("hold_on_view", [True, False])
def test_stepping_aside_the_avoidance_lasts_while_what_it_avoids_is_in_the_centre(hold_on_view):
    """The clock starts an avoidance for a car on the course; stepping aside, the car's points
    stay in the centre of the view off the course (they translate, no longer containing the
    FOE) and near by their flow. With ``hold_on_view`` the avoidance lasts until they leave the
    centre (then ``hold_s``); without it, it ends ``hold_s`` after the clock's risk fell."""
    from looming.config import Config
    from looming.perception.decision import Decision

    cfg = Config()
    cfg.decision.hold_on_view = hold_on_view
    car = Obstacle(bbox_px=(110, 60, 80, 60), centre_px=(150.0, 90.0), n_points=30, n_near=30,
                   near_fraction=1.0, near=True, scale=1.2, score=0.9, approaching=True,
                   ttc_s=1.0, on_course=True)

    clear_ahead = Obstacle(bbox_px=(112, 75, 75, 50), centre_px=(150.0, 100.0), n_points=0,
                           scale=1.0, score=0.9, approaching=False, ttc_s=math.inf,
                           on_course=True, kind="ahead")

    def seen(i):
        if i < 5:  # heading at it
            return [dataclasses.replace(car, ttc_s=1.0 - 0.1 * i)]
        if i < 60:  # beside the line of flight, still in the centre, near by its flow
            return [dataclasses.replace(car, on_course=False, approaching=False,
                                        ttc_s=math.inf, scale=1.0), clear_ahead]
        return [clear_ahead]  # passed

    commands = _clock_frames(Decision(cfg.decision), seen, 100)
    first = next(i for i, c in enumerate(commands) if c is not Command.FORWARD)
    back = next(i for i in range(first, 100) if commands[i] is Command.FORWARD)
    assert first <= 5
    hold = int(round(cfg.decision.hold_s * 10))
    if hold_on_view:
        assert back >= 60 + hold - 1  # until the car left the centre, then the hold
    else:
        # the clock's 1 s median turns clear, then the hold: the car still in the centre
        assert back <= 5 + int(round(cfg.decision.clock_window_s * 10)) + hold + 1 < 60


def test_without_the_expansion_cue_the_clock_gives_way_to_the_frames_threat():
    """flow-only mode (no proximity stage, no times to contact): the clock would never predict a
    contact, so the decision uses this frame's threat, and near points ahead still turn it."""
    from looming.config import Config
    from looming.perception.decision import Decision

    cfg = Config()
    assert cfg.decision.trigger == "clock"
    near = Obstacle(bbox_px=(110, 60, 80, 60), centre_px=(150.0, 90.0), n_points=30, n_near=30,
                    near_fraction=1.0, near=True, on_course=True)
    flow_only = _clock_frames(Decision(cfg.decision, use_expansion=False), lambda i: [near], 5)
    assert flow_only[0] is not Command.FORWARD
    with_clock = _clock_frames(Decision(cfg.decision), lambda i: [near], 5)
    assert all(c is Command.FORWARD for c in with_clock)  # the clock: no time to contact, no risk
