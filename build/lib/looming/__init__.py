"""looming: obstacle avoidance for drones with one forward camera.

The pipeline of J. M. Sagar, "Obstacle Avoidance using Monocular Vision on Micro Aerial Vehicles"
(MSc thesis, University of Amsterdam): MOG foreground with contour filtering, Shi-Tomasi corners,
neighbour-chain clustering, pyramidal Lucas-Kanade, depth by flow magnitude, proximity by
multi-scale template matching, and a controller that steers around what is close.

    >>> from looming import Pipeline
    >>> pipe = Pipeline(mode="proposed")
    >>> result = pipe.process(frame_bgr, t_s)      # doctest: +SKIP
    >>> result.command, result.threat, result.obstacles  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from looming.config import Config, Mode
    from looming.errors import LoomingError
    from looming.perception.pipeline import Pipeline
    from looming.types import Command, ControlOutput, FrameResult, Obstacle, Threat, Velocity

#: name -> module; imported on first use, so ``import looming`` (and the command line, which can
#: then take Ctrl-C from its first line) does not load OpenCV.
_LAZY = {"Config": "looming.config", "Mode": "looming.config", "LoomingError": "looming.errors",
         "Pipeline": "looming.perception.pipeline", "Command": "looming.types",
         "ControlOutput": "looming.types", "FrameResult": "looming.types",
         "Obstacle": "looming.types", "Threat": "looming.types", "Velocity": "looming.types"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'looming' has no attribute {name!r}")


__all__ = [
    "Command",
    "Config",
    "ControlOutput",
    "FrameResult",
    "LoomingError",
    "Mode",
    "Obstacle",
    "Pipeline",
    "Threat",
    "Velocity",
]
__version__ = "0.1.0"


def _vehicle_sections() -> list[tuple[str, type]]:
    from looming.vehicles.registry import config_sections

    return config_sections()


def _register_sections() -> None:
    """The vehicle adapters' configuration tables, loaded when a configuration is first made.
    Registered here, the package that holds every layer, because ``looming.config`` (the bottom
    layer) must not import the adapters above it."""
    from looming.config import add_sections

    add_sections(_vehicle_sections)


_register_sections()
