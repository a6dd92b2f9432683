"""Every rule of docs/fly.md "Never fly blind", flown in closed loop: the simulator's camera and
dynamics go through the one flight loop and its fail-safe, in simulated time, with faults
injected from the scenario's [[faults]] tables."""

from __future__ import annotations

import pytest

pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (pip install 'looming[sim]')")

from looming.config import Config  # noqa: E402
from looming.sim import runner  # noqa: E402
from looming.sim.scenario import ScenarioError, parse  # noqa: E402

#: a clear field (backdrop trees only): the pipeline says forward, so any hover is the fail-safe's
OPEN = """
name = "open"
description = "an open field for fault tests"

[drone]
start = [0.0, 0.0, 1.0]
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 30.0
max_time_s = {max_time}

[camera]
width = 320
height = 180
hfov_deg = 90.0
fps = 15.0
latency_s = 0.067
noise_std = 2.0

[scene]
backdrop_trees = 8

[randomize]
seed = 3
"""

STALE_S, LAND_S = 0.3, 1.0
#: the fail-safe reacts at the first command tick after the rule fires (20 Hz), and frames come
#: at 15 fps: this much later than the rule's own time at most, s
SLACK_S = 1 / 15 + 1 / 20 + 1e-6


def cfg() -> Config:
    c = Config()
    c.safety.stale_after_s, c.safety.land_after_s = STALE_S, LAND_S
    return c


def fly(faults: str = "", max_time: float = 4.0, **kwargs):  # type: ignore[no-untyped-def]
    sc = parse(OPEN.format(max_time=max_time) + faults, "open.toml")
    return runner.fly(sc, 0, config=cfg(), **kwargs)


def changes(res) -> list[tuple[float, str]]:  # type: ignore[no-untyped-def]
    return [(t, h) for t, h, _ in res.failsafe["health_changes"]]


def received_between(res, t0: float, t1: float) -> list[list[float]]:  # type: ignore[no-untyped-def]
    """Set-points the vehicle received in [t0, t1)."""
    return [v for t, v in res.failsafe["received"] if t0 <= t < t1]


def forward_mps_at(res, t: float) -> float:  # type: ignore[no-untyped-def]
    """The forward set-point the vehicle held at ``t``."""
    held = [v for tr, v in res.failsafe["received"] if tr <= t]
    return held[-1][0] if held else 0.0


def fault(kind: str, start_s: float, duration_s: float, extra: str = "") -> str:
    return f"""
[[faults]]
kind = "{kind}"
start_s = {start_s}
duration_s = {duration_s}
{extra}
"""


def test_fresh_frames_fly_the_controllers_command() -> None:
    res = fly(max_time=2.0)
    assert res.end == "timeout"
    # waiting for the first frame, then ok until the time limit ends the flight (landing)
    assert [h for _, h in changes(res)] == ["stale", "ok", "landing"]
    assert changes(res)[1][0] <= 2 / 15 + SLACK_S              # the first frame (1 frame latency)
    assert forward_mps_at(res, 1.9) == pytest.approx(1.0)
    assert res.path[-1][1] > 1.0                               # it flew


@pytest.mark.parametrize("kind,extra", [("drop", ""), ("frozen", ""), ("black", ""),
                                        ("white", ""), ("latency", "latency_s = 0.6")],
                         ids=["stall", "frozen", "black", "white", "latency"])
def test_no_fresh_frame_hovers_at_once_and_never_sends_forward(kind: str, extra: str) -> None:
    start, dur = 1.0, 0.7  # shorter than land_after_s: it hovers, then flies on
    res = fly(fault(kind, start, dur, extra), max_time=3.0)
    assert res.end == "timeout"
    (t_stale, h), *_ = [(t, h) for t, h in changes(res) if t > start]
    assert h == "stale"
    # the last fresh frame was captured at most one frame before the fault: stale within
    # stale_after_s of it (a latency fault delivers frames late, so they are stale on arrival)
    assert start - 1 / 15 < t_stale <= start + STALE_S + SLACK_S
    # hover at once, and no forward set-point until fresh frames are back
    t_ok = next(t for t, h in changes(res) if t > t_stale and h == "ok")
    assert t_ok >= start + dur - 1e-6
    assert received_between(res, t_stale, t_ok) == [[0.0, 0.0, 0.0, 0.0]]
    assert forward_mps_at(res, t_ok - 0.01) == 0.0
    assert forward_mps_at(res, res.time_s) == pytest.approx(1.0)   # and then flies on
    if kind == "frozen":
        assert res.failsafe["repeated_frames"] >= int(dur * 15) - 1
    if kind in ("black", "white"):
        assert res.failsafe["blank_frames"] >= int(dur * 15) - 1


def test_pipeline_exception_hovers_at_once() -> None:
    start, dur = 1.0, 0.7
    res = fly(fault("pipeline", start, dur), max_time=3.0)
    (t_err, h), *_ = [(t, h) for t, h in changes(res) if t > start - 1e-6]
    assert h == "perception-error" and t_err <= start + 1 / 15 + 1e-6  # on the first bad frame
    assert res.failsafe["perception_errors"] >= int(dur * 15) - 1
    t_ok = next(t for t, h in changes(res) if t > t_err and h == "ok")
    assert received_between(res, t_err, t_ok) == [[0.0, 0.0, 0.0, 0.0]]
    assert res.end == "timeout" and forward_mps_at(res, res.time_s) == pytest.approx(1.0)


def test_lost_link_hovers_and_the_vehicle_holds_by_itself() -> None:
    start, dur = 1.0, 0.7
    res = fly(fault("link", start, dur), max_time=3.0)
    (t_lost, h), *_ = [(t, h) for t, h in changes(res) if t > start - 1e-6]
    assert h == "link-lost" and t_lost <= start + 1 / 20 + 1e-6
    # nothing reaches the vehicle while the link is down; the loop sends hover, not forward
    t_ok = next(t for t, h in changes(res) if t > t_lost and h == "ok")
    assert received_between(res, start + 1 / 60, t_ok) == []
    assert t_ok >= start + dur - 1e-6
    assert res.end == "timeout"


@pytest.mark.parametrize("kind", ["frozen", "pipeline", "link"])
def test_a_fault_lasting_land_after_s_lands_in_simulated_time(kind: str) -> None:
    start = 1.0
    # a lost link cannot carry the land command: the vehicle holds by itself until the link is
    # back (at 3 s), then lands; the other faults last to the end
    res = fly(fault(kind, start, 2.0 if kind == "link" else 20.0), max_time=8.0)
    assert res.end == "landed" and res.collided_with is None
    t_fault = next(t for t, h in changes(res) if t > start - 1e-6 and h != "ok")
    landed = res.failsafe["landed_at_s"]
    assert landed == pytest.approx(t_fault + LAND_S, abs=1 / 20 + 1e-6)
    if kind != "link":
        assert res.failsafe["land_reason"].endswith(f"for {LAND_S:.1f} s")
    # on the ground, and no forward set-point after the fault began
    assert all(v[0] == 0.0 for t, v in res.failsafe["received"] if t >= t_fault)
    assert res.path[-1][1] < start * 1.0 + 0.5


def test_flight_time_reached_lands() -> None:
    res = fly(max_time=6.0, duration_s=1.5)
    assert res.end == "landed"
    assert res.failsafe["land_reason"] == "flight time of 1.5 s reached"
    assert res.failsafe["landed_at_s"] == pytest.approx(1.5, abs=1 / 60 + 1e-6)


def test_the_same_seed_gives_the_same_flight_with_faults() -> None:
    f = fault("drop", 0.5, 0.0, "") .replace("duration_s = 0.0", "rate = 0.4")
    a, b = fly(f, max_time=2.0), fly(f, max_time=2.0)
    assert a.to_json() == b.to_json()
    assert 0 < a.failsafe["fault_hits"]["drop"] < 2 * 15


@pytest.mark.parametrize("bad,message", [
    ('kind = "smoke"\nstart_s = 1.0\nduration_s = 1.0', "faults[0].kind (line 27): must be one of"),
    ('kind = "drop"\nduration_s = 1.0', "is missing the required key 'start_s'"),
    ('kind = "drop"\nstart_s = 1.0', "needs a duration_s or a rate"),
    ('kind = "drop"\nstart_s = -1.0\nrate = 0.5', "faults[0].start_s (line 28): must be a number in [0, 3600] s, got -1.0"),
    ('kind = "drop"\nstart_s = 1.0\nrate = 1.5', "faults[0].rate (line 29): must be a number in [0.001, 1], got 1.5"),
    ('kind = "latency"\nstart_s = 1.0\nduration_s = 1.0\nlatency_s = 0',
     "faults[0].latency_s (line 30): must be a number in [0.001, 10] s, got 0"),
    ('kind = "drop"\nstart_s = 1.0\nduration_s = 1.0\ngain = 2.0',
     "faults[0].gain (line 30): is not a key of a drop fault"),
    ('kind = "exposure"\nstart_s = 1.0\nduration_s = 1.0\ngian = 2.0', "did you mean 'gain'?"),
], ids=["kind", "start", "window", "negative", "rate", "latency", "key", "typo"])
def test_bad_faults_fail_with_one_sentence_naming_key_and_line(bad: str, message: str) -> None:
    text = OPEN.format(max_time=4.0) + "\n[[faults]]\n" + bad + "\n"
    with pytest.raises(ScenarioError) as err:
        parse(text, "open.toml")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_faults_suite_table_counts_landings_and_when_the_fail_safe_acted() -> None:
    from looming.sim.experiments import FAULTS, SUITES, _failsafe, faults_markdown

    assert SUITES["faults"] == FAULTS and FAULTS[0] == "single-tree"
    runs = [{"end": "landed", "failsafe": {"health_changes": [[0.0, "ok", ""], [3.2, "stale", ""],
                                                              [6.2, "landing", ""]],
                                           "landed_at_s": 6.2, "repeated_frames": 45}},
            {"end": "goal", "failsafe": {"health_changes": [[0.0, "ok", ""], [3.4, "stale", ""],
                                                            [3.9, "ok", ""], [19.0, "landing", ""]],
                                         "landed_at_s": 19.0, "repeated_frames": 7}}]
    row = _failsafe(runs, "faults-frozen")  # its fault starts at 3.0 s
    assert row["landings"] == 1 and row["land_after_fault_s"] == pytest.approx(3.2)
    assert row["hover_after_fault_s"] == pytest.approx(0.3)   # median of 0.2 and 0.4
    assert row["repeated_frames"] == 52
    table = faults_markdown({"table": [{"experiment": "faults-frozen", "mode": "proposed",
                                        "runs": 2, "successes": 1, "collisions": 0,
                                        "obstacles_avoided": 1, "obstacles_total": 2, **row}]})
    assert "| faults-frozen | proposed | 2 | 1 | 1 | 0 | 1/2 | 0.30 | 3.20 | 0 | 52 | 0 |" in table
