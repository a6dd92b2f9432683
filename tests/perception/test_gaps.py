"""The gaps strategy: free columns, a gap taken, hover-and-turn, the course regained."""

from __future__ import annotations

import dataclasses
import math

import pytest

from looming.config import Config, DecisionConfig, build
from looming.perception.decision import Controller, make_controller, sector_threat
from looming.perception.gaps import (
    GAP_MEMORY_S,
    RETURN_CLEAR_S,
    GapController,
    column_threat,
    free_runs,
    unknown_columns,
)
from looming.types import Command, Obstacle, Threat

W = 640  # px, 90 degrees: f = 320 px


def _ob(x0: int, x1: int, threat: float, ttc_s: float = 2.0) -> Obstacle:
    return Obstacle(bbox_px=(x0, 100, x1 - x0, 120), centre_px=((x0 + x1) / 2, 160),
                    n_points=30, approaching=True, ttc_s=ttc_s, threat=threat)


def _fly(c: GapController, obstacles: list[Obstacle], t0: float, t1: float,
         dt: float = 1 / 15) -> list:
    outs, t = [], t0
    cfg = c.cfg
    while t < t1:
        threat = sector_threat(obstacles, W, cfg)
        outs.append(c.decide(threat, obstacles, W, t))
        t += dt
    return outs


def test_columns_and_runs() -> None:
    col = column_threat([_ob(0, 320, 0.9), _ob(480, 560, 0.3)], W, 64)
    assert col[:32].min() == pytest.approx(0.9) and col[32:48].max() == 0.0
    assert col[48:56].max() == pytest.approx(0.3)
    assert free_runs(col >= 0.5) == [(32, 64)]


def test_the_strategy_is_chosen_by_name_and_the_thesis_keeps_its_sectors() -> None:
    assert isinstance(make_controller(DecisionConfig(strategy="sectors")), Controller)
    assert isinstance(make_controller(DecisionConfig(strategy="gaps")), GapController)
    assert build("thesis").decision.strategy == "sectors"
    assert Config().decision.strategy in ("sectors", "gaps")


def test_a_wall_with_a_gap_on_the_left_is_taken_and_the_move_is_bounded_by_it() -> None:
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6)
    c = GapController(cfg)
    # a wall 2 m ahead over the whole right and centre, free left of 20 degrees (x < 204 px)
    wall = [_ob(204, W, 1.0, ttc_s=2.0)]
    out = c.decide(sector_threat(wall, W, cfg), wall, W, 0.0)
    assert out.command is Command.LEFT and out.velocity.vy_mps > 0
    # the target: the footprint's edge at the wall's edge (its column's, x = 200 px) 2 m ahead
    edge = math.atan((W / 2 - 204) / 320.0)
    want = 2.0 * (W / 2 - 200) / 320.0 + 0.6
    assert c._target_y == pytest.approx(want, rel=0.02)
    # the wall's edge (0.73 m left of the start, 2 m ahead) moves right in the view as the
    # drone moves left; it goes forward once at the target with the way clear
    edge_y = 2.0 * math.tan(edge)
    outs, t = [], 1 / 15
    while t < 6.0:
        x0 = int(W / 2 - 320.0 * (edge_y - c.y_m) / 2.0)
        view = [_ob(x0, W, 1.0, ttc_s=2.0)] if x0 < W * 0.8 else []
        outs.append(c.decide(sector_threat(view, W, cfg), view, W, t))
        t += 1 / 15
    forward_at = next(i for i, o in enumerate(outs) if o.command is Command.FORWARD)
    assert c.y_m < want + 0.4  # bounded by the wall's visible edge, not by time
    assert forward_at > 0


def test_a_gap_off_the_axis_is_as_wide_as_its_edges_are_apart_at_the_obstacle_s_depth() -> None:
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6)
    c = GapController(cfg)
    # a wall 2 m ahead with a gap from 14 to 41 degrees right (x = 400-600 px): 0.5-1.75 m
    # right of the line of flight at the wall, 1.25 m across, where the footprint needs 1.2;
    # seen 27 degrees wide, where the footprint subtends 33 degrees straight ahead
    wall = [_ob(0, 400, 1.0, ttc_s=2.0), _ob(600, W, 1.0, ttc_s=2.0)]
    shift = c.gap_shift(sector_threat(wall, W, cfg), wall, W)
    assert shift is not None
    left, right = 2.0 * (W / 2 - 400) / 320.0, 2.0 * (W / 2 - 600) / 320.0
    assert right + 0.6 - 1e-9 <= shift <= left - 0.6 + 1e-9  # the footprint between the edges
    # 1.1 m across is too narrow
    wall = [_ob(0, 400, 1.0, ttc_s=2.0), _ob(580, W, 1.0, ttc_s=2.0)]
    assert c.gap_shift(sector_threat(wall, W, cfg), wall, W) is None


def test_a_gap_s_edges_stand_at_the_depth_of_what_bounds_each() -> None:
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6,
                         ttc_threat_s=3.0)
    c = GapController(cfg)
    # a fence's end 2 m ahead over the left and centre (x < 400 px: 0.5 m right of the line
    # of flight), a bin 5 m ahead from 37 degrees right (x = 560 px): at the fence's depth the
    # two would be 1.0 m apart, too narrow for the footprint; the bin, at its own depth, stands
    # 3.75 m right, and the gap between them is taken with the footprint past the fence's end
    view = [_ob(0, 400, 1.0, ttc_s=2.0), _ob(560, W, 1.0, ttc_s=5.0)]
    shift = c.gap_shift(sector_threat(view, W, cfg), view, W)
    assert shift is not None
    fence, b = 2.0 * (W / 2 - 400) / 320.0, 5.0 * (W / 2 - 560) / 320.0
    assert b + 0.6 <= shift <= fence - 0.6 + 1e-9
    assert shift == pytest.approx(fence - 0.6)  # the least move
    # the bin as near as the fence: no gap
    view = [_ob(0, 400, 1.0, ttc_s=2.0), _ob(560, W, 1.0, ttc_s=2.0)]
    assert c.gap_shift(sector_threat(view, W, cfg), view, W) is None


def test_everything_blocked_hovers_then_turns_toward_the_course() -> None:
    cfg = DecisionConfig(strategy="gaps", stop_hover_s=0.5, scan_yaw_rate_radps=0.5)
    c = GapController(cfg)
    full = [_ob(0, W, 1.0)]
    outs = _fly(c, full, 0.0, 0.4)
    assert all(o.command is Command.STOP for o in outs)
    assert all(o.velocity.vx_mps == 0 and o.velocity.vy_mps == 0 for o in outs)
    assert all(o.velocity.yaw_rate_radps == 0 for o in outs)  # hovering first
    outs = _fly(c, full, 0.4, 1.5)
    assert outs[-1].command is Command.STOP and abs(outs[-1].velocity.yaw_rate_radps) > 0.4
    assert c.yaw_rad != 0.0
    # the view opens: it turns on until what blocked it is at the view's edge (45 degrees), then
    # flies along its new heading; past the obstacle, it turns back to the course
    outs = _fly(c, [], 1.5, 20.0)
    go = next(i for i, o in enumerate(outs) if o.command is Command.FORWARD)
    assert outs[go].velocity.vx_mps > 0 and outs[go].velocity.yaw_rate_radps == 0.0
    assert all(o.command is Command.STOP for o in outs[:go])
    assert abs(c.yaw_rad) < math.radians(3.0)


def test_back_to_the_course_once_past_the_obstacle() -> None:
    cfg = DecisionConfig(strategy="gaps", pass_depth_m=1.0, return_lateral_mps=0.4)
    c = GapController(cfg)
    tree = [_ob(300, 380, 1.0, ttc_s=2.0)]  # narrow, just right of the centre
    _fly(c, tree, 0.0, 0.3)
    assert c.state is Command.LEFT
    _fly(c, [], 0.3, 3.0)
    y_max = c.y_m
    assert 0.5 < y_max < 2.0
    # forward at cruise; no return before the obstacle's distance and depth are flown
    outs = _fly(c, [], 3.0, 4.0)
    assert all(o.command is Command.FORWARD and o.velocity.vy_mps == 0 for o in outs[:5])
    outs = _fly(c, [], 4.0, 12.0)
    assert any(o.velocity.vy_mps < 0 for o in outs)  # sliding back right, toward y = 0
    assert abs(c.y_m) < 0.15
    # ... unless the side it would slide to is threatened
    c2 = GapController(cfg)
    _fly(c2, tree, 0.0, 0.3)
    _fly(c2, [], 0.3, 7.0)
    blocked_right = c2.decide(Threat(0.0, 0.0, 0.9), [], W, 7.0)
    assert blocked_right.velocity.vy_mps == 0.0


def _cell(x0: int, x1: int, y: int, ttc_s: float, on_course: bool = False) -> Obstacle:
    """A cell of the space stage: approaching when ``ttc_s`` is finite."""
    return Obstacle(bbox_px=(x0, y, x1 - x0, 100), centre_px=((x0 + x1) / 2, y + 50),
                    n_points=0, scale=1.2, score=0.9, approaching=math.isfinite(ttc_s),
                    ttc_s=ttc_s, on_course=on_course, kind="column")


def test_a_cell_beside_the_way_blocks_its_columns_and_an_unseen_column_is_no_gap() -> None:
    # a parked car beside the way (off the course: no threat) still blocks a move to it
    beside = [_cell(0, 160, 100, 2.0)]
    assert column_threat(beside, W, 64).max() == 0.0
    col = column_threat(beside, W, 64, ttc_threat_s=2.0)
    assert col[:16].min() == pytest.approx(1.0) and col[16:].max() == 0.0
    # the lower cells seen: left half measured clear, right half not measured at all
    cells = [_cell(x, x + 40, 100, math.inf) for x in range(0, 320, 40)]
    cells += [_cell(x, x + 40, 0, math.inf) for x in range(0, 640, 40)]  # upper cells only
    unknown = unknown_columns(cells, W, 64)
    assert not unknown[:32].any() and unknown[32:].all()
    assert not unknown_columns([_ob(0, 100, 1.0)], W, 64).any()  # no cells: nothing unknown
    # so with the centre blocked, the only way is to the left
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0)
    c = GapController(cfg)
    wall = [_ob(300, 340, 1.0), *cells]
    shift = c.gap_shift(sector_threat(wall, W, cfg), wall, W)
    assert shift is not None and shift > 0


def test_a_chosen_gap_is_kept_when_its_side_looks_worse_on_the_way() -> None:
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0)
    c = GapController(cfg)
    wall = [_ob(204, W, 1.0, ttc_s=2.0)]
    assert c.decide(sector_threat(wall, W, cfg), wall, W, 0.0).command is Command.LEFT
    # the gap's edge comes into the left sector: the thesis's rule would turn right
    out = c.decide(Threat(0.9, 0.9, 0.1), [], W, 1 / 15)
    assert out.command is Command.LEFT and out.velocity.vy_mps > 0
    thesis = Controller(cfg)
    thesis.decide(sector_threat(wall, W, cfg), wall, W, 0.0)
    assert thesis.decide(Threat(0.9, 0.9, 0.1), [], W, 1 / 15).command is Command.RIGHT


def test_a_return_goes_on_steadily_and_waits_for_a_side_that_flickers() -> None:
    # the stages that measure expansion need a steady motion: a return that stopped and went
    # on with each flicker of a side's threat between off_ and on_threshold left them blind
    cfg = DecisionConfig(strategy="gaps", pass_depth_m=1.0, return_lateral_mps=0.4)
    c = GapController(cfg)
    _fly(c, [_ob(280, 380, 1.0, ttc_s=2.0)], 0.0, 0.3)
    _fly(c, [], 0.3, 5.0)
    # far enough off the course that the slide goes at return_lateral_mps throughout
    assert c.y_m > 0.75 and c.decide(Threat(), [], W, 5.0).velocity.vy_mps < 0  # returning
    flicker = [Threat(0.0, 0.0, 0.35 if i % 2 else 0.0) for i in range(12)]
    vys = [c.decide(th, [], W, 5.0 + (i + 1) / 15).velocity.vy_mps
           for i, th in enumerate(flicker)]
    assert all(v == pytest.approx(vys[0]) and v < 0 for v in vys)
    # over on_threshold it stops; it begins again once that side has stayed under
    # off_threshold for a second (a threat that flickers off for a frame is still there)
    assert c.decide(Threat(0.0, 0.0, 0.6), [], W, 6.0).velocity.vy_mps == 0.0
    assert c.decide(Threat(0.0, 0.0, 0.35), [], W, 6.1).velocity.vy_mps == 0.0
    assert c.decide(Threat(0.0, 0.0, 0.0), [], W, 6.2).velocity.vy_mps == 0.0
    assert c.decide(Threat(0.0, 0.0, 0.1), [], W, 7.0).velocity.vy_mps == 0.0
    assert c.decide(Threat(0.0, 0.0, 0.1), [], W, 7.2).velocity.vy_mps < 0


def test_no_gap_back_toward_what_the_last_avoidance_passed_until_it_is_behind() -> None:
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, pass_depth_m=2.0)
    c = GapController(cfg)
    _fly(c, [_ob(300, 380, 1.0, ttc_s=2.0)], 0.0, 0.3)  # a car just right of the centre
    assert c.state is Command.LEFT
    _fly(c, [], 0.3, 3.0)  # passed it on the left, flying on beside it
    assert c.state is Command.FORWARD and c.x_m < 2.0 + 2.0  # not past it yet
    # the next car, with a gap on either side; the right one is the cheaper (back toward the
    # course) but leads into the car beside, out of view: it goes left
    ahead = [_ob(140, 520, 1.0, ttc_s=2.0)]
    assert c.decide(sector_threat(ahead, W, cfg), ahead, W, 3.0).command is Command.LEFT
    assert c._target_y is not None and c._target_y > c.y_m
    # once past, the cheaper gap is taken again
    fresh = GapController(cfg)
    fresh.y_m = c.y_m
    assert fresh.decide(sector_threat(ahead, W, cfg), ahead, W, 0.0).command is Command.RIGHT


def _past_a_tree(x0: int, x1: int) -> tuple[DecisionConfig, GapController]:
    """A gaps controller that went round a tree seen between columns x0 and x1 and flew on
    past it for 5 s (the slide back to the course is due)."""
    cfg = DecisionConfig(strategy="gaps", pass_depth_m=1.0, return_lateral_mps=0.4,
                         ttc_threat_s=2.0)
    c = GapController(cfg)
    _fly(c, [_ob(x0, x1, 1.0, ttc_s=2.0)], 0.0, 0.3)
    _fly(c, [], 0.3, 5.0)
    return cfg, c


def test_the_slide_back_waits_for_what_the_space_stage_sees_on_its_way() -> None:
    cfg, c = _past_a_tree(300, 380)  # left round a tree
    assert c.y_m > 0.5  # left of the course, past the tree: the slide back goes right
    # a tree 1.5 s ahead, right of the centre (off the course, so no threat of its own) and
    # within the slide's reach: the slide waits; on the far left it does not
    right = [_cell(360, 440, 100, 1.5)]
    assert c.decide(sector_threat(right, W, cfg), right, W, 5.0).velocity.vy_mps == 0.0
    # once beside the drone the tree is out of view, and the slide still waits until the drone
    # has flown past its depth (1.5 s at 1 m/s) and pass_depth_m (1 m), then goes
    x_seen = c.x_m
    outs = _fly(c, [], 5.0 + 1 / 15, 8.0)
    xs_sliding = [i for i, o in enumerate(outs) if o.velocity.vy_mps < 0]
    assert xs_sliding, "the slide back never began"
    first = xs_sliding[0]
    assert 2.5 - 0.2 <= (first + 1) / 15 * cfg.cruise_mps <= 2.5 + RETURN_CLEAR_S + 0.3
    assert c.x_m > x_seen + 2.5
    _, c = _past_a_tree(300, 380)
    left = [_cell(0, 80, 100, 1.5)]
    assert c.decide(sector_threat(left, W, cfg), left, W, 5.1).velocity.vy_mps < 0
    # ... nor for the tree when it is further than ttc_threat_s
    _, c = _past_a_tree(300, 380)
    far = [_cell(360, 440, 100, 4.0)]
    assert c.decide(sector_threat(far, W, cfg), far, W, 5.2).velocity.vy_mps < 0
    # ... nor for one far to the right, beyond where the slide back reaches at its depth
    _, c = _past_a_tree(300, 380)
    wide = [_cell(600, 640, 100, 1.9)]  # 41 degrees right, 1.9 m ahead: 1.6 m right
    assert c.y_m + cfg.footprint_m < 1.9 * math.tan(math.atan(280 / 320))
    assert c.decide(sector_threat(wide, W, cfg), wide, W, 5.2).velocity.vy_mps < 0


def test_a_scan_turns_within_scan_max_deg_of_the_course_wherever_it_starts() -> None:
    cfg = DecisionConfig(strategy="gaps", stop_hover_s=0.2, scan_yaw_rate_radps=0.5,
                         scan_max_deg=75.0)
    c = GapController(cfg)
    c.yaw_rad = math.radians(60.0)  # the last scan left the heading 60 degrees to the left
    full = [_ob(0, W, 1.0)]
    _fly(c, full, 0.0, 30.0)  # blocked all along: it looks both ways, again and again
    assert c.state is Command.STOP
    yaws = []
    t = 30.0
    while t < 60.0:
        c.decide(sector_threat(full, W, cfg), full, W, t)
        yaws.append(c.yaw_rad)
        t += 1 / 15
    assert max(abs(y) for y in yaws) < math.radians(75.0 + 5.0)
    assert min(yaws) < 0 < max(yaws)  # both ways about the course


def test_the_slide_back_waits_for_a_group_of_points_beside_the_course() -> None:
    # a low crate left of the course: below the space stage's strips, seen only as a group of
    # tracked points, off the course (the decision gives it no threat) and expanding
    cfg, c = _past_a_tree(260, 340)  # right round a tree
    assert c.y_m < -0.5  # right of the course, past the tree: the slide back goes left
    crate = [Obstacle(bbox_px=(100, 220, 150, 120), centre_px=(175, 280), n_points=12,
                      approaching=True, ttc_s=1.5, threat=0.0, on_course=False)]
    assert c.decide(sector_threat(crate, W, cfg), crate, W, 5.0).velocity.vy_mps == 0.0
    # the same crate on the other side is no reason to wait
    cfg, c = _past_a_tree(260, 340)
    right = [Obstacle(bbox_px=(460, 220, 150, 120), centre_px=(535, 280), n_points=12,
                      approaching=True, ttc_s=1.5, threat=0.0, on_course=False)]
    assert c.decide(sector_threat(right, W, cfg), right, W, 5.1).velocity.vy_mps > 0


def test_after_a_hover_and_turn_it_flies_on_slowly_until_the_stages_have_measured() -> None:
    # turning on the spot, nothing expands: the camera has measured nothing along the new
    # heading, and what stands there close (a parked car beside the street) is seen only after
    # about a second of forward motion. It flies that stretch at part of the cruise speed.
    from looming.perception.gaps import PROBE_FRACTION, PROBE_S

    cfg = DecisionConfig(strategy="gaps", stop_hover_s=0.5, scan_yaw_rate_radps=0.5)
    c = GapController(cfg)
    _fly(c, [_ob(0, W, 1.0)], 0.0, 1.5)
    assert c.state is Command.STOP
    outs = _fly(c, [], 1.5, 12.0)
    go = next(i for i, o in enumerate(outs) if o.command is Command.FORWARD)
    since = [(i - go) / 15 for i in range(len(outs))]  # s since it flew on
    slow = [o.velocity.vx_mps for o, t in zip(outs, since, strict=True)
            if 0 <= t < PROBE_S - 0.1]
    later = [o.velocity.vx_mps for o, t in zip(outs, since, strict=True) if t > PROBE_S + 0.1]
    assert slow and all(v == pytest.approx(PROBE_FRACTION * cfg.cruise_mps) for v in slow)
    assert later and all(v == pytest.approx(cfg.cruise_mps) for v in later)
    assert all(o.command is Command.FORWARD for o in outs[go:])


def test_a_group_of_points_beside_the_way_ahead_bounds_the_gap_it_reaches_into() -> None:
    # the thesis's first car broadside 2.7 s ahead: the window ahead and the space stage's cells
    # see its cabin across the centre (240-400 px); right of the cabin its boot is lower than
    # the cells' middle, so they read the trees beyond (far); the corners tracked on the car
    # reach to 510 px, approaching in 2.85 s, off the course (no threat of their own)
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6)
    cabin = [_cell(x, x + 40, 100, 3.0, on_course=True) for x in range(240, 400, 40)]
    cabin = [dataclasses.replace(o, threat=1.0) for o in cabin]
    left = [_cell(x, x + 40, 100, 3.0) for x in range(0, 240, 40)]
    far = [_cell(x, x + 40, 100, math.inf) for x in range(400, 640, 40)]
    car = Obstacle(bbox_px=(0, 142, 510, 170), centre_px=(255, 227), n_points=50,
                   approaching=True, ttc_s=2.85, threat=0.0, on_course=False)
    seen = [*cabin, *left, *far]
    c = GapController(cfg)
    without = c.gap_shift(sector_threat(seen, W, cfg), seen, W)
    assert without is not None and without < 0  # to the right, past the cabin's edge
    with_car = c.gap_shift(sector_threat([*seen, car], W, cfg), [*seen, car], W)
    assert with_car is not None
    # past the corners' edge (510 px, 31 degrees right at 2.7 m: 1.6 m) with the footprint
    edge_m = 2.7 * math.tan(math.atan((510 - W / 2) / 320.0))
    assert with_car < -(edge_m + 0.5) < without
    # a group further off than ttc_threat_s leaves the gap where the cells put it
    later = dataclasses.replace(car, ttc_s=cfg.ttc_threat_s + 1.0)
    assert c.gap_shift(sector_threat([*seen, later], W, cfg), [*seen, later], W) == \
        pytest.approx(without)


def test_after_a_hover_and_turn_the_heading_comes_back_at_the_obstacles_depth() -> None:
    # stopped 2 m before what blocked the whole view, it turns until that view's edge and the
    # footprint are behind it and flies the new heading; at the obstacle's depth the footprint
    # is beside its end, so it turns back to the course's heading there, and slides back to
    # the course only pass_depth_m further on
    cfg = DecisionConfig(strategy="gaps", stop_hover_s=0.5, scan_yaw_rate_radps=0.5,
                         pass_depth_m=2.0, cruise_mps=1.0)
    c = GapController(cfg)
    _fly(c, [_ob(0, W, 1.0, ttc_s=2.0)], 0.0, 1.5)
    assert c.state is Command.STOP
    x_stop, y_stop, t, seen = c.x_m, c.y_m, 1.5, []
    while t < 30.0:
        out = c.decide(Threat(0.0, 0.0, 0.0), [], W, t)
        seen.append((c.x_m, c.y_m, c.yaw_rad, out))
        t += 1 / 15
    go = next(i for i, s in enumerate(seen) if s[3].command is Command.FORWARD)
    turned = seen[go][2]
    assert turned > math.radians(45.0)
    back = next(i for i, s in enumerate(seen) if i > go and s[3].velocity.yaw_rate_radps < 0)
    assert x_stop + 2.0 - 0.1 <= seen[back][0] < x_stop + 2.0 + 0.2
    # the offset there is the heading's over the depth, not over the depth and pass_depth_m
    assert seen[back][1] - y_stop == pytest.approx(2.0 * math.tan(turned), abs=0.3)
    slide = next(i for i, s in enumerate(seen) if abs(s[3].velocity.vy_mps) > 0)
    assert seen[slide][0] >= x_stop + 2.0 + 2.0 - 0.1
    assert abs(c.yaw_rad) < math.radians(3.0)


def test_off_the_course_no_gap_toward_it_while_what_was_seen_beside_is_not_passed() -> None:
    cfg, c = _past_a_tree(300, 380)  # left round a tree, past it: the slide back goes right
    assert c.y_m > 0.5
    # a crate 1.5 s ahead, right of the centre, within the slide's way: the slide waits
    crate = [_cell(360, 440, 100, 1.5)]
    c.decide(sector_threat(crate, W, cfg), crate, W, 5.0)
    # a car ahead with a gap on either side, the crate now beside, out of view: the gap
    # toward the course (right, the cheaper) leads into the crate; it goes left
    car = [_ob(140, 520, 1.0, ttc_s=2.0)]
    c._side_until = -math.inf  # the thesis's side memory (left, the tree's side) spent
    assert c.decide(sector_threat(car, W, cfg), car, W, 5.1).command is Command.LEFT
    # with nothing seen beside, the cheaper gap back toward the course is taken
    _, fresh = _past_a_tree(300, 380)
    fresh._side_until = -math.inf
    assert fresh.decide(sector_threat(car, W, cfg), car, W, 5.1).command is Command.RIGHT
    # and with no gap away from the course, the one toward it is still taken (no stop)
    _, c = _past_a_tree(300, 380)
    c.decide(sector_threat(crate, W, cfg), crate, W, 5.0)
    c._side_until = -math.inf
    left_wall = [_ob(0, 520, 1.0, ttc_s=2.0)]
    assert c.decide(sector_threat(left_wall, W, cfg), left_wall, W, 5.1).command is Command.RIGHT


def test_turned_a_sideways_move_goes_the_gap_s_shift_across_the_heading() -> None:
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6,
                         settle_s=0.0)
    c = GapController(cfg)
    c.yaw_rad = math.radians(60.0)  # after a hover and turn
    # a car 2 m ahead over the centre and the left; the way is right of x = 400 px
    car = [_ob(0, 400, 1.0, ttc_s=2.0)]
    assert c.decide(sector_threat(car, W, cfg), car, W, 0.0).command is Command.RIGHT
    shift = c.gap_shift(sector_threat(car, W, cfg), car, W)
    assert shift is not None and shift < -0.5
    x0, y0, t = c.x_m, c.y_m, 1 / 15
    while c.state is Command.RIGHT and t < 10.0:
        c.decide(Threat(), [], W, t)
        t += 1 / 15
    assert c.state is Command.FORWARD
    # the move is the shift across the heading (1/15 s of it a frame: one frame's overshoot),
    # not the shift across the course, which at 60 degrees is twice as far and half of it back
    # along the course
    moved = math.hypot(c.x_m - x0, c.y_m - y0)
    assert moved == pytest.approx(abs(shift), abs=cfg.avoid_lateral_mps / 15 + 0.06)


def test_turned_the_depths_count_along_the_course() -> None:
    # after a hover and turn to 60 degrees, a car 2 m ahead along the heading stands 1 m further
    # along the course: once the move past it is done, the heading comes back there (not 2 m
    # and pass_depth_m further on, which along 60 degrees is 8 m of flight further from the
    # course), and the slide back waits until pass_depth_m beyond that
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6,
                         settle_s=0.0, pass_depth_m=2.0)
    c = GapController(cfg)
    c.yaw_rad = math.radians(60.0)
    car = [_ob(0, 400, 1.0, ttc_s=2.0)]
    assert c.decide(sector_threat(car, W, cfg), car, W, 0.0).command is Command.RIGHT
    x0, t, back = c.x_m, 1 / 15, None
    while t < 20.0 and back is None:
        out = c.decide(Threat(), [], W, t)
        if out.command is Command.FORWARD and out.velocity.yaw_rate_radps < 0:
            back = c.x_m
        t += 1 / 15
    assert back is not None
    assert x0 + 2.0 * math.cos(math.radians(60.0)) - 0.1 <= back < x0 + 2.0
    assert c._return_after_x == pytest.approx(x0 + 1.0 + 2.0)


def test_a_column_not_measured_lies_at_the_depth_of_its_measured_neighbour() -> None:
    # the fence's mouth: the fence's end 2 m ahead over the left and centre (to 240 px, 0.5 m
    # left of the line of flight), measured free beyond it to 420 px, then columns the space
    # stage did not measure (plain), and at the view's edge the fence's far part 3.2 s away
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6)
    fence = [dataclasses.replace(_cell(x, x + 40, 100, 2.0, on_course=True), threat=1.0)
             for x in range(0, 240, 40)]
    free = [_cell(x, x + 20, 100, math.inf) for x in range(240, 420, 20)]
    far = [_cell(560, 640, 100, 3.2)]
    seen = [*fence, *free, *far]
    assert unknown_columns(seen, W)[42:56].all()
    c = GapController(cfg)
    shift = c.gap_shift(sector_threat(seen, W, cfg), seen, W)
    # at the fence's depth the unmeasured edge (420 px) would stand 0.6 m right, and the
    # footprint would not fit; at the far part's depth it stands 1.0 m right, and it does
    assert shift is not None
    assert 3.2 * (W / 2 - 420) / 320.0 + 0.6 <= shift <= 2.0 * (W / 2 - 240) / 320.0 - 0.6


def test_the_slide_back_waits_for_what_its_near_edge_puts_in_its_way() -> None:
    # left of the course (0.85 m), the slide back goes right and reaches 1.45 m right with the
    # footprint: a cell from 30 to 41 degrees right, 1.9 s ahead (off the course), has its near
    # edge 1.1 m right of the line of flight and its far edge 1.65 m. Its near edge is in the
    # slide's way: once it is beside, out of view, the slide waits until the drone has flown
    # past its depth and pass_depth_m (1 m)
    cfg, c = _past_a_tree(300, 380)
    x0 = int(W / 2 + 320 * math.tan(math.radians(30.0)))
    assert 1.9 * (x0 - W / 2) / 320.0 < c.y_m + cfg.footprint_m < 1.9 * (600 - W / 2) / 320.0
    cell = [_cell(x0, 600, 100, 1.9)]
    c.decide(sector_threat(cell, W, cfg), cell, W, 5.0)
    x_seen = c.x_m
    outs = _fly(c, [], 5.0 + 1 / 15, 9.0)
    first = next(i for i, o in enumerate(outs) if o.velocity.vy_mps < 0)
    assert (first + 1) / 15 * cfg.cruise_mps >= 1.9 + 1.0 - 0.2
    assert c.x_m > x_seen + 2.9


def test_a_move_under_way_keeps_its_target_and_goes_on_while_the_centre_is_blocked() -> None:
    # moving sideways, what the camera sees translates and its parallax reads as growth: the
    # target set at the start is not re-aimed on the way; the move goes on past it while the
    # centre stays blocked, and ends once the centre is clear
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6,
                         settle_s=0.0)
    c = GapController(cfg)
    wall = [_ob(204, W, 1.0, ttc_s=2.0)]
    assert c.decide(sector_threat(wall, W, cfg), wall, W, 0.0).command is Command.LEFT
    target = c._target_y
    assert target is not None
    wider = [_ob(100, W, 1.0, ttc_s=1.0)]  # a growth the move's parallax gives
    t = 1 / 15
    while c._across() < target + 0.3:
        assert c.decide(sector_threat(wider, W, cfg), wider, W, t).command is Command.LEFT
        assert c._target_y == pytest.approx(target)
        t += 1 / 15
    outs = _fly(c, [], t, t + 1.0)
    assert outs[-1].command is Command.FORWARD


def _wall_with_its_gap_at_the_view_s_edge() -> list[Obstacle]:
    """A wall 2 m ahead from 0.5 m left of the line of flight (x = 160 px) to the right; left
    of it the space stage measured the band about the horizon from x = 40 to 160 px, clear,
    and not at the view's edge (x < 40 px): the footprint beside the wall's end reaches out
    of what is seen clear."""
    cells = [_cell(x, x + 40, 0, math.inf) for x in range(0, W, 40)]
    cells += [_cell(x, x + 40, 100, math.inf) for x in range(40, 160, 40)]
    return [_ob(160, W, 1.0, ttc_s=2.0), *cells]


def test_an_avoidance_that_sees_no_gap_takes_the_one_seen_a_moment_before() -> None:
    # approaching, the wall's end was 1.0 m left of the line of flight at 4 m (x = 240 px):
    # the footprint fits beside it, 1.6 m left; at 2 m, where the avoidance begins, the same
    # place is at the view's edge and not seen clear. Without the memory it hovers and turns
    cfg = DecisionConfig(strategy="gaps", cruise_mps=1.0, hfov_deg=90.0, footprint_m=0.6,
                         ttc_threat_s=3.0)
    far = [_ob(240, W, 0.4, ttc_s=4.0)]  # under on_threshold: flying on
    near = _wall_with_its_gap_at_the_view_s_edge()
    c = GapController(cfg)
    assert c.gap_shift(sector_threat(near, W, cfg), near, W) is None
    outs = _fly(c, far, 0.0, 0.4)
    assert all(o.command is Command.FORWARD for o in outs)
    out = c.decide(sector_threat(near, W, cfg), near, W, 0.4)
    assert out.command is Command.LEFT
    assert c._target_y == pytest.approx(4.0 * 80 / 320 + 0.6, abs=0.05)
    # seen longer ago than GAP_MEMORY_S (the view clear since): no gap, a hover
    c = GapController(cfg)
    _fly(c, far, 0.0, 0.4)
    _fly(c, [], 0.4, 0.4 + GAP_MEMORY_S + 0.2)
    t = 0.4 + GAP_MEMORY_S + 0.2
    assert c.decide(sector_threat(near, W, cfg), near, W, t).command is Command.STOP
    # seen on one frame of the last GAP_MEMORY_S only: noise, a hover
    c = GapController(cfg)
    _fly(c, [], 0.0, 0.4)
    _fly(c, far, 0.4, 0.45)
    assert c.decide(sector_threat(near, W, cfg), near, W, 0.5).command is Command.STOP
    # seen on every frame, but left and right by turns: no gap seen steadily, a hover
    mirrored = [_ob(0, W - 240, 0.4, ttc_s=4.0)]  # the same wall's end, right of the way
    c = GapController(cfg)
    t = 0.0
    for k in range(7):
        view = far if k % 2 == 0 else mirrored
        assert c.decide(sector_threat(view, W, cfg), view, W, t).command is Command.FORWARD
        t += 1 / 15
    assert c.decide(sector_threat(near, W, cfg), near, W, t).command is Command.STOP
