"""The sweep file: what to fly and evaluate, under which settings (docs/sweep.md).

A sweep file is TOML with these tables (every one optional except that something must be run):

* ``[sweep]``: ``name``, ``modes`` (list), ``config`` (a base TOML file or preset), and
  ``workers``;
* ``[set]``: parameters fixed for every task (``decision.on_threshold = 0.5``);
* ``[grid]``: axes whose every combination is a setting (``decision.on_threshold = [0.4, 0.5]``);
* ``[zip]``: axes of equal length taken together (the i-th values form setting i);
* ``[random]``: ``samples = N`` settings drawn (``seed``) from ranges ``key = [lo, hi]``,
  ``key = {range = [lo, hi], log = true}`` or ``key = {choices = [...]}``;
* ``[flights]``: ``scenarios`` (built-in names or files), ``seeds`` (integers, ``"scenario"`` for a
  scenario's own seed), ``runs`` per scenario and seed;
* ``[[eval]]``: ``kind`` (collision, foreground, tracking), ``datasets`` and the evaluation's
  options (``fps = 10``); ``pooled = true`` scores the collision datasets as one;
* ``[probe]``: ``tasks`` that only sleep ``sleep_s``: an engine's per-task overhead.

Every error is one sentence naming the file, the key and its line.
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from looming.config import Config, Mode, from_dict, keys, load_toml, parse_override
from looming.errors import ConfigError, LoomingError, read_user_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class SpecError(LoomingError, ValueError):
    """The sweep file is invalid; the message names the key and its line."""


#: The evaluations a sweep can run and the options each takes: name -> a type (positive
#: numbers), ``(float, 0)`` (numbers >= 0) or a tuple of the allowed words.
EVALUATIONS: dict[str, dict[str, Any]] = {
    "collision": {"fps": float, "clear_s": (float, 0), "gap": ("carry", "reset")},
    "foreground": {"limit": int},
    "tracking": {"tolerance_px": float},
}
TABLES = ("sweep", "set", "grid", "zip", "random", "flights", "eval", "probe")
_TABLE_KEYS = {
    "sweep": ("name", "modes", "config", "workers"),
    "flights": ("scenarios", "seeds", "runs"),
    "probe": ("tasks", "sleep_s"),
}
SCENARIO_SEED = "scenario"
#: the most tasks, settings and workers a sweep takes (past them the plan alone costs minutes and
#: gigabytes); seeds are numpy's (non-negative, 32 bits), as for ``looming sim --seed``.
MAX_TASKS, MAX_SETTINGS, MAX_WORKERS, MAX_SEED = 100_000, 100_000, 256, 2**32 - 1


@dataclass(frozen=True)
class Setting:
    """One combination of parameter values (``stage.key -> value``) on top of the base config."""

    values: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        return " ".join(f"{k}={_fmt(v)}" for k, v in self.values) or "base"

    def as_dict(self) -> dict[str, Any]:
        return dict(self.values)


@dataclass(frozen=True)
class EvalSpec:
    kind: str
    datasets: tuple[Path, ...]
    options: dict[str, Any] = field(default_factory=dict)
    pooled: bool = False


@dataclass(frozen=True)
class Spec:
    """A parsed and validated sweep file."""

    path: Path
    name: str
    modes: tuple[Mode, ...]
    base: Config
    axes: tuple[str, ...]
    settings: tuple[Setting, ...]
    scenarios: tuple[str, ...] = ()
    seeds: tuple[int | None, ...] = (None,)
    runs: int = 1
    evals: tuple[EvalSpec, ...] = ()
    probe_tasks: int = 0
    probe_sleep_s: float = 0.0
    workers: int | None = None

    def config_for(self, setting: Setting) -> Config:
        """The base config with the setting's values applied (validated at parse time)."""
        return from_dict(_nest(setting.as_dict()), self.base)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v).lower() if isinstance(v, bool) else str(v)


class _Lines:
    """The line of each key in the TOML text (tomllib gives none): ``(table, dotted key) -> n``."""

    _KEY = re.compile(r"""^((?:[A-Za-z0-9_\-]+|"[^"]*"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|"[^"]*"|'[^']*'))*)\s*=""")

    def __init__(self, text: str) -> None:
        self.rows: dict[tuple[str, str], int] = {}
        table, n_eval = "", 0
        for i, raw in enumerate(text.splitlines(), 1):
            line = raw.strip()
            if line.startswith("[["):
                name = _unquote(line.split("]]", 1)[0][2:])
                if name == "eval":
                    table = f"eval[{n_eval}]"
                    n_eval += 1
                else:
                    table = name
                self.rows.setdefault((table, ""), i)
            elif line.startswith("["):
                table = _unquote(line.split("]", 1)[0][1:])
                self.rows.setdefault((table, ""), i)
            else:
                m = self._KEY.match(line)
                if m:
                    full = f"{table}.{_unquote(m.group(1))}" if table else _unquote(m.group(1))
                    # a dotted table name ([grid.decision]) or a dotted key: index by the top table
                    top, _, rest = full.partition(".")
                    if top == "eval" and table.startswith("eval["):
                        top, rest = table, _unquote(m.group(1))
                    self.rows.setdefault((top, rest), i)

    def of(self, table: str, key: str = "") -> int | None:
        return self.rows.get((table, key)) or (self.rows.get((table, "")) if key else None)


def _unquote(text: str) -> str:
    return ".".join(p.strip().strip("\"'") for p in re.findall(
        r"""\s*(?:"[^"]*"|'[^']*'|[^.]+)\s*""", text.strip()))


class _Ctx:
    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = _Lines(text)

    def error(self, table: str, key: str, msg: str) -> SpecError:
        if not table:  # a top-level key names a table
            table, key = key, ""
        n = self.lines.of(table, key)
        name = f"{table}.{key}" if key else table
        name = name or "the file"
        where = f" (line {n})" if n else ""
        return SpecError(f"{self.path}: {name}{where}: {msg}")


def _flatten(ctx: _Ctx, table: str, data: dict[str, Any], leaf_ok: Any = None) -> dict[str, Any]:
    """``{stage: {key: v}}`` or ``{"stage.key": v}`` -> ``{"stage.key": v}``, keys checked."""
    valid = keys()
    out: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if prefix.count(".") < 1 and isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
            return
        if prefix not in valid:
            close = difflib.get_close_matches(prefix, valid, n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ctx.error(table, prefix, f"unknown configuration key{hint}")
        out[prefix] = value

    for k, v in data.items():
        if leaf_ok is not None and k in leaf_ok:
            continue
        walk(k, v)
    return out


def _nest(flat: dict[str, Any]) -> dict[str, dict[str, Any]]:
    nested: dict[str, dict[str, Any]] = {}
    for dotted, value in flat.items():
        stage, key = dotted.split(".", 1)
        nested.setdefault(stage, {})[key] = value
    return nested


def _check_value(ctx: _Ctx, table: str, key: str, value: Any, base: Config) -> None:
    try:
        from_dict(_nest({key: value}), base)
    except ConfigError as exc:
        raise ctx.error(table, key, str(exc).replace(f"{key} ", "", 1)) from None


def _int(ctx: _Ctx, table: str, key: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ctx.error(table, key, f"must be an integer in [{lo}, {hi}], got {_short(value)}")
    return value


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _list(ctx: _Ctx, table: str, key: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise ctx.error(table, key, f"must be a non-empty list, got {value!r}")
    return value


def _known(ctx: _Ctx, table: str, data: dict[str, Any], allowed: tuple[str, ...]) -> None:
    for k in data:
        if k not in allowed:
            close = difflib.get_close_matches(k, list(allowed), n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else f" (valid: {', '.join(allowed)})"
            raise ctx.error(table, k, f"unknown key{hint}")


def _random_settings(ctx: _Ctx, data: dict[str, Any], base: Config) -> list[dict[str, Any]]:
    if "samples" not in data:
        raise ctx.error("random", "", "needs samples = N, the number of settings to draw")
    n = _int(ctx, "random", "samples", data["samples"], 1, MAX_SETTINGS)
    seed = _int(ctx, "random", "seed", data.get("seed", 0), 0, MAX_SEED)
    axes = _flatten(ctx, "random", data, leaf_ok=("samples", "seed"))
    if not axes:
        raise ctx.error("random", "", "names no parameter to draw (key = [lo, hi])")
    rng = np.random.default_rng(seed)
    draws: dict[str, list[Any]] = {}
    for key, spec in axes.items():
        log_scale, choices, rng_lo_hi = False, None, None
        if isinstance(spec, dict):
            _known(ctx, "random", {f"{key}.{k}": v for k, v in spec.items()},
                   (f"{key}.range", f"{key}.log", f"{key}.choices"))
            if "choices" in spec:
                choices = _list(ctx, "random", key, spec["choices"])
            else:
                rng_lo_hi = spec.get("range")
                log_scale = spec.get("log", False)
                if not isinstance(log_scale, bool):
                    raise ctx.error("random", key, f"log must be true or false, got {log_scale!r}")
        else:
            rng_lo_hi = spec
        if choices is not None:
            for c in choices:
                _check_value(ctx, "random", key, c, base)
            draws[key] = [choices[int(i)] for i in rng.integers(0, len(choices), n)]
            continue
        ok = (isinstance(rng_lo_hi, list) and len(rng_lo_hi) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in rng_lo_hi) and rng_lo_hi[0] <= rng_lo_hi[1])
        if not ok:
            raise ctx.error("random", key, "must be a range [lo, hi] with lo <= hi, "
                            "{range = [lo, hi], log = true} or {choices = [...]}, "
                            f"got {spec!r}")
        lo, hi = rng_lo_hi  # type: ignore[misc]
        if log_scale and lo <= 0:
            raise ctx.error("random", key, f"a log range must be positive, got {rng_lo_hi!r}")
        _check_value(ctx, "random", key, lo, base)
        _check_value(ctx, "random", key, hi, base)
        integer = isinstance(lo, int) and isinstance(hi, int)
        if log_scale:
            u = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
        else:
            u = rng.uniform(lo, hi, n)
        draws[key] = ([int(round(v)) for v in u] if integer
                      else [float(f"{v:.6g}") for v in u])
    return [{k: draws[k][i] for k in axes} for i in range(n)]


def parse(text: str, path: str | Path = "<sweep>", overrides: list[str] | None = None) -> Spec:
    """A :class:`Spec` from the sweep file's text; relative paths are relative to ``path``.
    ``overrides`` (``stage.key=value``, the command line's ``--set``) join ``[set]``."""
    p = Path(path)
    ctx = _Ctx(p, text)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p} is not valid TOML: {exc}") from None
    _known(ctx, "", data, TABLES)
    for name in TABLES:
        if name in data and name != "eval" and not isinstance(data[name], dict):
            raise ctx.error(name, "", f"must be a table [{name}]")
    here = p.parent if p.name != "<sweep>" else Path.cwd()

    sweep = data.get("sweep", {})
    _known(ctx, "sweep", sweep, _TABLE_KEYS["sweep"])
    name = sweep.get("name", p.stem)
    if not isinstance(name, str):
        raise ctx.error("sweep", "name", f"must be a string, got {name!r}")
    if not name.strip() or any(c in name for c in "/\\\0") or name.strip(".") == "":
        raise ctx.error("sweep", "name", "must be a name (it names the output folder "
                        f"out/sweep-NAME), not empty or a path, got {name!r}")
    modes_raw = sweep.get("modes", ["proposed"])
    modes = []
    for m in _list(ctx, "sweep", "modes", modes_raw):
        try:
            modes.append(Mode.parse(m))
        except ConfigError as exc:
            raise ctx.error("sweep", "modes", str(exc)) from None
    base = Config()
    if "config" in sweep:
        cfg_name = sweep["config"]
        if not isinstance(cfg_name, str):
            raise ctx.error("sweep", "config", f"must be a file name or preset, got {cfg_name!r}")
        cfg_path = here / cfg_name if (here / cfg_name).exists() else Path(cfg_name)
        try:
            base = load_toml(cfg_path)
        except ConfigError as exc:
            raise ctx.error("sweep", "config", str(exc)) from None
    workers = None
    if "workers" in sweep:
        workers = _int(ctx, "sweep", "workers", sweep["workers"], 1, MAX_WORKERS)

    fixed = _flatten(ctx, "set", data.get("set", {}))
    for k, v in fixed.items():
        _check_value(ctx, "set", k, v, base)
    for text_ in overrides or []:
        stage, key, value = parse_override(text_)
        dotted = f"{stage}.{key}"
        try:
            from_dict({stage: {key: value}}, base)
        except ConfigError as exc:
            raise SpecError(f"--set {text_}: {exc}") from None
        fixed[dotted] = value
    if fixed:
        base = from_dict(_nest(fixed), base)

    grid = _flatten(ctx, "grid", data.get("grid", {}))
    for k, vs in grid.items():
        for v in _list(ctx, "grid", k, vs):
            _check_value(ctx, "grid", k, v, base)
    zipped = _flatten(ctx, "zip", data.get("zip", {}))
    lengths = {k: len(_list(ctx, "zip", k, vs)) for k, vs in zipped.items()}
    if len(set(lengths.values())) > 1:
        k = next(iter(lengths))
        raise ctx.error("zip", k, "the lists of [zip] must have one length, got "
                        + ", ".join(f"{a}: {n}" for a, n in lengths.items()))
    for k, vs in zipped.items():
        for v in vs:
            _check_value(ctx, "zip", k, v, base)
    random = _random_settings(ctx, data["random"], base) if "random" in data else [{}]
    axes: list[str] = []
    for table, names in (("grid", grid), ("zip", zipped),
                         ("random", random[0] if random else {})):
        for k in names:
            if k in axes or k in fixed:
                raise ctx.error(table, k, "is set twice (in [set], [grid], [zip] or [random])")
            axes.append(k)
    n_settings = math.prod(len(v) for v in grid.values()) * max(1, next(iter(lengths.values()), 0)) \
        * len(random)
    if n_settings > MAX_SETTINGS:
        table = "grid" if grid else ("zip" if zipped else "random")
        raise ctx.error(table, "", f"makes {n_settings:,} settings, more than a sweep takes "
                        f"({MAX_SETTINGS:,}): use fewer values, or [random] samples")
    combos_grid = [dict(zip(grid, vs, strict=True)) for vs in itertools.product(*grid.values())]
    n_zip = next(iter(lengths.values()), 0)
    combos_zip = [{k: zipped[k][i] for k in zipped} for i in range(n_zip)] or [{}]
    settings = []
    for g, z, r in itertools.product(combos_grid, combos_zip, random):
        values = {**g, **z, **r}
        settings.append(Setting(tuple((k, values[k]) for k in axes)))
    for s in settings:  # combinations can break a cross-key rule (off_threshold <= on_threshold)
        try:
            from_dict(_nest(s.as_dict()), base)
        except ConfigError as exc:
            table = "grid" if grid else ("zip" if zipped else "random")
            raise ctx.error(table, "", f"the setting {s.label} is invalid: {exc}") from None

    scenarios: list[str] = []
    seeds: list[int | None] = [None]
    runs = 1
    if "flights" in data:
        fl = data["flights"]
        _known(ctx, "flights", fl, _TABLE_KEYS["flights"])
        if "scenarios" not in fl:
            raise ctx.error("flights", "", "needs scenarios = [...] (built-in names or files)")
        from looming.sim.scenario import load

        for s in _list(ctx, "flights", "scenarios", fl["scenarios"]):
            if not isinstance(s, str):
                raise ctx.error("flights", "scenarios", f"must hold names or files, got {s!r}")
            ref = str((here / s).resolve()) if (s.endswith(".toml") or (here / s).exists()) else s
            try:
                load(ref)
            except LoomingError as exc:
                raise ctx.error("flights", "scenarios", str(exc)) from None
            scenarios.append(ref)
        seeds = []
        for s in _list(ctx, "flights", "seeds", fl.get("seeds", [SCENARIO_SEED])):
            if s == SCENARIO_SEED:
                seeds.append(None)
            elif isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_SEED:
                seeds.append(s)
            else:
                raise ctx.error("flights", "seeds", f"must hold integers in [0, {MAX_SEED}] or "
                                f"\"{SCENARIO_SEED}\" (the scenario's own seed), got "
                                f"{_short(s)}")
        runs = _int(ctx, "flights", "runs", fl.get("runs", 1), 1, MAX_TASKS)

    evals = []
    raw_evals = data.get("eval", [])
    if isinstance(raw_evals, dict) or not isinstance(raw_evals, list):
        raise ctx.error("eval", "", "must be an array of tables [[eval]]")
    for i, ev in enumerate(raw_evals):
        table = f"eval[{i}]"
        kind = ev.get("kind")
        if kind not in EVALUATIONS:
            raise ctx.error(table, "kind", f"must be one of {', '.join(EVALUATIONS)}, "
                            f"got {kind!r}")
        opts = EVALUATIONS[kind]
        _known(ctx, table, ev, ("kind", "datasets", "pooled", *opts))
        pooled = ev.get("pooled", False)
        if not isinstance(pooled, bool) or (pooled and kind != "collision"):
            raise ctx.error(table, "pooled", "must be true or false (collision only: one task "
                            f"scores every dataset pooled), got {pooled!r}")
        if "datasets" not in ev:
            raise ctx.error(table, "", "needs datasets = [\"DIR\", ...]")
        dsets = []
        for d in _list(ctx, table, "datasets", ev["datasets"]):
            if not isinstance(d, str):
                raise ctx.error(table, "datasets", f"must hold folder names, got {d!r}")
            dp = (here / d).resolve()
            if not dp.is_dir():
                raise ctx.error(table, "datasets", f"the dataset folder {dp} does not exist")
            dsets.append(dp)
        options: dict[str, Any] = {}
        for k, rule in opts.items():
            if k not in ev:
                continue
            v = ev[k]
            number = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            if isinstance(rule, tuple) and isinstance(rule[0], str):
                if v not in rule:
                    raise ctx.error(table, k, f"must be one of {', '.join(rule)}, got {v!r}")
                options[k] = v
            elif isinstance(rule, tuple):
                if not number or v < rule[1]:
                    raise ctx.error(table, k, f"must be a number >= {rule[1]}, got {v!r}")
                options[k] = rule[0](v)
            else:
                good = number and v > 0 and (rule is float or isinstance(v, int))
                if not good:
                    raise ctx.error(table, k, f"must be a positive {rule.__name__}, got {v!r}")
                options[k] = rule(v)
        evals.append(EvalSpec(kind, tuple(dsets), options, pooled))

    probe_tasks, probe_sleep = 0, 0.0
    if "probe" in data:
        pr = data["probe"]
        _known(ctx, "probe", pr, _TABLE_KEYS["probe"])
        probe_tasks = _int(ctx, "probe", "tasks", pr.get("tasks", 0), 1, MAX_TASKS)
        probe_sleep = pr.get("sleep_s", 0.0)
        if (isinstance(probe_sleep, bool) or not isinstance(probe_sleep, (int, float))
                or not 0 <= probe_sleep <= 3600):
            raise ctx.error("probe", "sleep_s", f"must be a number of seconds in [0, 3600], got "
                            f"{probe_sleep!r}")
    if not scenarios and not evals and not probe_tasks:
        raise SpecError(f"{p}: nothing to run: add [flights], [[eval]] or [probe]")
    per_setting = len(scenarios) * len(seeds) * runs + sum(
        1 if ev.pooled else len(ev.datasets) for ev in evals)
    n_tasks = len(settings) * len(modes) * per_setting + probe_tasks
    if n_tasks > MAX_TASKS:
        raise SpecError(f"{p}: the sweep makes {n_tasks:,} tasks, more than one sweep takes "
                        f"({MAX_TASKS:,}): split it into several files, or use fewer settings, "
                        "seeds or runs")
    return Spec(path=p, name=name, modes=tuple(modes), base=base, axes=tuple(axes),
                settings=tuple(settings), scenarios=tuple(scenarios), seeds=tuple(seeds),
                runs=runs, evals=tuple(evals), probe_tasks=probe_tasks,
                probe_sleep_s=float(probe_sleep), workers=workers)


def load(path: str | Path, overrides: list[str] | None = None) -> Spec:
    """Read and validate a sweep file (``overrides``: ``stage.key=value`` added to ``[set]``)."""
    p = Path(path)
    try:
        text = read_user_text(p, "sweep file")
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    return parse(text, p, overrides)


__all__ = ["EVALUATIONS", "EvalSpec", "Setting", "Spec", "SpecError", "load", "parse"]
