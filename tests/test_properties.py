"""Property tests (Hypothesis): whatever text or value reaches the configuration, ``--set`` and
scenario parsers, the answer is a valid object or a :class:`LoomingError`, never another
exception. The default run keeps a small budget; ``LOOMING_HYPOTHESIS_EXAMPLES=N`` sets it
(10000 for the figure in docs/robustness.md)."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from looming.config import Config, apply_overrides, from_dict, keys, load_toml, parse_override
from looming.errors import LoomingError
from looming.sim.scenario import Scenario, parse

EXAMPLES = int(os.environ.get("LOOMING_HYPOTHESIS_EXAMPLES", "150"))
budget = settings(max_examples=EXAMPLES, deadline=None,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

#: values of every kind TOML can hold (and the numbers that break things: NaN, inf, huge)
scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**70), 2**70),
    st.booleans(), st.text(max_size=20), st.sampled_from([0, -1, 1e308, -1e-308, 2**63, 1e-9]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=6),
                   st.dictionaries(st.text(max_size=8), scalars, max_size=3))
KEYS = keys()


def _valid_config(cfg: Config) -> None:
    """Every number of a config that parsed lies in its range (NaN included)."""
    for section in dataclasses.fields(cfg):
        part = getattr(cfg, section.name)
        for f in dataclasses.fields(part):
            v = getattr(part, f.name)
            lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
            items = v if isinstance(v, list) else [v]
            for x in items:
                if isinstance(x, (int, float)) and not isinstance(x, bool) and lo is not None:
                    assert math.isfinite(x) and lo <= x <= hi, (section.name, f.name, x)


@budget
@given(st.binary(max_size=400))
def test_any_bytes_as_a_config_file(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_bytes(data)
    with contextlib.suppress(LoomingError):
        _valid_config(load_toml(path))


@budget
@given(st.dictionaries(st.sampled_from(KEYS + ["foreground.nope", "nope.x"]), values,
                       max_size=6))
def test_any_values_for_real_keys(tmp_path_factory, picks):
    data: dict = {}
    for dotted, value in picks.items():
        section, key = dotted.split(".")
        data.setdefault(section, {})[key] = value
    with contextlib.suppress(LoomingError):
        _valid_config(from_dict(data))
    # the same through a TOML file (tomli_w writes NaN and inf as TOML's nan and inf)
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):
        return
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_text(text, encoding="utf-8")
    with contextlib.suppress(LoomingError):
        _valid_config(load_toml(path))


@budget
@given(st.one_of(
    st.text(max_size=60),
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(KEYS), st.text(max_size=30)),
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(KEYS),
              st.sampled_from(["nan", "inf", "-inf", "1e999", "-0", "[]", "[nan]", "[1,2]",
                               "[0.1]", "[0,0,1,1]", "true", "'x'", "{}", "1_000", "0x10",
                               "9" * 40, "", "=", "[[1]]"])),
))
def test_any_set_override(text):
    try:
        parse_override(text)
        _valid_config(apply_overrides(Config(), [text]))
    except LoomingError:
        pass


BASE = {
    "name": "p", "description": "property test",
    "drone": {"start": [0.0, 0.0, 1.0], "speed_mps": 1.0, "radius_m": 0.3, "goal_x_m": 12.0,
              "max_time_s": 10.0},
    "camera": {"width": 320, "height": 240, "hfov_deg": 90.0, "fps": 15.0, "latency_s": 0.0,
               "noise_std": 2.0},
    "obstacles": [{"kind": "tree", "position": [6.0, 0.0], "radius_m": 0.3, "height_m": 4.5}],
    "scene": {"backdrop_trees": 4},
    "randomize": {"seed": 1, "start_y_m": [-0.3, 0.3]},
}
TABLE_KEYS = [("drone", k) for k in ("start", "yaw_deg", "speed_mps", "radius_m", "goal_x_m",
                                     "max_time_s", "physics_hz", "tau_s", "wobble_deg")] + \
    [("camera", k) for k in ("width", "height", "hfov_deg", "fps", "latency_s", "noise_std",
                              "pitch_deg", "motion_blur", "exposure_std")] + \
    [("scene", k) for k in ("ground", "backdrop_trees", "backdrop_radius_m", "light")] + \
    [("randomize", k) for k in ("seed", "start_y_m", "jitter_m", "textures", "light_deg")] + \
    [("obstacles", k) for k in ("kind", "position", "radius_m", "height_m", "size_m", "yaw_deg",
                                 "texture")] + [("", "name"), ("", "obstacles"), ("", "drone")]


def _check_scenario(sc: Scenario) -> None:
    """A scenario that parsed can be flown: sizes and counts the simulator can honour."""
    assert 32 <= sc.camera.width <= 1920 and 24 <= sc.camera.height <= 1080
    assert 10 <= sc.camera.hfov_deg <= 150 and 1 <= sc.camera.fps <= 120
    assert sc.drone.start[2] >= 0 and sc.drone.goal_x_m > sc.drone.start[0]
    assert len(sc.obstacles) <= 200 and sc.scene.backdrop_trees <= 200
    for v in (sc.drone.speed_mps, sc.drone.max_time_s, sc.drone.physics_hz):
        assert math.isfinite(v) and v > 0


@budget
@given(st.lists(st.tuples(st.sampled_from(TABLE_KEYS), values), max_size=4))
def test_any_values_in_a_scenario(changes):
    import copy

    data = copy.deepcopy(BASE)
    for (table, key), value in changes:
        if table == "obstacles" and isinstance(data.get("obstacles"), list) and data["obstacles"] and \
                isinstance(data["obstacles"][0], dict):
            data["obstacles"][0][key] = value
        elif table and isinstance(data.get(table), dict):
            data[table][key] = value
        elif not table:
            data[key] = value
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):
        return
    with contextlib.suppress(LoomingError):
        _check_scenario(parse(text, "p.toml"))


@budget
@given(st.text(max_size=300))
def test_any_text_as_a_scenario(text):
    with contextlib.suppress(LoomingError):
        _check_scenario(parse(text, "p.toml"))
