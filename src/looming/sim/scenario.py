"""Scenario files: the scene, the drone, the camera and the randomisation of a simulated flight.

A scenario is a TOML file (see ``docs/simulator.md`` for every key) or the name of a built-in one
(``single-tree``, ``two-trees``, ``two-cars``: the thesis's Experiments 1-3, Section 5.3). Axes:
x forward (the flight direction at the start), y to the left, z up; metres and degrees.

A bad file raises :class:`ScenarioError` naming the key and, where it can be found, its line.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from looming.errors import LoomingError
from looming.sim.faults import FAULT_BOUNDS, FAULT_KINDS, FaultSpec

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


@dataclass(frozen=True)
class DroneSpec:
    """The simulated vehicle (``[drone]``)."""

    start: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw_deg: float = 0.0
    speed_mps: float = 1.0
    radius_m: float = 0.3
    goal_x_m: float = 12.0
    max_time_s: float = 30.0
    physics_hz: float = 60.0
    tau_s: float = 0.25
    max_accel_mps2: float = 2.0
    max_speed_mps: float = 2.0
    max_yaw_rate_radps: float = 1.5
    wobble_deg: float = 1.0
    wobble_tau_s: float = 0.4
    attitude_tau_s: float = 0.15
    wind_mps: tuple[float, float] = (0.0, 0.0)
    gust_mps: float = 0.0
    gust_tau_s: float = 2.0
    drag_per_s: float = 0.4


@dataclass(frozen=True)
class CameraSpec:
    """The forward camera (``[camera]``); defaults like the AR.Drone 2.0 front camera as streamed."""

    width: int = 640
    height: int = 360
    hfov_deg: float = 90.0
    fps: float = 15.0
    latency_s: float = 0.0
    noise_std: float = 2.0
    pitch_deg: float = 0.0
    motion_blur: float = 0.0
    blur_samples: int = 3
    exposure_std: float = 0.0
    auto_exposure_ev: float = 0.0
    vibration_deg: float = 0.0
    vibration_hz: float = 0.0


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle (``[[obstacles]]``). Trees, poles, signs and people use
    ``radius_m``/``height_m``; the others ``size_m`` = [length along x at yaw 0, width, height]
    and ``yaw_deg``. A moving obstacle goes from ``position`` through the ``path`` points at
    ``speed_mps``, starting at ``start_s`` into the flight, and stops at the last one."""

    kind: str
    position: tuple[float, float]
    radius_m: float = 0.0
    height_m: float = 0.0
    size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_deg: float = 0.0
    texture: str = ""
    name: str = ""
    path: tuple[tuple[float, float], ...] = ()
    speed_mps: float = 0.0
    start_s: float = 0.0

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

    ground: str = "grass"
    road_width_m: float = 0.0
    road_markings: bool = False
    shadows: bool = False
    backdrop_trees: int = 24
    backdrop_radius_m: tuple[float, float] = (18.0, 40.0)
    light_azimuth_deg: float = 150.0
    light_elevation_deg: float = 50.0
    light: float = 0.85
    ambient: float = 0.45


@dataclass(frozen=True)
class RandomizeSpec:
    """Per-run variation (``[randomize]``): run k of seed s draws from ``(s, k)``."""

    seed: int = 0
    start_y_m: tuple[float, float] = (0.0, 0.0)
    start_x_m: tuple[float, float] = (0.0, 0.0)
    jitter_m: float = 0.0
    textures: bool = True
    light_deg: float = 10.0
    start_time_s: float = 0.0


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
            spec = getattr(out, table)
            out = dataclasses.replace(out, **{table: dataclasses.replace(spec, **values)})
        return out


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
#: what the simulator can honour, per key: (low, high, low excluded); tuples are checked per value
_BOUNDS: dict[str, tuple[float, float, bool]] = {
    "drone.start": (-1000.0, 1000.0, False),
    "drone.speed_mps": (0.0, 10.0, True),
    "drone.radius_m": (0.0, 3.0, True),
    "drone.goal_x_m": (-1000.0, 1000.0, False),
    "drone.max_time_s": (0.0, 600.0, True),
    "drone.yaw_deg": (-360.0, 360.0, False),
    "drone.physics_hz": (1.0, 1000.0, False),
    "drone.tau_s": (0.0, 10.0, True),
    "drone.max_accel_mps2": (0.0, 50.0, True),
    "drone.max_speed_mps": (0.0, 30.0, True),
    "drone.max_yaw_rate_radps": (0.0, 10.0, True),
    "drone.wobble_deg": (0.0, 20.0, False),
    "drone.wobble_tau_s": (0.0, 10.0, True),
    "drone.attitude_tau_s": (0.0, 5.0, True),
    "drone.wind_mps": (-20.0, 20.0, False),
    "drone.gust_mps": (0.0, 15.0, False),
    "drone.gust_tau_s": (0.0, 60.0, True),
    "drone.drag_per_s": (0.0, 5.0, False),
    "camera.width": (32, 1920, False),
    "camera.height": (24, 1080, False),
    "camera.hfov_deg": (10.0, 150.0, False),
    "camera.fps": (0.0, 120.0, True),
    "camera.latency_s": (0.0, 2.0, False),
    "camera.noise_std": (0.0, 50.0, False),
    "camera.pitch_deg": (-60.0, 60.0, False),
    "camera.motion_blur": (0.0, 1.0, False),
    "camera.blur_samples": (2, 8, False),
    "camera.exposure_std": (0.0, 1.0, False),
    "camera.auto_exposure_ev": (0.0, 2.0, False),
    "camera.vibration_deg": (0.0, 10.0, False),
    "camera.vibration_hz": (0.0, 200.0, False),
    "scene.road_width_m": (0.0, 60.0, False),
    "scene.backdrop_trees": (0, 200, False),
    "scene.backdrop_radius_m": (1.0, 85.0, False),
    "scene.light_azimuth_deg": (-360.0, 360.0, False),
    "scene.light_elevation_deg": (0.0, 90.0, False),
    "scene.light": (0.0, 2.0, False),
    "scene.ambient": (0.0, 2.0, False),
    "randomize.seed": (0, 2**32 - 1, False),
    "randomize.start_y_m": (-50.0, 50.0, False),
    "randomize.start_x_m": (-50.0, 50.0, False),
    "randomize.jitter_m": (0.0, 5.0, False),
    "randomize.light_deg": (0.0, 180.0, False),
    "randomize.start_time_s": (0.0, 60.0, False),
    "obstacle.position": (-1000.0, 1000.0, False),
    "obstacle.radius_m": (0.0, 20.0, True),
    "obstacle.height_m": (0.0, 100.0, True),
    "obstacle.size_m": (0.0, 200.0, True),
    "obstacle.yaw_deg": (-360.0, 360.0, False),
    "obstacle.path": (-1000.0, 1000.0, False),
    "obstacle.speed_mps": (0.0, 20.0, True),
    "obstacle.start_s": (0.0, 600.0, False),
}


def _bounds_of(table: str, key: str) -> tuple[float, float, bool] | None:
    return _BOUNDS.get(f"{'obstacle' if table.startswith('obstacles[') else table}.{key}")


def _check_bounds(bad: Any, table: str, key: str, values: list[float]) -> None:
    b = _bounds_of(table, key)
    if b is None:
        return
    lo, hi, open_lo = b
    for v in values:
        if (v <= lo if open_lo else v < lo) or v > hi:
            low = f"more than {lo:g}" if open_lo else f"at least {lo:g}"
            raise bad(f"{low} and at most {hi:g}")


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


def _convert(src: str, lines: _Lines, table: str, key: str, value: Any, default: Any) -> Any:
    def bad(what: str) -> ScenarioError:
        return _fail(src, lines, table, key, f"must be {what}, got {value!r}")

    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
        _check_bounds(bad, table, key, [value])
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad("a number")
        _check_bounds(bad, table, key, [value])
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if isinstance(default, tuple):
        n = len(default)
        if (not isinstance(value, list) or len(value) != n or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value)):
            if key == "path" and table.startswith("obstacles["):
                return _path(bad, table, key, value)
            raise bad(f"a list of {n} numbers")
        _check_bounds(bad, table, key, list(value))
        return tuple(float(v) for v in value)
    raise AssertionError(default)  # pragma: no cover


def _path(bad: Any, table: str, key: str, value: Any) -> tuple[tuple[float, float], ...]:
    ok = isinstance(value, list) and 1 <= len(value) <= MAX_PATH_POINTS and all(
        isinstance(p, list) and len(p) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in p)
        for p in value)
    if not ok:
        raise bad(f"a list of 1 to {MAX_PATH_POINTS} points [x, y]")
    _check_bounds(bad, table, key, [float(v) for p in value for v in p])
    return tuple((float(p[0]), float(p[1])) for p in value)


def _table(src: str, lines: _Lines, name: str, data: Any, cls: type, required: tuple[str, ...] = ()
           ) -> Any:
    if not isinstance(data, dict):
        raise _fail(src, lines, "", name, "must be a table")
    defaults = {f.name: f.default for f in dataclasses.fields(cls)}
    values = {}
    for key, value in data.items():
        if key not in defaults:
            close = difflib.get_close_matches(key, list(defaults), n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else f"; valid keys: {', '.join(defaults)}"
            raise _fail(src, lines, name, key, f"unknown key{hint}")
        values[key] = _convert(src, lines, name, key, value, defaults[key])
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
    defaults = {f.name: f.default for f in dataclasses.fields(ObstacleSpec)}
    defaults["kind"], defaults["position"] = "", (0.0, 0.0)
    values = {k: _convert(src, lines, table, k, v, defaults[k]) for k, v in data.items()}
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
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise _fail(src, lines, table, key, f"must be a number, got {value!r}")
        lo, hi = FAULT_BOUNDS[key]
        if not lo <= value <= hi or (key in ("rate", "latency_s") and value <= 0):
            low = f"above {lo:g}" if key in ("rate", "latency_s") else f"at least {lo:g}"
            raise _fail(src, lines, table, key, f"must be {low} and at most {hi:g}, got {value!r}")
        values[key] = float(value)
    return FaultSpec(**values)


def parse(text: str, source: str = "<scenario>") -> Scenario:
    """A :class:`Scenario` from TOML text; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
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
    r = tables["randomize"]
    for key in ("start_y_m", "start_x_m"):
        lo, hi = getattr(r, key)
        if hi < lo:
            raise _fail(source, lines, "randomize", key, "must be [min, max] with min <= max")
    d = tables["drone"]
    if d.goal_x_m <= d.start[0]:
        raise _fail(source, lines, "drone", "goal_x_m", "must lie ahead of the start (x)")
    if not 0.0 <= d.start[2] <= 100.0:
        raise _fail(source, lines, "drone", "start", "must have a height z between 0 and 100 m")
    if d.speed_mps > d.max_speed_mps:
        raise _fail(source, lines, "drone", "speed_mps",
                    f"must be at most drone.max_speed_mps ({d.max_speed_mps:g} m/s)")
    c = tables["camera"]
    if c.vibration_deg > 0 and c.vibration_hz <= 0:
        raise _fail(source, lines, "camera", "vibration_hz",
                    "must be more than 0 when camera.vibration_deg is set")
    lo, hi = tables["scene"].backdrop_radius_m
    if hi < lo:
        raise _fail(source, lines, "scene", "backdrop_radius_m", "must be [min, max] with min <= max")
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
        if not path.is_file():
            raise ScenarioError(f"scenario file {path} does not exist")
        return parse(path.read_text(encoding="utf-8"), str(path))
    names = builtin_names()
    if str(spec) not in names:
        close = difflib.get_close_matches(str(spec), names, n=1, cutoff=0.4)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ScenarioError(f"unknown scenario '{spec}': give a .toml file or one of "
                            f"{', '.join(names)}{hint}")
    text = (resources.files("looming.sim") / "scenarios" / f"{spec}.toml").read_text("utf-8")
    return parse(text, f"{spec}.toml")
