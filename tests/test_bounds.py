"""Bounds: every number has a finite range; NaN, infinity and values outside it are refused with
one sentence naming the value and the range."""

from __future__ import annotations

import dataclasses
import math

import pytest

from looming.bounds import check_number, param, parse_number
from looming.config import Config, apply_overrides
from looming.errors import ConfigError


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), -1.0, 1e9, True,
                                   "3", None])
def test_check_number_refuses(value):
    with pytest.raises(ConfigError, match=r"^x must be a number in \[0, 10\] s, got "):
        check_number("x", value, 0.0, 10.0, unit="s")


def test_check_number_integers():
    assert check_number("n", 3, 1, 5, integer=True) == 3
    for bad in (3.0, 10**400, -(10**400), 0):
        with pytest.raises(ConfigError, match=r"must be an integer in \[1, 5\]"):
            check_number("n", bad, 1, 5, integer=True)


@pytest.mark.parametrize("text", ["nan", "NaN", "inf", "-inf", "1e400", "abc", "", " ", "0x10",
                                  "1" * 5000])
def test_parse_number_refuses_text(text):
    with pytest.raises(ConfigError, match=r"must be a number in \[0.1, 86400\] s, got"):
        parse_number("--duration", text, 0.1, 86400.0, unit="s")


def test_every_number_in_the_schema_has_a_finite_range():
    """A number without a range cannot be declared (worlds, vehicles: every new key too)."""
    for section in dataclasses.fields(Config):
        for f in dataclasses.fields(section.default_factory()):  # type: ignore[misc]
            if f.type in ("int", "float", "list[float]") or f.type in (int, float):
                lo, hi = f.metadata["lo"], f.metadata["hi"]
                assert lo is not None and hi is not None, f"{section.name}.{f.name}"
                assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi
    with pytest.raises(TypeError, match="needs a finite range"):
        param(1.0, "a number without a range")
    with pytest.raises(TypeError, match="needs a finite range"):
        param(1.0, "NaN is no bound", lo=0.0, hi=float("nan"))


@pytest.mark.parametrize("override,message", [
    ("foreground.roi=[0.1]", "foreground.roi must be a list of 4 numbers in [0, 1] fraction, "
                             "got [0.1]"),
    ("foreground.roi=[0.1, 0.1, nan, 0.5]", "foreground.roi must be a list of 4 numbers"),
    ("foreground.roi=[0, 0, 1, inf]", "foreground.roi must be a list of 4 numbers"),
    ("foreground.learning_rate=nan", "foreground.learning_rate must be a number in [0, 1], "
                                     "got nan"),
    ("safety.stale_after_s=inf", "safety.stale_after_s must be a number in [0.01, 10] s, got inf"),
    ("features.max_corners=1e9", "features.max_corners must be an integer in [1, 20000] points"),
    ("features.max_corners=" + "9" * 50, "features.max_corners must be an integer in [1, 20000]"),
])
def test_overrides_out_of_range_are_refused(override, message):
    with pytest.raises(ConfigError) as info:
        apply_overrides(Config(), [override])
    assert str(info.value).startswith(message)


def test_fly_duration_nan_is_refused(capsys):
    """``looming fly --duration nan`` switched the flight-time limit off (a safety bug)."""
    from looming._cli.main import main

    for bad in ("nan", "inf", "-1", "0", "1e400"):
        with pytest.raises(SystemExit) as info:
            main(["fly", "--vehicle", "tello", "--connect", "127.0.0.1:16998", "--dry-run",
                  "--source", "synthetic", "--duration", bad])
        assert info.value.code == 2
        err = capsys.readouterr().err
        assert f"argument --duration: must be a number in [0.1, 86400] s, got {bad}" in err


def test_flight_loop_refuses_a_nan_duration(tmp_path):
    from looming.flight.loop import FlightLoop
    from looming.perception.pipeline import Pipeline
    from looming.sources.files import open_source

    cfg = Config()
    with pytest.raises(ConfigError, match=r"duration_s must be a number in \[0.1, 86400\] s"):
        FlightLoop(Pipeline(cfg), open_source("synthetic"), None, cfg, tmp_path, dry_run=True,
                   duration_s=float("nan"))


SCENARIO = """
name = "b"
description = "bounds"
[drone]
start = {start}
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 12.0
max_time_s = 10.0
[camera]
width = {width}
height = 240
hfov_deg = {hfov}
fps = 15.0
latency_s = 0.0
noise_std = 2.0
"""


@pytest.mark.parametrize("changes,message", [
    ({"width": 100000}, "camera.width (line 11): must be an integer in [32, 1920] px, got 100000"),
    ({"width": 320.5}, "camera.width (line 11): must be an integer in [32, 1920] px, got 320.5"),
    ({"hfov": 200.0}, "camera.hfov_deg (line 13): must be a number in [10, 150] deg, got 200.0"),
    ({"hfov": "nan"}, "camera.hfov_deg (line 13): must be a number in [10, 150] deg, got nan"),
    ({"start": "[0.0, 0.0, -10.0]"}, "drone.start (line 5): must be a list of 3 numbers in "
                                     "[-1000, 1000] x [-1000, 1000] x [0, 100] m"),
    ({"start": "[0.0, 0.0]"}, "drone.start (line 5): must be a list of 3 numbers"),
])
def test_scenario_values_out_of_range_are_refused(changes, message):
    from looming.sim.scenario import ScenarioError, parse

    values = {"start": "[0.0, 0.0, 1.0]", "width": 320, "hfov": 90.0, **changes}
    with pytest.raises(ScenarioError) as info:
        parse(SCENARIO.format(**values), "b.toml")
    assert str(info.value).startswith(f"b.toml: {message}")


def test_too_many_obstacles_are_refused():
    from looming.sim.scenario import MAX_OBSTACLES, ScenarioError, parse

    text = SCENARIO.format(start="[0.0, 0.0, 1.0]", width=320, hfov=90.0) + "".join(
        f'[[obstacles]]\nkind = "tree"\nposition = [{5 + i * 0.01}, 0.0]\nradius_m = 0.1\n'
        f'height_m = 2.0\n' for i in range(MAX_OBSTACLES + 1))
    with pytest.raises(ScenarioError, match=f"at most {MAX_OBSTACLES} obstacles"):
        parse(text, "b.toml")


def test_scenario_overrides_are_checked_too():
    from looming.sim.scenario import ScenarioError, load

    sc = load("single-tree")
    assert sc.with_overrides(camera={"width": 160}).camera.width == 160
    with pytest.raises(ScenarioError, match=r"camera.width.*must be an integer in \[32, 1920\]"):
        sc.with_overrides(camera={"width": 0})
    with pytest.raises(ScenarioError, match="unknown scenario table 'camra'"):
        sc.with_overrides(camra={"width": 160})


@pytest.mark.parametrize("data,message", [
    (b"\x00\x01\x02binary", "is a binary file, not TOML text"),
    ("[foreground]\n# caf\xe9\n".encode("latin-1"), "is not UTF-8 text (byte 0xe9 on line 2): "
                                                    "save it as UTF-8"),
])
def test_config_files_that_are_not_utf8_text(tmp_path, data, message):
    from looming.config import load_toml

    path = tmp_path / "c.toml"
    path.write_bytes(data)
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_toml(path)


def test_a_config_with_a_byte_order_mark_loads(tmp_path):
    from looming.config import load_toml

    path = tmp_path / "c.toml"
    path.write_bytes(b"\xef\xbb\xbf[foreground]\nlearning_rate = 0.2\n")
    assert load_toml(path).foreground.learning_rate == 0.2


@pytest.mark.parametrize("argv,message", [
    (["sim", "single-tree", "--seed", "-3"], "argument --seed: must be an integer in "
                                             "[0, 4294967295], got -3"),
    (["sim", "single-tree", "--runs", "0"], "argument --runs: must be an integer in [1, 100000]"),
    (["run", "synthetic", "--max-frames", "nan"], "argument --max-frames: must be an integer"),
    (["eval", "tracking", "x", "--tolerance", "nan"], "argument --tolerance: must be a number in "
                                                      "[0.01, 1000] px, got nan"),
    (["eval", "tracking", "x", "--tolerance", "-1"], "argument --tolerance: must be a number"),
    (["eval", "foreground", "x", "--limit", "0"], "argument --limit: must be an integer in "
                                                  "[1, 10000000], got 0"),
    (["eval", "collision", "x", "--fps", "inf"], "argument --fps: must be a number in "
                                                 "[0.1, 1000] fps, got inf"),
    (["bench", "--size", "100000x10"], "argument --size: must be WIDTHxHEIGHT with each side in "
                                       "[16, 4096] px"),
    (["bench", "--threads", "0"], "argument --threads: must be an integer in [1, 256], got 0"),
])
def test_cli_numbers_out_of_range_are_one_sentence(capsys, argv, message):
    from looming._cli.main import main

    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert message in capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.parametrize("out,message", [
    ("", "the output folder is empty (''): give a folder name"),
    ("FILE", "is a file: give a folder"),
])
def test_bad_output_folders_are_one_sentence(tmp_path, capsys, out, message):
    from looming._cli.main import main

    (tmp_path / "FILE").write_text("x")
    target = str(tmp_path / out) if out else out
    assert main(["run", "synthetic", "--out", target, "--no-progress"]) == 2
    assert message in capsys.readouterr().err
