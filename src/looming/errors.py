"""Exceptions that carry one clear sentence for the user.

The CLI prints the message of a :class:`LoomingError` (no traceback) and exits non-zero; any other
exception is a bug and keeps its traceback.
"""

from __future__ import annotations


class LoomingError(Exception):
    """A user-facing error: a bad file, a bad option, a missing optional dependency."""


class ConfigError(LoomingError, ValueError):
    """A configuration value or key is invalid."""


class SourceError(LoomingError):
    """A frame source cannot be opened or read."""


class MissingDependencyError(LoomingError, ImportError):
    """An optional dependency (an extra) is not installed."""

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        super().__init__(
            f"{purpose} needs the Python package '{package}', which is not installed: "
            f"run  pip install 'looming[{extra}]'"
        )
        self.package = package
        self.extra = extra


def require(module: str, package: str, extra: str, purpose: str):  # type: ignore[no-untyped-def]
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(package, extra, purpose) from exc
