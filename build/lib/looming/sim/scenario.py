"""Scenario files: the scene, the drone, the camera and the randomisation of a simulated flight.

A scenario is a TOML file (see ``docs/simulator.md`` for every key) or the name of a built-in one
(``single-tree``, ``two-trees``, ``two-cars``: the thesis's Experiments 1-3, Section 5.3). Axes:
x forward (the flight direction at the start), y to the left, z up; metres and degrees.

A bad file raises :class:`ScenarioError` naming the key and, where it can be found, its line.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import re
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, get_type_hints

import numpy as np

from looming.bounds import check_field, param
from looming.errors import ConfigError, LoomingError, read_user_text
from looming.sim.faults import FAULT_KINDS, FaultSpec

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

OBSTACLE_KINDS = ("tree", "car", "box", "wall", "building", "hedge", "pole", "sign", "person")
#: kinds whose footprint is a vertical cylinder (``radius_m``, ``height_m``); the rest are boxes
ROUND_KINDS = ("tree", "pole", "sign", "person")
MAX_OBSTACLES = 200
MAX_PATH_POINTS = 50
TEXTURE_VARIANTS = 8


class ScenarioError(LoomingError, ValueError):
    """A scenario file or name is invalid."""


_XY_M = 1000.0  # the world is a square of 2 km


@dataclass(frozen=True)
class DroneSpec:
    """The simulated vehicle (``[drone]``)."""

    start: tuple[float, float, float] = param(
        (0.0, 0.0, 1.0), "start position x, y, z (z above the ground)", unit="m",
        lo=(-_XY_M, -_XY_M, 0.0), hi=(_XY_M, _XY_M, 100.0))
    yaw_deg: float = param(0.0, "start heading, from x toward y", unit="deg", lo=-360.0, hi=360.0)
    speed_mps: float = param(1.0, "cruise speed", unit="m/s", lo=0.01, hi=10.0)
    radius_m: float = param(0.3, "collision radius", unit="m", lo=0.01, hi=3.0)
    goal_x_m: float = param(12.0, "the goal line, ahead of the start", unit="m", lo=-_XY_M,
                            hi=_XY_M)
    max_time_s: float = param(30.0, "time limit", unit="s", lo=0.1, hi=600.0)
    physics_hz: float = param(60.0, "physics rate, a whole multiple of camera.fps", unit="Hz",
                              lo=1.0, hi=1000.0)
    tau_s: float = param(0.25, "time constant of the velocity tracking", unit="s", lo=0.01,
                         hi=10.0)
    max_accel_mps2: float = param(2.0, "acceleration limit", unit="m/s^2", lo=0.01, hi=50.0)
    max_speed_mps: float = param(2.0, "speed limit", unit="m/s", lo=0.01, hi=30.0)
    max_yaw_rate_radps: float = param(1.5, "yaw-rate limit", unit="rad/s", lo=0.01, hi=10.0)
    wobble_deg: float = param(1.0, "standard deviation of the attitude wobble", unit="deg",
                              lo=0.0, hi=20.0)
    wobble_tau_s: float = param(0.4, "correlation time of the wobble", unit="s", lo=0.01,
                                hi=10.0)
    attitude_tau_s: float = param(0.15, "lag of the tilt behind the acceleration", unit="s",
                                  lo=0.01, hi=5.0)
    wind_mps: tuple[float, float] = param((0.0, 0.0), "steady wind x, y", unit="m/s", lo=-20.0,
                                          hi=20.0)
    gust_mps: float = param(0.0, "standard deviation of the gusts", unit="m/s", lo=0.0, hi=15.0)
    gust_tau_s: float = param(2.0, "correlation time of the gusts", unit="s", lo=0.01, hi=60.0)
    drag_per_s: float = param(0.4, "how fast the wind drags the drone along", unit="1/s",
                              lo=0.0, hi=5.0)


@dataclass(frozen=True)
class CameraSpec:
    """The forward camera (``[camera]``); defaults like the AR.Drone 2.0 front camera as streamed."""

    width: int = param(640, "image width", unit="px", lo=32, hi=1920)
    height: int = param(360, "image height", unit="px", lo=24, hi=1080)
    hfov_deg: float = param(90.0, "horizontal field of view", unit="deg", lo=10.0, hi=150.0)
    fps: float = param(15.0, "frame rate", unit="Hz", lo=1.0, hi=120.0)
    latency_s: float = param(0.0, "delivery delay, rounded to whole frames", unit="s", lo=0.0,
                             hi=2.0)
    noise_std: float = param(2.0, "Gaussian sensor noise", unit="grey levels", lo=0.0, hi=50.0)
    pitch_deg: float = param(0.0, "camera pitch on the body, nose up positive", unit="deg",
                             lo=-60.0, hi=60.0)
    motion_blur: float = param(0.0, "exposure as a fraction of the frame period (0 = no blur)",
                               lo=0.0, hi=1.0)
    blur_samples: int = param(3, "renders averaged over the exposure", lo=2, hi=8)
    exposure_std: float = param(0.0, "per-frame step of the log gain's random walk", lo=0.0,
                                hi=1.0)
    auto_exposure_ev: float = param(0.0, "size of the auto-exposure steps", unit="EV", lo=0.0,
                                    hi=2.0)
    vibration_deg: float = param(0.0, "mount vibration amplitude", unit="deg", lo=0.0, hi=10.0)
    vibration_hz: float = param(0.0, "mount vibration frequency", unit="Hz", lo=0.0, hi=200.0)


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle (``[[obstacles]]``). Trees, poles, signs and people use
    ``radius_m``/``height_m``; the others ``size_m`` = [length along x at yaw 0, width, height]
    and ``yaw_deg``. A moving obstacle goes from ``position`` through the ``path`` points at
    ``speed_mps``, starting at ``start_s`` into the flight, and stops at the last one."""

    kind: str = param("tree", "what it is", choices=OBSTACLE_KINDS)
    position: tuple[float, float] = param((0.0, 0.0), "centre of the footprint x, y", unit="m",
                                          lo=-_XY_M, hi=_XY_M)
    radius_m: float = param(0.0, "radius (trees, poles, signs, people)", unit="m", lo=0.01,
                            hi=20.0)
    height_m: float = param(0.0, "height (trees, poles, signs, people)", unit="m", lo=0.01,
                            hi=100.0)
    size_m: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "length along x at yaw 0, width, height (the other kinds)", unit="m",
        lo=0.01, hi=200.0)
    yaw_deg: float = param(0.0, "orientation of a box-shaped obstacle", unit="deg", lo=-360.0,
                           hi=360.0)
    texture: str = param("", "a built-in texture or an image path ('' = by kind)")
    name: str = param("", "the name used in collided_with ('' = <kind> <n>)")
    path: tuple[tuple[float, float], ...] = param(
        (), f"points [x, y] a moving obstacle goes through (1 to {MAX_PATH_POINTS})", unit="m",
        lo=-_XY_M, hi=_XY_M)
    speed_mps: float = param(0.0, "speed along the path", unit="m/s", lo=0.01, hi=20.0)
    start_s: float = param(0.0, "when it starts moving, into the flight", unit="s", lo=0.0,
                           hi=600.0)

    @property
    def moving(self) -> bool:
        return bool(self.path) and self.speed_mps > 0

    def position_at(self, t_s: float) -> tuple[float, float]:
        """Where the footprint's centre is ``t_s`` into the flight, m."""
        if not self.moving or t_s <= self.start_s:
            return self.position
        todo = self.speed_mps * (t_s - self.start_s)
        here = self.position
        for nxt in self.path:
            seg = math.hypot(nxt[0] - here[0], nxt[1] - here[1])
            if todo <= seg and seg > 0:
                f = todo / seg
                return (here[0] + f * (nxt[0] - here[0]), here[1] + f * (nxt[1] - here[1]))
            todo -= seg
            here = nxt
        return here


@dataclass(frozen=True)
class SceneSpec:
    """The surroundings (``[scene]``)."""

    ground: str = param("grass", "ground texture")
    road_width_m: float = param(0.0, "width of a road along x (0 = none)", unit="m", lo=0.0,
                                hi=60.0)
    road_markings: bool = param(False, "paint lane markings on the road")
    shadows: bool = param(False, "cast shadows")
    backdrop_trees: int = param(24, "scattered trees around the scene", lo=0, hi=MAX_OBSTACLES)
    backdrop_radius_m: tuple[float, float] = param(
        (18.0, 40.0), "their distance from the middle of the course, min and max", unit="m",
        lo=1.0, hi=85.0)
    light_azimuth_deg: float = param(150.0, "where the sun shines from, from x toward y",
                                     unit="deg", lo=-360.0, hi=360.0)
    light_elevation_deg: float = param(50.0, "the sun's elevation", unit="deg", lo=0.0, hi=90.0)
    light: float = param(0.85, "sun intensity", lo=0.0, hi=2.0)
    ambient: float = param(0.45, "sky light intensity", lo=0.0, hi=2.0)


@dataclass(frozen=True)
class RandomizeSpec:
    """Per-run variation (``[randomize]``): run k of seed s draws from ``(s, k)``."""

    seed: int = param(0, "default seed (--seed overrides)", lo=0, hi=2**32 - 1)
    start_y_m: tuple[float, float] = param((0.0, 0.0), "start offset across the course, min and "
                                           "max", unit="m", lo=-50.0, hi=50.0)
    start_x_m: tuple[float, float] = param((0.0, 0.0), "start offset along the course, min and "
                                           "max", unit="m", lo=-50.0, hi=50.0)
    jitter_m: float = param(0.0, "each obstacle moves by up to this in x and y", unit="m",
                            lo=0.0, hi=5.0)
    textures: bool = param(True, "vary the texture patterns per run")
    light_deg: float = param(10.0, "the sun's azimuth varies by up to this", unit="deg", lo=0.0,
                             hi=180.0)
    start_time_s: float = param(0.0, "moving obstacles start up to this much earlier or later",
                                unit="s", lo=0.0, hi=60.0)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    drone: DroneSpec
    camera: CameraSpec
    obstacles: tuple[ObstacleSpec, ...]
    scene: SceneSpec = field(default_factory=SceneSpec)
    randomize: RandomizeSpec = field(default_factory=RandomizeSpec)
    source: str = ""
    faults: tuple[FaultSpec, ...] = ()

    def with_overrides(self, **tables: dict[str, Any]) -> Scenario:
        """A copy with some keys of ``drone``, ``camera``, ``scene`` or ``randomize`` replaced."""
        out = self
        for table, values in tables.items():
            if table not in _TABLE_TYPES:
                raise ScenarioError(f"unknown scenario table '{table}': choose one of "
                                    f"{', '.join(_TABLE_TYPES)}")
            spec = getattr(out, table)
            checked = _table(self.name, _Lines(""), table, values, type(spec))
            given = {k: getattr(checked, k) for k in values}
            out = dataclasses.replace(out, **{table: dataclasses.replace(spec, **given)})
        return out


_SPECS = (DroneSpec, CameraSpec, ObstacleSpec, SceneSpec, RandomizeSpec, FaultSpec)


@dataclass(frozen=True)
class RunSetup:
    """One randomised instance of a scenario: where the drone starts and the obstacles stand."""

    start: tuple[float, float, float]
    obstacles: tuple[ObstacleSpec, ...]
    texture_seed: int
    light_azimuth_deg: float
    seed: tuple[int, int]


def randomize(scenario: Scenario, run: int, seed: int | None = None) -> RunSetup:
    """Run ``run`` of the scenario with ``seed`` (default ``[randomize] seed``): deterministic."""
    r = scenario.randomize
    s = r.seed if seed is None else seed
    rng = np.random.default_rng([s, run])
    x0, y0, z0 = scenario.drone.start
    x0 += float(rng.uniform(*r.start_x_m))
    y0 += float(rng.uniform(*r.start_y_m))
    obs = []
    for ob in scenario.obstacles:
        dx, dy = (rng.uniform(-r.jitter_m, r.jitter_m, 2) if r.jitter_m > 0 else (0.0, 0.0))
        moved = dataclasses.replace(
            ob, position=(ob.position[0] + float(dx), ob.position[1] + float(dy)),
            path=tuple((px + float(dx), py + float(dy)) for px, py in ob.path))
        if moved.moving and r.start_time_s > 0:
            dt = float(rng.uniform(-r.start_time_s, r.start_time_s))
            moved = dataclasses.replace(moved, start_s=max(0.0, moved.start_s + dt))
        obs.append(moved)
    # one of TEXTURE_VARIANTS pattern sets (cached across runs in a process)
    tex_seed = int(rng.integers(1, TEXTURE_VARIANTS + 1)) if r.textures else 0
    light = scenario.scene.light_azimuth_deg + float(rng.uniform(-r.light_deg, r.light_deg))
    return RunSetup((x0, y0, z0), tuple(obs), tex_seed, light, (s, run))


# ---------------------------------------------------------------------------------------------
# parsing

_TABLE_TYPES = {"drone": DroneSpec, "camera": CameraSpec, "scene": SceneSpec,
                "randomize": RandomizeSpec}
_TOP_KEYS = ("name", "description", "drone", "camera", "obstacles", "scene", "randomize",
             "faults")
_REQUIRED = {
    "drone": ("start", "speed_mps", "radius_m", "goal_x_m", "max_time_s"),
    "camera": ("width", "height", "hfov_deg", "fps", "latency_s", "noise_std"),
}
class _Lines:
    """Finds the line of a key in the TOML text (tomllib gives none)."""

    def __init__(self, text: str) -> None:
        self.rows: list[tuple[str, int, str]] = []  # (table path, line, key)
        table = ""
        counts: dict[str, int] = {}
        for i, raw in enumerate(text.splitlines(), 1):
            line = raw.split("#", 1)[0].strip()
            if line.startswith("[["):
                name = line.strip("[] ")
                if name in ("obstacles", "faults"):
                    table = f"{name}[{counts.get(name, 0)}]"
                    counts[name] = counts.get(name, 0) + 1
                else:
                    table = name
                self.rows.append((table, i, ""))
            elif line.startswith("["):
                table = line.strip("[] ")
                self.rows.append((table, i, ""))
            else:
                m = re.match(r"([A-Za-z0-9_\-\"']+)\s*=", line)
                if m:
                    self.rows.append((table, i, m.group(1).strip("\"'")))

    def of(self, table: str, key: str = "") -> int | None:
        for t, i, k in self.rows:
            if t == table and k == key:
                return i
        return None


def _where(lines: _Lines, table: str, key: str) -> str:
    n = lines.of(table, key) or (lines.of(table) if key else None)
    return f" (line {n})" if n else ""


def _key_name(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


def _fail(src: str, lines: _Lines, table: str, key: str, msg: str) -> ScenarioError:
    return ScenarioError(f"{src}: {_key_name(table, key)}{_where(lines, table, key)}: {msg}")


def _convert(src: str, lines: _Lines, table: str, key: str, value: Any,
             f: dataclasses.Field[Any]) -> Any:
    """``value`` checked against the field's type and range (:mod:`looming.bounds`, the
    configuration's mechanism); lists of numbers become tuples, integers floats where the
    field is a float."""
    if key == "path" and table.startswith("obstacles["):
        return _path(src, lines, table, key, value, f)
    try:
        check_field(key, value, _hint(f), f.metadata, f.default)
    except ConfigError as exc:
        raise _fail(src, lines, table, key, str(exc).removeprefix(f"{key} ")) from None
    if isinstance(value, list):
        return tuple(float(v) for v in value)
    if _hint(f) is float:
        return float(value)
    return value


def _path(src: str, lines: _Lines, table: str, key: str, value: Any,
          f: dataclasses.Field[Any]) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or not 1 <= len(value) <= MAX_PATH_POINTS:
        raise _fail(src, lines, table, key, f"must be a list of 1 to {MAX_PATH_POINTS} points "
                    f"[x, y], got {value!r}"[:200])
    for p in value:  # each point: 2 numbers in the field's range
        try:
            check_field(f"{key} point", p, tuple, f.metadata, (0.0, 0.0))
        except ConfigError as exc:
            raise _fail(src, lines, table, key, str(exc).removeprefix(f"{key} ")) from None
    return tuple((float(p[0]), float(p[1])) for p in value)


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return get_type_hints(cls)


def _hint(f: dataclasses.Field[Any]) -> Any:
    for cls in _SPECS:
        if cls.__dataclass_fields__.get(f.name) is f:
            return _hints(cls)[f.name]
    raise AssertionError(f.name)  # pragma: no cover


def _table(src: str, lines: _Lines, name: str, data: Any, cls: type, required: tuple[str, ...] = ()
           ) -> Any:
    if not isinstance(data, dict):
        raise _fail(src, lines, "", name, "must be a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for key, value in data.items():
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else f"; valid keys: {', '.join(fields)}"
            raise _fail(src, lines, name, key, f"unknown key{hint}")
        values[key] = _convert(src, lines, name, key, value, fields[key])
    for key in required:
        if key not in values:
            raise ScenarioError(f"{src}: [{name}]{_where(lines, name, '')} is missing the required "
                                f"key '{key}'")
    return cls(**values)


def _obstacle(src: str, lines: _Lines, i: int, data: Any) -> ObstacleSpec:
    table = f"obstacles[{i}]"
    if not isinstance(data, dict):
        raise _fail(src, lines, "", table, "must be a table")
    kind = data.get("kind")
    if kind not in OBSTACLE_KINDS:
        raise _fail(src, lines, table, "kind", f"must be one of {', '.join(OBSTACLE_KINDS)}, "
                    f"got {kind!r}")
    if "position" not in data:
        raise ScenarioError(f"{src}: [[obstacles]] #{i + 1}{_where(lines, table, '')} is missing "
                            "the required key 'position'")
    round_ = kind in ROUND_KINDS
    need = ("radius_m", "height_m") if round_ else ("size_m",)
    allowed = {"kind", "position", "texture", "name", "path", "speed_mps", "start_s"} | set(need)
    if not round_:
        allowed.add("yaw_deg")
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise _fail(src, lines, table, key, f"is not a key of a {kind} obstacle{hint}")
    for key in need:
        if key not in data:
            raise ScenarioError(f"{src}: [[obstacles]] #{i + 1} ({kind}){_where(lines, table, '')} "
                                f"is missing the required key '{key}'")
    fields = {f.name: f for f in dataclasses.fields(ObstacleSpec)}
    values = {k: _convert(src, lines, table, k, v, fields[k]) for k, v in data.items()}
    if values.get("path") and "speed_mps" not in values:
        raise _fail(src, lines, table, "path", "needs speed_mps, the speed along it in m/s")
    if ("speed_mps" in values or "start_s" in values) and not values.get("path"):
        key = "speed_mps" if "speed_mps" in values else "start_s"
        raise _fail(src, lines, table, key, "needs path, the points [x, y] the obstacle moves to")
    return ObstacleSpec(**values)


_FAULT_KEYS = {"latency": ("latency_s",), "exposure": ("gain",)}


def _fault(src: str, lines: _Lines, i: int, data: Any) -> FaultSpec:
    table = f"faults[{i}]"
    if not isinstance(data, dict):
        raise _fail(src, lines, "", table, "must be a table")
    kind = data.get("kind")
    if kind not in FAULT_KINDS:
        raise _fail(src, lines, table, "kind", f"must be one of {', '.join(FAULT_KINDS)}, "
                    f"got {kind!r}")
    if "start_s" not in data:
        raise ScenarioError(f"{src}: [[faults]] #{i + 1} ({kind}){_where(lines, table, '')} is "
                            "missing the required key 'start_s'")
    if "duration_s" not in data and "rate" not in data:
        raise ScenarioError(f"{src}: [[faults]] #{i + 1} ({kind}){_where(lines, table, '')} "
                            "needs a duration_s or a rate")
    allowed = ["kind", "start_s", "duration_s", "rate", *_FAULT_KEYS.get(kind, ())]
    values: dict[str, Any] = {"kind": kind}
    for key, value in data.items():
        if key == "kind":
            continue
        if key not in allowed:
            close = difflib.get_close_matches(key, allowed[1:], n=1, cutoff=0.7)
            hint = f"; did you mean '{close[0]}'?" if close else f"; valid keys: {', '.join(allowed)}"
            raise _fail(src, lines, table, key, f"is not a key of a {kind} fault{hint}")
        values[key] = _convert(src, lines, table, key, value, _FAULT_FIELDS[key])
    return FaultSpec(**values)


_FAULT_FIELDS = {f.name: f for f in dataclasses.fields(FaultSpec)}


def parse(text: str, source: str = "<scenario>") -> Scenario:
    """A :class:`Scenario` from TOML text; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: not valid TOML: arrays or tables nested too "
                            "deeply") from None
    lines = _Lines(text)
    for key in data:
        if key not in _TOP_KEYS:
            close = difflib.get_close_matches(key, list(_TOP_KEYS), n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise _fail(source, lines, "", key, f"unknown key{hint}")
    for key in ("name", "description", "drone", "camera"):
        if key not in data:
            raise ScenarioError(f"{source}: missing the required key '{key}'")
    for key in ("name", "description"):
        if not isinstance(data[key], str):
            raise _fail(source, lines, "", key, f"must be a string, got {data[key]!r}")
    tables = {name: _table(source, lines, name, data.get(name, {}), cls, _REQUIRED.get(name, ()))
              for name, cls in _TABLE_TYPES.items()}
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise _fail(source, lines, "", "obstacles", "must be an array of tables [[obstacles]]")
    if len(obstacles) > MAX_OBSTACLES:
        where = _where(lines, f"obstacles[{MAX_OBSTACLES}]", "")
        raise ScenarioError(f"{source}: [[obstacles]] #{MAX_OBSTACLES + 1}{where}: the simulator "
                            f"takes at most {MAX_OBSTACLES} obstacles")
    obs = tuple(_obstacle(source, lines, i, ob) for i, ob in enumerate(obstacles))
    obs = tuple(dataclasses.replace(o, name=o.name or f"{o.kind} {i + 1}")
                for i, o in enumerate(obs))
    faults = data.get("faults", [])
    if not isinstance(faults, list):
        raise _fail(source, lines, "", "faults", "must be an array of tables [[faults]]")
    fault_specs = tuple(_fault(source, lines, i, f) for i, f in enumerate(faults))
    for table, key in (("randomize", "start_y_m"), ("randomize", "start_x_m"),
                       ("scene", "backdrop_radius_m")):
        lo, hi = getattr(tables[table], key)
        if hi < lo:
            raise _fail(source, lines, table, key, "must be [min, max] with min <= max")
    d = tables["drone"]
    if d.goal_x_m <= d.start[0]:
        raise _fail(source, lines, "drone", "goal_x_m", "must lie ahead of the start (x)")
    if d.speed_mps > d.max_speed_mps:
        raise _fail(source, lines, "drone", "speed_mps",
                    f"must be at most drone.max_speed_mps ({d.max_speed_mps:g} m/s)")
    c = tables["camera"]
    if c.vibration_deg > 0 and c.vibration_hz <= 0:
        raise _fail(source, lines, "camera", "vibration_hz",
                    "must be more than 0 when camera.vibration_deg is set")
    return Scenario(name=data["name"], description=data["description"], obstacles=obs,
                    source=source, faults=fault_specs, **tables)


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with looming."""
    folder = resources.files("looming.sim") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load(spec: str | Path) -> Scenario:
    """A scenario from a file path or a built-in name."""
    path = Path(spec)
    if path.suffix == ".toml" or path.exists():
        if not path.exists():
            raise ScenarioError(f"scenario file {path} does not exist")
        try:
            text = read_user_text(path, "scenario file")
        except ConfigError as exc:
            raise ScenarioError(str(exc)) from None
        return parse(text, str(path))
    names = builtin_names()
    if str(spec) not in names:
        close = difflib.get_close_matches(str(spec), names, n=1, cutoff=0.4)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ScenarioError(f"unknown scenario '{spec}': give a .toml file or one of "
                            f"{', '.join(names)}{hint}")
    text = (resources.files("looming.sim") / "scenarios" / f"{spec}.toml").read_text("utf-8")
    return parse(text, f"{spec}.toml")
