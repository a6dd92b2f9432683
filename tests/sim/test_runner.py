"""Closed-loop flights in the rendered world (needs panda3d, the [sim] extra)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (pip install 'looming[sim]')")

from looming._cli.main import main  # noqa: E402
from looming.sim import runner  # noqa: E402
from looming.sim.render import Renderer  # noqa: E402
from looming.sim.scenario import CameraSpec, ObstacleSpec, SceneSpec, load, parse  # noqa: E402
from looming.types import Velocity  # noqa: E402

SHORT = """
name = "short"
description = "a short flight for tests"

[drone]
start = [0.0, 0.0, 1.0]
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 3.0
max_time_s = 8.0

[camera]
width = 320
height = 180
hfov_deg = 90.0
fps = 15.0
latency_s = 0.067
noise_std = 2.0

[scene]
backdrop_trees = 4

[randomize]
seed = 5
start_y_m = [-0.2, 0.2]
jitter_m = 0.2
"""


def straight(_frame: np.ndarray, _t: float) -> Velocity:
    return Velocity(1.0, 0.0, 0.0, 0.0)


def test_scripted_straight_flight_into_a_tree_collides() -> None:
    sc = load("single-tree").with_overrides(camera={"width": 320, "height": 180})
    (res,) = runner.run(sc, runs=1, script=straight)
    assert res.end == "collision" and res.collided_with == sc.obstacles[0].name
    assert res.obstacles_avoided == 0 and not res.success
    tree_x = res.obstacles[0]["position"][0]
    assert res.path[-1][1] == pytest.approx(tree_x - 0.3 - 0.3, abs=0.3)


def test_no_obstacle_reaches_the_goal() -> None:
    (res,) = runner.run(parse(SHORT), runs=1)  # the pipeline decides
    assert res.success and res.end == "goal" and res.collided_with is None
    assert res.obstacles_total == 0 and res.min_clearance_m is None
    assert res.path[-1][1] >= 3.0 and res.commands[0][1] == "forward"


def test_same_seed_same_result() -> None:
    text = SHORT + '\n[[obstacles]]\nkind = "tree"\nposition = [2.5, 0.0]\nradius_m = 0.25\nheight_m = 4.0\n'
    sc = parse(text)
    a = runner.run(sc, runs=2, seed=11)
    b = runner.run(sc, runs=2, seed=11)
    assert [r.to_json() for r in a] == [r.to_json() for r in b]
    assert a[0].start != a[1].start  # runs differ from each other


def test_rendered_trunk_lies_where_the_pinhole_projects_it() -> None:
    cam = CameraSpec(width=640, height=360, hfov_deg=90.0, noise_std=0.0)
    scene = SceneSpec(backdrop_trees=0)
    tree = ObstacleSpec("tree", (4.0, 0.8), radius_m=0.25, height_m=5.0, name="t")
    with Renderer(cam, scene, (tree,)) as r:
        with_tree = r.render(0.0, 0.0, 1.0, 0.0).astype(int)
    with Renderer(cam, scene, ()) as r:
        without = r.render(0.0, 0.0, 1.0, 0.0).astype(int)
    row = cam.height // 2  # the camera's height: the trunk is there, the canopy is not
    diff = np.abs(with_tree[row] - without[row]).sum(axis=1)
    cols = np.flatnonzero(diff > 30)
    f = (cam.width / 2) / math.tan(math.radians(cam.hfov_deg / 2))
    x, y = tree.position
    centre, half = math.atan2(y, x), math.asin(tree.radius_m / math.hypot(x, y))
    # y is to the left: it maps to smaller columns
    u_left = cam.width / 2 - f * math.tan(centre + half)
    u_right = cam.width / 2 - f * math.tan(centre - half)
    assert cols.min() == pytest.approx(u_left, abs=2.0)
    assert cols.max() == pytest.approx(u_right, abs=2.0)
    assert np.all(np.diff(cols) == 1)  # one solid trunk


def test_latency_delays_the_first_decision() -> None:
    sc = parse(SHORT)
    late = dataclasses.replace(sc.camera, latency_s=0.2)
    (res,) = runner.run(sc.with_overrides(camera={"latency_s": late.latency_s}), runs=1,
                        script=straight)
    assert res.commands[0][0] == pytest.approx(3 / 15, abs=1e-6)  # 3 frames late at 15 fps


def test_cli_sim_writes_results_and_plot(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "short.toml"
    path.write_text(SHORT, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["sim", str(path), "--runs", "1", "--out", str(out), "--video",
                 "--no-progress"]) == 0
    doc = json.loads((out / "results.json").read_text())
    run = doc["runs"][0]
    for key in ("success", "collided_with", "obstacles_avoided", "obstacles_total", "time_s",
                "min_clearance_m", "path", "commands"):
        assert key in run
    assert (out / "paths.png").stat().st_size > 1000
    assert (out / "run_0.mp4").stat().st_size > 1000
    # a flight with no --config flies the gaps controller and says so; recorded footage keeps
    # the schema's defaults (the thesis's sectors: gaps needs the camera to fly the commands)
    assert (doc["config"], doc["strategy"], doc["space"]) == ("gaps", "gaps", True)
    assert "(controller gaps, space stage on; --config gaps)" in capsys.readouterr().out
    from looming._cli.main import build_parser

    parse = build_parser().parse_args
    assert parse(["sim", "single-tree"]).config == "gaps"
    assert parse(["experiments"]).config == "gaps"
    assert parse(["fly", "--vehicle", "tello", "--connect", "udp:"]).config == "gaps"
    assert parse(["run", "clip.mp4"]).config is None
    assert parse(["eval", "collision", "data"]).config is None


def test_cli_bad_scenario_key_exits_2(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.toml"
    path.write_text(SHORT.replace("goal_x_m", "goal_m"), encoding="utf-8")
    assert main(["sim", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "drone.goal_m" in capsys.readouterr().err
