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

from looming.config import Config, Mode
from looming.errors import LoomingError
from looming.perception.pipeline import Pipeline
from looming.types import Command, ControlOutput, FrameResult, Obstacle, Threat, Velocity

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
