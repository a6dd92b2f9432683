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

OBSTACLE_KINDS = ("tree", "car", "box", "wall")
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
    exposure_std: float = 0.0


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle (``[[obstacles]]``). Trees use ``radius_m``/``height_m``; the others
    ``size_m`` = [length along x at yaw 0, width, height] and ``yaw_deg``."""

    kind: str
    position: tuple[float, float]
    radius_m: float = 0.0
    height_m: float = 0.0
    size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_deg: float = 0.0
    texture: str = ""
    name: str = ""


@dataclass(frozen=True)
class SceneSpec:
    """The surroundings (``[scene]``)."""

    ground: str = "grass"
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
        obs.append(dataclasses.replace(
            ob, position=(ob.position[0] + float(dx), ob.position[1] + float(dy))))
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
_POSITIVE = {"speed_mps", "radius_m", "max_time_s", "physics_hz", "tau_s", "max_accel_mps2",
             "max_speed_mps", "wobble_tau_s", "attitude_tau_s", "width", "height", "hfov_deg", "fps", "height_m"}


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
        if key in _POSITIVE and value <= 0:
            raise bad("positive")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad("a number")
        if key in _POSITIVE and value <= 0:
            raise bad("positive")
        if value < 0 and key not in ("yaw_deg", "pitch_deg", "light_azimuth_deg"):
            raise bad("at least 0")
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
            raise bad(f"a list of {n} numbers")
        return tuple(float(v) for v in value)
    raise AssertionError(default)  # pragma: no cover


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
    need = ("radius_m", "height_m") if kind == "tree" else ("size_m",)
    allowed = {"kind", "position", "texture", "name"} | set(need)
    if kind != "tree":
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
    if kind != "tree" and min(values["size_m"]) <= 0:
        raise _fail(src, lines, table, "size_m", "must be three positive lengths")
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
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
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
