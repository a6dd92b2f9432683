"""Scenario files: the built-ins load, bad files fail naming the key, randomisation is seeded."""

from __future__ import annotations

import pytest

from looming.sim.scenario import ScenarioError, builtin_names, load, parse, randomize

GOOD = """
name = "t"
description = "a test"

[drone]
start = [0.0, 0.0, 1.0]
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 10.0
max_time_s = 20.0

[camera]
width = 320
height = 180
hfov_deg = 90.0
fps = 15.0
latency_s = 0.0
noise_std = 0.0

[[obstacles]]
kind = "tree"
position = [5.0, 0.0]
radius_m = 0.3
height_m = 4.0

[[obstacles]]
kind = "car"
position = [8.0, 1.0]
size_m = [4.4, 1.8, 1.5]
yaw_deg = 90.0

[randomize]
seed = 4
start_y_m = [-0.5, 0.5]
jitter_m = 0.3
"""


def test_builtin_thesis_experiments_load() -> None:
    assert {"single-tree", "two-trees", "two-cars"} <= set(builtin_names())
    cars = load("two-cars")
    assert [o.kind for o in cars.obstacles] == ["car", "car"]
    # car 1 close to the start, car 2 further on
    assert cars.obstacles[0].position[0] < cars.obstacles[1].position[0]
    assert len(load("two-trees").obstacles) == 2
    assert len(load("single-tree").obstacles) == 1


def test_good_file_parses() -> None:
    sc = parse(GOOD, "t.toml")
    assert sc.camera.width == 320 and sc.drone.goal_x_m == 10.0
    assert sc.obstacles[1].size_m == (4.4, 1.8, 1.5) and sc.obstacles[1].yaw_deg == 90.0


def test_unknown_key_is_named_with_its_line() -> None:
    bad = GOOD.replace("noise_std = 0.0", "noise_sdt = 0.0")
    with pytest.raises(ScenarioError) as err:
        parse(bad, "t.toml")
    msg = str(err.value)
    line = bad.splitlines().index("noise_sdt = 0.0") + 1
    assert "camera.noise_sdt" in msg and f"line {line}" in msg and "noise_std" in msg


def test_obstacle_key_of_the_wrong_kind_is_named() -> None:
    bad = GOOD.replace('size_m = [4.4, 1.8, 1.5]', 'size_m = [4.4, 1.8, 1.5]\nradius_m = 1.0')
    with pytest.raises(ScenarioError, match=r"obstacles\[1\]\.radius_m"):
        parse(bad, "t.toml")


@pytest.mark.parametrize("edit, key", [
    ('speed_mps = 1.0\n', "speed_mps"),
    ('kind = "tree"', "kind"),
], ids=["missing-required", "bad-kind"])
def test_missing_or_bad_values_are_named(edit: str, key: str) -> None:
    bad = GOOD.replace(edit, "" if key == "speed_mps" else 'kind = "lamp"')
    with pytest.raises(ScenarioError, match=key):
        parse(bad, "t.toml")


def test_wrong_type_is_named() -> None:
    with pytest.raises(ScenarioError, match=r"drone\.start .*list of 3 numbers"):
        parse(GOOD.replace("start = [0.0, 0.0, 1.0]", "start = [0.0, 1.0]"), "t.toml")


def test_unknown_builtin_suggests() -> None:
    with pytest.raises(ScenarioError, match="two-trees"):
        load("two-tres")


def test_same_seed_same_setup_and_runs_differ() -> None:
    sc = parse(GOOD, "t.toml")
    a, b = randomize(sc, 2), randomize(sc, 2)
    assert a == b
    c = randomize(sc, 3)
    assert c.start != a.start and c.obstacles != a.obstacles
    assert randomize(sc, 2, seed=99) != a
