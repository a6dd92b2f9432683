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
