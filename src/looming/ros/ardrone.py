"""Body velocities (m/s, rad/s) -> ardrone_autonomy ``cmd_vel`` fractions.

ardrone_autonomy reads ``geometry_msgs/Twist`` on ``cmd_vel`` as fractions in [-1, 1], not SI
units: ``linear.x`` / ``linear.y`` are the pitch / roll tilt as a fraction of the driver's
``euler_angle_max`` (+x forward, +y left, as FLU), ``linear.z`` is the vertical speed as a fraction
of ``control_vz_max`` and ``angular.z`` the yaw rate as a fraction of ``control_yaw`` (+ left).
All zeros makes the AR.Drone hover in place.

A tilt is not a speed: the speed a tilt holds depends on drag. The mapping here is linear, with
``ros1.full_tilt_mps`` the speed taken to correspond to a full tilt (fraction 1). Its default of
2.0 m/s is a chosen, conservative figure for an AR.Drone 2.0 indoors, so the thesis's 1 m/s cruise
is half tilt; measure your drone and set it (``--set ros1.full_tilt_mps=...``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from looming.config import Ros1Config
from looming.types import Velocity


@dataclass(frozen=True)
class ArdroneScale:
    """What a fraction of 1 means for each ``cmd_vel`` component (all > 0); defaults in
    :class:`looming.config.Ros1Config`."""

    full_tilt_mps: float
    full_vz_mps: float
    full_yaw_radps: float

    @classmethod
    def from_config(cls, cfg: Ros1Config) -> ArdroneScale:
        return cls(cfg.full_tilt_mps, cfg.full_vz_mps, cfg.full_yaw_radps)

    def __post_init__(self) -> None:
        for name in ("full_tilt_mps", "full_vz_mps", "full_yaw_radps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ArdroneScale.{name} must be a positive number, got {value!r}")

    def fractions(self, velocity: Velocity) -> tuple[float, float, float, float]:
        """``(linear.x, linear.y, linear.z, angular.z)`` in [-1, 1] for a body velocity.

        The horizontal pair is scaled together (direction kept) when it exceeds a full tilt."""
        fx = velocity.vx_mps / self.full_tilt_mps
        fy = velocity.vy_mps / self.full_tilt_mps
        norm = math.hypot(fx, fy)
        if norm > 1.0:
            fx, fy = fx / norm, fy / norm
        fz = _clamp(velocity.vz_mps / self.full_vz_mps)
        fyaw = _clamp(velocity.yaw_rate_radps / self.full_yaw_radps)
        return _clamp(fx), _clamp(fy), fz, fyaw


def _clamp(value: float) -> float:
    return max(-1.0, min(1.0, value))
