"""The vehicle interface: anything that takes a body-velocity command.

Every vehicle (simulator, Tello, MAVLink, ROS 2, ROS 1, AR.Drone) implements :class:`Vehicle`.
Velocities are body-frame FLU (x forward, y left, z up, yaw rate positive to the left), m/s and
rad/s, as :class:`looming.types.Velocity`; each adapter converts to its own frame and units and
clamps at the point where the command leaves the library. Transports (sockets, connections) are
injected or opened in :meth:`Vehicle.connect`, never in the constructor.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import ClassVar

from looming.sources.base import Source
from looming.types import Attitude, Obstacle, Velocity


@dataclass(frozen=True)
class VehicleState:
    """What a vehicle reports about itself.

    Attributes:
        link_ok: the link is alive (a heartbeat / telemetry / reply within the adapter's timeout).
        flying: airborne as far as the vehicle says.
        armed: motors armed (where the vehicle reports it).
        battery_pct: battery in percent, ``None`` if unknown.
        last_heard_s: monotonic time of the last message from the vehicle, ``None`` if never.
        mode: the vehicle's flight mode name, if it has one.
    """

    link_ok: bool
    flying: bool = False
    armed: bool = False
    battery_pct: float | None = None
    last_heard_s: float | None = None
    mode: str = ""


class Vehicle(abc.ABC):
    """A drone (real or simulated) that takes commands."""

    #: registry name (``looming fly --vehicle NAME``).
    name: str = "vehicle"
    #: the vehicle streams its own camera (:meth:`video_source`).
    has_camera: bool = False
    #: the dataclass of its configuration table (:mod:`looming.vehicles.registry`); ``None``: none.
    CONFIG: ClassVar[type | None] = None

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link; raise :class:`looming.errors.LoomingError` with one clear sentence if
        the vehicle cannot be reached."""

    @abc.abstractmethod
    def takeoff(self) -> None:
        """Take off and hold position."""

    @abc.abstractmethod
    def land(self) -> None:
        """Land where it is."""

    @abc.abstractmethod
    def emergency_stop(self) -> None:
        """Cut the motors (or the vehicle's closest equivalent) at once."""

    @abc.abstractmethod
    def send_velocity(self, velocity: Velocity) -> None:
        """Command a body-frame velocity (held by the adapter until the next command)."""

    def hover(self) -> None:
        """Hold position: a zero velocity."""
        self.send_velocity(Velocity())

    @abc.abstractmethod
    def state(self) -> VehicleState:
        """The vehicle's last known state and link health."""

    def attitude_at(self, t_s: float) -> Attitude | None:
        """The attitude the vehicle estimated at ``t_s`` (the loop's clock), or ``None`` when it
        reports none or none that recent; the pipeline then takes the camera's rotation from
        the image alone. Default: ``None``."""
        return None

    def video_source(self) -> Source | None:
        """The vehicle's own camera as a live :class:`~looming.sources.base.Source` (BGR
        frames), or ``None`` when it has none (MAVLink: give ``--source``). Call after
        :meth:`connect`."""
        return None

    def report_obstacles(  # noqa: B027 - optional hook
        self, obstacles: tuple[Obstacle, ...], width_px: int, speed_mps: float
    ) -> None:
        """Hand the frame's obstacles to the vehicle's own avoidance (MAVLink
        OBSTACLE_DISTANCE); ``speed_mps`` is the forward speed used to turn times to contact
        into distances. Vehicles without such a consumer ignore it."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the link (idempotent)."""

    def __enter__(self) -> Vehicle:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
