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
