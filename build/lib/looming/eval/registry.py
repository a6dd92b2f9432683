"""The evaluations by name, behind one signature.

Every evaluation is ``evaluate(path, config, mode, **options) -> Report``: ``path`` the data
(a folder, several for ``collision``, a video or ``None`` for ``speed``), ``config`` the
parameters, ``mode`` the ablation, and options of its own (listed by :func:`options_of`). The
modules keep their own functions (``evaluate_foreground``, ``evaluate_collision``, ...); this
table is how the command line, and anyone else, finds and calls them:

    >>> from looming.eval.registry import evaluate
    >>> rep = evaluate("collision", "../shared/data/pulp-himax-collision", fps=10)  # doctest: +SKIP
    >>> rep.overall["f1"]  # doctest: +SKIP

A new evaluation is one module and one entry in :data:`EVALUATIONS`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from looming.config import Config, Mode
from looming.errors import ConfigError
from looming.eval.common import Report

#: what ``path`` can be: a folder or file, several of them, or nothing (the evaluation's default).
DataPath = str | Path | Sequence[str | Path] | None
#: the one signature: ``(path, config, mode, **options) -> Report``.
Evaluate = Callable[..., Report]


def _foreground(path: DataPath, config: Config, mode: Mode, **options: Any) -> Report:
    from looming.eval.bgs import evaluate_foreground

    return evaluate_foreground(_one(path, "foreground"), mode.apply(config), **options)


def _tracking(path: DataPath, config: Config, mode: Mode, **options: Any) -> Report:
    from looming.eval.tracking import evaluate_tracking

    return evaluate_tracking(_one(path, "tracking"), mode.apply(config), **options)


def _collision(path: DataPath, config: Config, mode: Mode, **options: Any) -> Report:
    from looming.eval.collision import evaluate_collision

    if path is None:
        raise ConfigError("the collision evaluation needs a folder of labelled sequences")
    paths = [path] if isinstance(path, (str, Path)) else list(path)
    return evaluate_collision(paths, config, mode, **options)


def _speed(path: DataPath, config: Config, mode: Mode, **options: Any) -> Report:
    from looming.eval.speed import evaluate_speed

    video = None if path is None else _one(path, "speed")
    return evaluate_speed(config, mode, video=video, **options)


def _one(path: DataPath, name: str) -> str | Path:
    if path is None:
        raise ConfigError(f"the {name} evaluation needs a folder")
    if isinstance(path, (str, Path)):
        return path
    if len(path) != 1:
        raise ConfigError(f"the {name} evaluation takes one folder, got {len(path)}")
    return path[0]


def _options_of_module(module: str, function: str, skip: tuple[str, ...]) -> Callable[[], list[str]]:
    def options() -> list[str]:
        import importlib

        fn = getattr(importlib.import_module(module), function)
        return [p for p in inspect.signature(fn).parameters if p not in skip]

    return options


@dataclass(frozen=True)
class Evaluation:
    """One entry of the registry.

    Attributes:
        name: the evaluation's name (``looming eval NAME``; the report's file stem).
        help: one line: what it scores, on which data.
        run: the evaluation, ``(path, config, mode, **options) -> Report``.
        options: the names of the options it takes.
    """

    name: str
    help: str
    run: Evaluate
    options: Callable[[], list[str]]


#: the evaluations by name.
EVALUATIONS: dict[str, Evaluation] = {e.name: e for e in (
    Evaluation("foreground", "per-pixel scores of MOG (+/- contour filter) and MOG2 on a CDnet "
               "2014 video folder (thesis Table 5.1)", _foreground,
               _options_of_module("looming.eval.bgs", "evaluate_foreground", ("path", "config"))),
    Evaluation("tracking", "features tracked against Middlebury ground-truth flow (thesis "
               "Tables 4.1, 5.2, 5.3)", _tracking,
               _options_of_module("looming.eval.tracking", "evaluate_tracking",
                                  ("path", "config"))),
    Evaluation("collision", "threat score and decision against DroNet collision labels",
               _collision, _options_of_module("looming.eval.collision", "evaluate_collision",
                                              ("path", "config", "mode"))),
    Evaluation("speed", "frame rate against tracked features (thesis Fig. 5.8)", _speed,
               _options_of_module("looming.eval.speed", "evaluate_speed",
                                  ("config", "mode", "video"))),
)}


def evaluation(name: str) -> Evaluation:
    """The evaluation called ``name``; a bad name raises :class:`ConfigError` listing the valid
    ones."""
    try:
        return EVALUATIONS[name]
    except KeyError:
        raise ConfigError(f"unknown evaluation '{name}': choose one of "
                          f"{', '.join(EVALUATIONS)}") from None


def options_of(name: str) -> list[str]:
    """The options the evaluation ``name`` takes (besides path, config and mode)."""
    return evaluation(name).options()


def evaluate(name: str, path: DataPath = None, config: Config | None = None,
             mode: Mode | str = Mode.PROPOSED, **options: Any) -> Report:
    """Run the evaluation ``name`` (see the module doc); an option it does not take raises
    :class:`ConfigError` naming the ones it does."""
    e = evaluation(name)
    unknown = sorted(set(options) - set(e.options()))
    if unknown:
        raise ConfigError(f"the {name} evaluation has no option {', '.join(unknown)}: it takes "
                          f"{', '.join(e.options())}")
    return e.run(path, (config or Config()).validate(), Mode.parse(mode), **options)
