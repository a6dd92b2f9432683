"""Bounds: every number that reaches looming has a finite range, and a value outside it is refused
with one sentence that names the value and the range.

One mechanism for the three ways in: the configuration schema (:func:`param` fields checked by
:func:`check_field`), the scenario files of the simulator (the same :func:`param` fields) and the
command-line options (:func:`check_number`, wrapped for argparse in ``looming._cli.common``).
NaN and infinity are outside every range.

>>> check_number("--duration", 30.0, 0.01, 86400.0, unit="s")
30.0
>>> check_number("--duration", float("nan"), 0.01, 86400.0, unit="s")
Traceback (most recent call last):
...
looming.errors.ConfigError: --duration must be a number in [0.01, 86400] s, got nan
"""

from __future__ import annotations

import difflib
import math
from dataclasses import field
from typing import Any

from looming.errors import ConfigError


def fmt(value: float) -> str:
    """A bound as people write it: ``86400``, ``0.01``, ``1e-06``."""
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    if math.isfinite(value) and float(value).is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:g}"


def range_text(lo: Any, hi: Any, unit: str = "") -> str:
    """``[lo, hi] unit``; per-item bounds (tuples) as ``[lo0, hi0] x [lo1, hi1] unit``."""
    if isinstance(lo, (tuple, list)):
        text = " x ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in zip(lo, hi, strict=True))
    else:
        text = f"[{fmt(lo)}, {fmt(hi)}]"
    return text + (f" {unit}" if unit else "")


def _bounds_ok(lo: Any, hi: Any, n: int | None) -> bool:
    if isinstance(lo, (tuple, list)) or isinstance(hi, (tuple, list)):
        return (isinstance(lo, (tuple, list)) and isinstance(hi, (tuple, list))
                and len(lo) == len(hi) == n and all(_bounds_ok(a, b, None)
                                                     for a, b in zip(lo, hi, strict=True)))
    return (lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi)
            and lo <= hi)


def _shown(value: Any) -> str:
    text = value if isinstance(value, str) and _is_number_text(value) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _finite(value: Any, integer: bool = False) -> bool:
    """A real number (an ``int`` when ``integer``) that is not NaN or infinite."""
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        return False
    return isinstance(value, int) or math.isfinite(value)


def _is_number_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def check_number(name: str, value: Any, lo: float, hi: float, *, unit: str = "",
                 integer: bool = False) -> Any:
    """``value`` if it is a finite number (an integer when ``integer``) in ``[lo, hi]``; else a
    :class:`ConfigError` naming ``name``, the value and the range."""
    kind = "an integer" if integer else "a number"
    if not _finite(value, integer) or not lo <= value <= hi:
        raise ConfigError(f"{name} must be {kind} in {range_text(lo, hi, unit)}, "
                          f"got {_shown(value)}")
    return value


def parse_number(name: str, text: str, lo: float, hi: float, *, unit: str = "",
                 integer: bool = False) -> Any:
    """A number from command-line text (``'1e3'``, ``'-3'``), checked by :func:`check_number`."""
    kind = "an integer" if integer else "a number"
    try:
        value: Any = int(text, 10) if integer else float(text)
    except (ValueError, TypeError):
        raise ConfigError(f"{name} must be {kind} in {range_text(lo, hi, unit)}, "
                          f"got {_shown(text)}") from None
    if not _finite(value, integer) or not lo <= value <= hi:
        raise ConfigError(f"{name} must be {kind} in {range_text(lo, hi, unit)}, "
                          f"got {_shown(text.strip())}")
    return value


def param(
    default: Any,
    doc: str,
    *,
    unit: str = "",
    lo: float | tuple[float, ...] | None = None,
    hi: float | tuple[float, ...] | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A schema field: its default, a one-line description, its unit and its valid range.

    A number (or a list / tuple of numbers) needs a finite ``lo`` and ``hi``: a field without a
    range is a schema error, raised when the module defining it is imported. Lists and tuples
    keep the length of their default.
    """
    numeric = (isinstance(default, (int, float)) and not isinstance(default, bool)) or (
        isinstance(default, (list, tuple)) and len(default) > 0
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in default))
    n = len(default) if isinstance(default, (list, tuple)) else None
    if numeric and not _bounds_ok(lo, hi, n):
        raise TypeError(f"schema error: the number field ({doc!r}) needs a finite range lo..hi "
                        "(per item: tuples of the default's length)")
    meta = {"doc": doc, "unit": unit, "lo": lo, "hi": hi, "choices": choices}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def suggest(name: str, candidates: list[str] | tuple[str, ...]) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""``."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def check_field(key: str, value: Any, typ: Any, meta: Any, default: Any = None) -> None:
    """Check ``value`` against a :func:`param` field of type ``typ`` (bool, int, float, str, a
    list or tuple of numbers of the default's length); raise :class:`ConfigError` naming ``key``.
    """
    base = getattr(typ, "__origin__", typ)
    lo, hi, unit = meta.get("lo"), meta.get("hi"), meta.get("unit", "")
    if base in (list, tuple):
        n = len(default) if isinstance(default, (list, tuple)) else None
        item_int = bool(default) and all(isinstance(v, int) for v in default)
        kind = "integers" if item_int and default else "numbers"
        rng = f" in {range_text(lo, hi, unit)}" if lo is not None and hi is not None else ""
        what = f"a list of {n} {kind}{rng}" if n else f"a list of {kind}{rng}"
        if (not isinstance(value, (list, tuple)) or (n is not None and len(value) != n)
                or not all(_finite(v, item_int) for v in value)):
            raise ConfigError(f"{key} must be {what}, got {_shown(value)}")
        if lo is not None and hi is not None:
            los = lo if isinstance(lo, (tuple, list)) else (lo,) * len(value)
            his = hi if isinstance(hi, (tuple, list)) else (hi,) * len(value)
            if not all(a <= v <= b for a, v, b in zip(los, value, his, strict=True)):
                raise ConfigError(f"{key} must be {what}, got {_shown(value)}")
        return
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {_shown(value)}")
        return
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {_shown(value)}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{key} must be one of {', '.join(choices)}, got "
                              f"{_shown(value)}{suggest(value, choices)}")
        return
    if typ in (int, float):
        assert lo is not None and hi is not None, key
        check_number(key, value, lo, hi, unit=unit, integer=typ is int)
        return
    raise TypeError(f"unsupported schema type for {key}: {typ}")  # pragma: no cover
