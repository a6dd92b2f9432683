"""The worlds beyond the thesis's park: new obstacle kinds, moving obstacles, the camera's and the
air's effects, bounds on every new key, and what a flight cost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from looming.sim.camera import CameraModel
from looming.sim.dynamics import Dynamics
from looming.sim.experiments import SUITES, WORLDS
from looming.sim.metrics import flight_costs
from looming.sim.scenario import (
    MAX_OBSTACLES,
    CameraSpec,
    DroneSpec,
    ObstacleSpec,
    ScenarioError,
    builtin_names,
    load,
    parse,
    randomize,
)
from looming.sim.world import World
from looming.types import Velocity

BASE = """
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
kind = "person"
position = [5.0, -3.0]
radius_m = 0.25
height_m = 1.75
path = [[5.0, 3.0]]
speed_mps = 1.5
start_s = 1.0
"""


def _line_of(text: str, snippet: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if snippet in line)


def test_every_world_is_built_in_and_loads() -> None:
    assert set(WORLDS) <= set(builtin_names())
    assert set(SUITES["all"]) == set(SUITES["thesis"]) | set(WORLDS)
    kinds = {o.kind for name in WORLDS for o in load(name).obstacles}
    assert {"building", "pole", "sign", "person", "hedge", "car", "wall"} <= kinds
    assert any(o.moving for o in load("crossing").obstacles)
    assert any(o.moving for o in load("pulling-out").obstacles)
    street = load("street").scene
    assert street.shadows and street.road_markings and street.road_width_m > 0
    gusty = load("gusty-trees")
    assert gusty.camera.vibration_deg > 0 and gusty.camera.auto_exposure_ev > 0
    assert gusty.drone.gust_mps > 0 and gusty.camera.motion_blur > 0


@pytest.mark.parametrize("edit, key", [
    (("width = 320", "width = 5000"), "camera.width"),
    (("fps = 15.0", "fps = 500.0"), "camera.fps"),
    (("speed_mps = 1.5", "speed_mps = 45.0"), "obstacles[0].speed_mps"),
    (("radius_m = 0.3", "radius_m = 0.3\ngust_mps = 40.0"), "drone.gust_mps"),
    (("noise_std = 0.0", "noise_std = 0.0\nvibration_deg = 30.0"), "camera.vibration_deg"),
    (("noise_std = 0.0", "noise_std = 0.0\nauto_exposure_ev = -1.0"), "camera.auto_exposure_ev"),
    (("path = [[5.0, 3.0]]", "path = [[5.0, 3.0, 1.0]]"), "obstacles[0].path"),
], ids=["camera-size", "fps", "obstacle-speed", "gusts", "vibration", "exposure", "path-shape"])
def test_values_beyond_what_the_simulator_honours_are_refused(edit: tuple[str, str],
                                                               key: str) -> None:
    text = BASE.replace(*edit)
    with pytest.raises(ScenarioError) as err:
        parse(text, "t.toml")
    msg = str(err.value)
    snippet = edit[1].splitlines()[-1]
    assert key in msg and f"line {_line_of(text, snippet)}" in msg, msg
    assert "must be" in msg and "\n" not in msg  # one sentence


def test_a_path_needs_a_speed_and_a_speed_a_path() -> None:
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.path .*speed_mps"):
        parse(BASE.replace("speed_mps = 1.5\n", ""), "t.toml")
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.speed_mps .*needs path"):
        parse(BASE.replace("path = [[5.0, 3.0]]\n", ""), "t.toml")
    with pytest.raises(ScenarioError, match=r"camera\.vibration_hz"):
        parse(BASE.replace("noise_std = 0.0", "noise_std = 0.0\nvibration_deg = 1.0"), "t.toml")


def test_too_many_obstacles_are_refused_with_the_line() -> None:
    one = '\n[[obstacles]]\nkind = "pole"\nposition = [5.0, 9.0]\nradius_m = 0.1\nheight_m = 3.0\n'
    text = BASE + one * MAX_OBSTACLES
    with pytest.raises(ScenarioError, match=rf"#{MAX_OBSTACLES + 1} \(line \d+\).*at most"):
        parse(text, "t.toml")


def test_a_moving_obstacle_walks_its_path_and_hits_a_drone_in_its_way() -> None:
    sc = parse(BASE, "t.toml")
    ped = sc.obstacles[0]
    assert ped.position_at(0.5) == (5.0, -3.0)  # not yet started
    assert ped.position_at(3.0) == pytest.approx((5.0, 0.0))  # 2 s at 1.5 m/s
    assert ped.position_at(60.0) == (5.0, 3.0)  # stays at the end
    world = World(sc.obstacles, 0.3)
    assert world.step(5.0, 0.0, 1.0, t_s=1.0) is None  # 3 m away yet
    assert world.step(5.0, 0.0, 1.0, t_s=2.9) == ped.name


def test_randomisation_moves_a_path_with_its_obstacle_and_shifts_its_start() -> None:
    text = BASE + "\n[randomize]\njitter_m = 0.5\nstart_time_s = 1.0\n"
    sc = parse(text, "t.toml")
    ob = randomize(sc, 3).obstacles[0]
    dx = ob.position[0] - 5.0
    assert ob.path[0][0] - 5.0 == pytest.approx(dx) and ob.path[0] != (5.0, 3.0)
    starts = {randomize(sc, k).obstacles[0].start_s for k in range(6)}
    assert len(starts) > 1 and all(0.0 <= s <= 2.0 for s in starts)


def test_auto_exposure_steps_back_toward_its_target() -> None:
    spec = CameraSpec(width=64, height=48, noise_std=0.0, latency_s=0.0, auto_exposure_ev=0.5)
    cam = CameraModel(spec, np.random.default_rng(0))
    bright = np.full((48, 64, 3), 160, np.uint8)
    means = [float(cam.capture([bright], 0.0)[0].mean())]  # type: ignore[index]
    dark = np.full((48, 64, 3), 80, np.uint8)  # one stop darker
    for k in range(12):
        means.append(float(cam.capture([dark], (k + 1) / 15)[0].mean()))  # type: ignore[index]
    assert means[1] == pytest.approx(80, abs=1)  # the step is not followed at once
    steps = np.diff(means[1:])
    assert np.all(steps >= -0.5) and steps.max() > 20  # it steps up, in jumps
    assert means[-1] == pytest.approx(160, abs=25)  # back within the deadband of the target


def test_vibration_shakes_the_view_within_its_amplitude() -> None:
    spec = CameraSpec(vibration_deg=1.0, vibration_hz=12.0)
    cam = CameraModel(spec, np.random.default_rng(1))
    pose = (1.0, 2.0, 1.0, 0.1, 0.0, 0.0)
    shaken = np.array([cam.shaken(pose, t) for t in np.linspace(0, 1, 200)])
    assert np.allclose(shaken[:, :3], pose[:3])
    pitch = shaken[:, 4]
    assert np.abs(pitch).max() <= math.radians(1.0) + 1e-9
    assert np.abs(pitch).max() > math.radians(0.8)
    assert np.abs(shaken[:, 3] - 0.1).max() <= math.radians(0.5) + 1e-9
    quiet = CameraModel(CameraSpec(), np.random.default_rng(1))
    assert quiet.shaken(pose, 0.3) == pose


def test_wind_pushes_a_hovering_drone_downwind_and_gusts_vary_it() -> None:
    spec = DroneSpec(wind_mps=(0.0, 2.0), drag_per_s=0.4, tau_s=0.25, wobble_deg=0.0,
                     physics_hz=100.0)
    dyn = Dynamics(spec, (0.0, 0.0, 1.0))
    dyn.set_command(Velocity())
    for _ in range(1000):
        st = dyn.step()
    # the velocity loop holds the drift to drag * w / (1/tau + drag)
    assert st.vy == pytest.approx(0.4 * 2.0 / (4.0 + 0.4), rel=0.05)
    assert st.roll > 0.0  # leaning into the wind (from +y): left side up... against the drift
    gusty = Dynamics(DroneSpec(gust_mps=1.5, gust_tau_s=1.0, wobble_deg=0.0),
                     (0.0, 0.0, 1.0), np.random.default_rng(3))
    vys = []
    for _ in range(600):
        vys.append(gusty.step().vy)
    assert np.std(vys) > 0.01


def test_false_avoidances_are_those_with_nothing_in_the_way() -> None:
    sc = parse(BASE.replace("speed_mps = 1.5", "speed_mps = 0.01"), "t.toml")
    run = {"run": 0, "seed": [0, 0], "start": [0.0, 0.0, 1.0],
           "path": [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0], [2.0, 2.0, 1.5, 0.0],
                    [3.0, 3.0, 1.5, 0.0]],
           # at t = 1 the person at y = -3 is not in the way ahead (false); the second begins
           # at t = 3, the person still far: false too
           "commands": [[0.0, "forward"], [1.0, "left"], [2.0, "forward"], [3.0, "right"]]}
    costs = flight_costs(sc, run, 0)
    assert costs["avoidances"] == 2 and costs["false_avoidances"] == 2
    assert costs["detour_m"] == pytest.approx(1.5)
    blocked = parse(BASE.replace("position = [5.0, -3.0]", "position = [3.0, 0.0]"), "t.toml")
    assert flight_costs(blocked, run, 0)["false_avoidances"] == 1


def test_shadows_darken_the_ground_and_moving_obstacles_move_in_the_image() -> None:
    pytest.importorskip("panda3d.core", reason="rendering needs panda3d (pip install 'looming[sim]')")
    from looming.sim.render import Renderer
    from looming.sim.scenario import SceneSpec

    cam = CameraSpec(width=160, height=90)
    wall = ObstacleSpec("wall", (6.0, 0.0), size_m=(0.3, 4.0, 3.0), name="w")
    sun_ahead = dict(ground="asphalt", backdrop_trees=0, light_azimuth_deg=0.0,
                     light_elevation_deg=30.0)
    frames = {}
    for shadows in (False, True):
        with Renderer(cam, SceneSpec(shadows=shadows, **sun_ahead), (wall,)) as r:
            frames[shadows] = r.render(0.0, 0.0, 1.0, 0.0).astype(float)
    ground = (slice(60, 75), slice(60, 100))  # the road just before the wall, in its shadow
    assert frames[True][ground].mean() < 0.8 * frames[False][ground].mean()
    ped = ObstacleSpec("person", (5.0, -4.0), radius_m=0.3, height_m=1.8, name="p",
                       path=((5.0, 4.0),), speed_mps=2.0)
    with Renderer(cam, SceneSpec(backdrop_trees=0), (ped,)) as r:
        before, after = r.render(0.0, 0.0, 1.0, 0.0, t_s=0.0), r.render(0.0, 0.0, 1.0, 0.0, t_s=2.0)
    centre = (slice(30, 60), slice(70, 90))
    assert np.abs(after[centre].astype(float) - before[centre]).mean() > 20


def test_the_table_of_every_scenario_sums_the_new_worlds() -> None:
    from looming.sim.experiments import _costs, table_markdown

    def run(success: bool, detour: float, false: int) -> dict:
        return {"success": success, "end": "goal" if success else "collision",
                "obstacles_avoided": int(success), "obstacles_total": 1, "obstacles_in_reach": 1,
                "detour_m": detour, "false_avoidances": false, "avoidances": false + 1,
                "distance_m": 20.0}

    rows = []
    for name, rs in (("street", [run(True, 0.5, 1), run(True, 1.5, 0)]),
                     ("wall-gap", [run(False, 3.0, 0), run(True, 4.0, 0)])):
        rows.append({"experiment": name, "mode": "proposed", "runs": len(rs),
                     "obstacles_avoided": sum(r["obstacles_avoided"] for r in rs),
                     "obstacles_total": len(rs),
                     "collisions": sum(r["end"] == "collision" for r in rs), "timeouts": 0,
                     **_costs(rs)})
    assert rows[0]["median_detour_m"] == pytest.approx(1.0)
    assert rows[0]["false_per_100m"] == pytest.approx(2.5)
    text = table_markdown({"table": rows})
    assert "| street | proposed | 2 | 100 % | 2/2 | 0 | 0 | 1.00 | 1 | 2.5 |" in text
    assert "| **all new worlds** | proposed | 4 | 75 % | 3/4 | 1 |" in text
