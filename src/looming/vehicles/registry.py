"""Vehicles by name (``looming fly --vehicle NAME``).

Each entry names the adapter's module and class and the config section it takes, so that a
vehicle's optional package is imported only when that vehicle is chosen.
"""

from __future__ import annotations

import difflib
import importlib

from looming.config import Config
from looming.errors import LoomingError
from looming.vehicles.base import Vehicle

#: name -> (module, class, config section, one-line description)
VEHICLES: dict[str, tuple[str, str, str, str]] = {
    "tello": ("looming.vehicles.tello", "TelloVehicle", "tello",
              "DJI Tello / Tello EDU (Tello SDK over UDP); ADDRESS = HOST[:PORT]"),
    "mavlink": ("looming.vehicles.mavlink", "MavlinkVehicle", "mavlink",
                "PX4 or ArduPilot over MAVLink 2; ADDRESS = a pymavlink connection string"),
    "ardrone": ("looming.vehicles.ardrone", "ArdroneVehicle", "ardrone",
                "Parrot AR.Drone 2.0 (AT commands, navdata, PaVE video); ADDRESS = HOST"),
    "ros2": ("looming.vehicles.ros2", "Ros2Vehicle", "ros2",
             "a ROS 2 driver (Twist on cmd_vel, Empty takeoff/land, its camera topic; needs "
             ".venv-ros2); ADDRESS = the drone's namespace, / for none"),
    "ros1": ("looming.vehicles.ros1", "Ros1Vehicle", "ros1",
             "AR.Drone 2.0 through ardrone_autonomy on ROS 1 (needs .venv-ros1); ADDRESS = the "
             "ROS master URI"),
}


class UnknownVehicleError(LoomingError, ValueError):
    """A vehicle name that is not in the registry."""


def names() -> list[str]:
    return sorted(VEHICLES)


def make_vehicle(name: str, address: str, config: Config | None = None) -> Vehicle:
    """The adapter registered as ``name``, for ``address``, configured from ``config``.

    Raises:
        UnknownVehicleError: ``name`` is not registered (the message lists the valid names).
        looming.errors.MissingDependencyError: the adapter's optional package is missing.
    """
    if name not in VEHICLES:
        close = difflib.get_close_matches(name, names(), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise UnknownVehicleError(
            f"unknown vehicle '{name}'{hint}: choose one of {', '.join(names())}")
    module_name, class_name, section, _ = VEHICLES[name]
    cls = getattr(importlib.import_module(module_name), class_name)
    cfg = config or Config()
    extra = {name: getattr(cfg, name) for name in getattr(cls, "EXTRA_SECTIONS", ())}
    return cls(address, getattr(cfg, section), **extra)  # type: ignore[no-any-return]
