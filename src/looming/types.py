"""Result and command types shared by the pipeline, the controller, the simulator and the vehicles.

Conventions used everywhere in looming:

* Images are ``numpy.ndarray`` of ``uint8``, shape ``(H, W)`` (grey) or ``(H, W, 3)`` in **BGR**
  order (OpenCV's). Adapters that receive RGB (djitellopy, ROS ``rgb8``) convert at the boundary.
* Pixel coordinates are ``(x, y)`` with the origin at the top-left corner, ``float32``.
* The body frame is FLU: x forward, y left, z up; yaw rate is positive counter-clockwise (to the
  left) seen from above. Velocities are in m/s, yaw rate in rad/s.
* Times are float seconds.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class Command(str, enum.Enum):
    """The decision the controller takes for one frame (the thesis's flight commands, 5.3)."""

    FORWARD = "forward"
    LEFT = "left"
    RIGHT = "right"
    STOP = "stop"
    HOVER = "hover"  # fail-safe: stale or broken perception, or a lost link
    LAND = "land"


def focal_px(width_px: float, hfov_deg: float) -> float:
    """The focal length, px, of a pinhole camera whose frame ``width_px`` wide spans
    ``hfov_deg`` across."""
    return width_px / 2.0 / math.tan(math.radians(hfov_deg) / 2.0)


@dataclass(frozen=True)
class Attitude:
    """The vehicle's attitude when a frame was taken, as its flight controller estimates it
    (the camera fixed to the body): FLU, radians.

    Attributes:
        yaw_rad: heading, positive to the left (counter-clockwise from above).
        pitch_rad: nose up positive.
        roll_rad: left side up positive.
    """

    yaw_rad: float
    pitch_rad: float = 0.0
    roll_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("yaw_rad", "pitch_rad", "roll_rad"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"Attitude.{name} must be finite, got {value!r}")

    def image_shift(self, later: Attitude, focal_px: float) -> tuple[float, float]:
        """The image shift, px, of the camera's rotation from this attitude to ``later`` (the
        camera fixed to the body): a turn to the left moves the scene right by
        ``f tan(dyaw)``, the nose coming up moves it down by ``f tan(dpitch)`` (at the image
        centre; a roll is left in)."""
        dyaw = math.remainder(later.yaw_rad - self.yaw_rad, 2.0 * math.pi)
        return (focal_px * math.tan(dyaw),
                focal_px * math.tan(later.pitch_rad - self.pitch_rad))

    def body_to_world(self) -> np.ndarray:
        """The ``(3, 3)`` rotation taking body (FLU) vectors to the level, heading-zero frame:
        yaw about z, then pitch (nose up: about -y), then roll about x."""
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        cp, sp = math.cos(-self.pitch_rad), math.sin(-self.pitch_rad)
        cr, sr = math.cos(self.roll_rad), math.sin(self.roll_rad)
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        return rz @ ry @ rx

    def image_rotation(self, later: Attitude, focal_px: float,
                       centre_px: tuple[float, float]) -> np.ndarray:
        """The ``(3, 3)`` homography taking a pixel seen at this attitude to where the same
        direction images at ``later`` (the camera fixed to the body, looking along its x; a
        pinhole of focal ``focal_px`` with its principal point at ``centre_px``): the image
        motion of the rotation alone, which carries no depth. Unlike :meth:`image_shift` it
        holds across a wide-angle frame, where a pitch also moves the corners sideways and
        stretches the rows apart."""
        k = np.array([[focal_px, 0.0, centre_px[0]], [0.0, focal_px, centre_px[1]],
                      [0.0, 0.0, 1.0]])
        cam = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # FLU -> RDF
        r = cam @ later.body_to_world().T @ self.body_to_world() @ cam.T
        return k @ r @ np.linalg.inv(k)


@dataclass(frozen=True)
class Velocity:
    """A body-frame (FLU) velocity set-point.

    Attributes:
        vx_mps: forward speed, m/s.
        vy_mps: speed to the left, m/s.
        vz_mps: speed up, m/s.
        yaw_rate_radps: yaw rate, rad/s, positive to the left (counter-clockwise from above).
    """

    vx_mps: float = 0.0
    vy_mps: float = 0.0
    vz_mps: float = 0.0
    yaw_rate_radps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("vx_mps", "vy_mps", "vz_mps", "yaw_rate_radps"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"Velocity.{name} must be finite, got {value!r}")

    def as_list(self) -> list[float]:
        """``[vx, vy, vz, yaw_rate]`` in m/s and rad/s (the order of ``frames.jsonl``)."""
        return [self.vx_mps, self.vy_mps, self.vz_mps, self.yaw_rate_radps]

    def clamped(self, max_xy_mps: float, max_z_mps: float, max_yaw_radps: float) -> Velocity:
        """This velocity with the horizontal speed, vertical speed and yaw rate limited."""
        vx, vy = self.vx_mps, self.vy_mps
        speed = math.hypot(vx, vy)
        if speed > max_xy_mps > 0.0:
            vx, vy = vx * max_xy_mps / speed, vy * max_xy_mps / speed
        elif max_xy_mps <= 0.0:
            vx = vy = 0.0
        vz = max(-max_z_mps, min(max_z_mps, self.vz_mps))
        yaw = max(-max_yaw_radps, min(max_yaw_radps, self.yaw_rate_radps))
        return Velocity(vx, vy, vz, yaw)

    @property
    def is_zero(self) -> bool:
        return not any(self.as_list())


HOVER = Velocity()


@dataclass(frozen=True)
class ControlOutput:
    """What the controller sends for one frame: a discrete command and its body velocity."""

    command: Command
    velocity: Velocity

    @staticmethod
    def hover() -> ControlOutput:
        return ControlOutput(Command.HOVER, HOVER)


@dataclass(frozen=True)
class Threat:
    """Threat per image sector, each in [0, 1] (0: nothing there, 1: collision imminent)."""

    left: float = 0.0
    centre: float = 0.0
    right: float = 0.0

    def __post_init__(self) -> None:
        for name in ("left", "centre", "right"):
            value = getattr(self, name)
            if not (0.0 <= value <= 1.0):
                raise ValueError(f"Threat.{name} must lie in [0, 1], got {value!r}")

    def as_dict(self) -> dict[str, float]:
        return {"left": self.left, "centre": self.centre, "right": self.right}

    @property
    def max(self) -> float:
        return max(self.left, self.centre, self.right)


@dataclass(frozen=True)
class Cluster:
    """A chain of neighbouring feature points (thesis Algorithm 2).

    Attributes:
        members: ``(N, 2) float32`` pixel positions of the points in the cluster.
        indices: ``(N,) int64`` indices of the members in the frame's point array.
    """

    members: np.ndarray
    indices: np.ndarray

    @property
    def mean(self) -> np.ndarray:
        """``(2,) float32`` mean position, px."""
        return self.members.mean(axis=0).astype(np.float32)

    def __len__(self) -> int:
        return int(self.members.shape[0])


@dataclass(frozen=True)
class Obstacle:
    """A candidate obstacle: a group of clustered points with its depth and proximity evidence.

    Attributes:
        bbox_px: ``(x, y, w, h)`` in px of the current frame.
        centre_px: ``(x, y)`` in px.
        n_points: tracked points inside.
        n_near: of them, the points in the near (fast) depth bin.
        near_fraction: fraction of its points in the near (fast) depth bin, in [0, 1].
        near: the depth stage classes it as near.
        scale: best template scale against the baseline frame (1.0 = no expansion); ``nan``
            when proximity is off or the template could not be matched.
        score: the matching score (TM_CCOEFF_NORMED) at that scale, in [-1, 1]; ``nan`` if none.
        approaching: proximity says it is approaching (scale >= s_theta with a good score).
        ttc_s: time to contact from the expansion, ``dt / (scale - 1)``, s; ``inf`` if none.
        threat: this obstacle's threat in [0, 1].
        on_course: its box contains the focus of expansion (the course stage; ``True`` when
            that stage is off): the vehicle is heading at it rather than passing it.
        kind: ``points`` (a group of tracked points) or ``ahead`` (the window the vehicle is
            heading at, measured as a whole by the course stage).
    """

    bbox_px: tuple[int, int, int, int]
    centre_px: tuple[float, float]
    n_points: int
    n_near: int = 0
    near_fraction: float = 0.0
    near: bool = False
    scale: float = float("nan")
    score: float = float("nan")
    approaching: bool = False
    ttc_s: float = math.inf
    threat: float = 0.0
    on_course: bool = True
    kind: str = "points"

    def to_json(self) -> dict[str, Any]:
        return {
            "bbox": list(self.bbox_px),
            "centre": [round(self.centre_px[0], 2), round(self.centre_px[1], 2)],
            "scale": _finite_or_none(self.scale, 4),
            "score": _finite_or_none(self.score, 4),
            "ttc_s": _finite_or_none(self.ttc_s, 3),
            "near": bool(self.near),
            "approaching": bool(self.approaching),
            "near_fraction": round(self.near_fraction, 3),
            "n_points": int(self.n_points),
            "threat": round(self.threat, 4),
            "on_course": bool(self.on_course),
            "kind": self.kind,
        }


def _finite_or_none(value: float, digits: int) -> float | None:
    return round(value, digits) if math.isfinite(value) else None


@dataclass(frozen=True)
class FrameResult:
    """Everything the pipeline found in one frame.

    Attributes:
        frame: frame index in the source (0-based).
        t_s: frame time, s.
        mask: ``(H, W) uint8`` foreground mask (255 = foreground), or ``None`` when the
            foreground stage is off.
        points: ``(N, 2) float32`` current positions of the tracked points, px.
        prev_points: ``(N, 2) float32`` their positions in the previous frame, px.
        near: ``(N,) bool`` points in the near (fast) depth bin.
        features: ``(M, 2) float32`` corners detected in this frame (tracked into the next).
        clusters: clusters kept by Algorithm 2 among ``features``.
        obstacles: candidate obstacles (see :class:`Obstacle`).
        threat: threat per sector.
        control: the controller's command and velocity.
        timings_ms: time per stage and ``total``, ms.
        reset: the stages reset their state on this frame (first frame or a size change).
    """

    frame: int
    t_s: float
    mask: np.ndarray | None
    points: np.ndarray
    prev_points: np.ndarray
    near: np.ndarray
    features: np.ndarray
    clusters: tuple[Cluster, ...]
    obstacles: tuple[Obstacle, ...]
    threat: Threat
    control: ControlOutput
    timings_ms: dict[str, float] = field(default_factory=dict)
    reset: bool = False

    def __post_init__(self) -> None:
        if self.points.shape != self.prev_points.shape:
            raise ValueError("points and prev_points must have the same shape")
        if self.points.ndim != 2 or self.points.shape[1] != 2:
            raise ValueError(f"points must be (N, 2), got {self.points.shape}")
        if self.near.shape != (self.points.shape[0],):
            raise ValueError("near must have one flag per tracked point")

    @property
    def command(self) -> Command:
        return self.control.command

    @property
    def velocity(self) -> Velocity:
        return self.control.velocity

    @property
    def n_tracked(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_features(self) -> int:
        return int(self.features.shape[0])

    def to_json(self) -> dict[str, Any]:
        """The ``frames.jsonl`` record of this frame."""
        return {
            "frame": self.frame,
            "t_s": round(self.t_s, 6),
            "command": self.control.command.value,
            "velocity": [round(v, 4) for v in self.control.velocity.as_list()],
            "threat": {k: round(v, 4) for k, v in self.threat.as_dict().items()},
            "obstacles": [o.to_json() for o in self.obstacles],
            "n_features": self.n_features,
            "n_tracked": self.n_tracked,
            "n_near": int(self.near.sum()),
            "n_clusters": len(self.clusters),
            "reset": self.reset,
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
        }
