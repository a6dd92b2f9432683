"""Vehicles by name (``looming fly --vehicle NAME``).

Each entry names the adapter's module and class and the config table it takes. The adapter
defines that table's dataclass beside itself (its class's ``CONFIG``); :func:`config_sections`
hands them to :mod:`looming.config`, which lists them after its own. An adapter module imports its
optional package (pymavlink, rclpy, rospy, PyAV...) only when a vehicle is made, so that loading
the configuration does not.

A new adapter: one module with its vehicle class and its config dataclass, and one line here.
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
    "ros2": ("looming.vehicles.ros.ros2", "Ros2Vehicle", "ros2",
             "a ROS 2 driver (Twist on cmd_vel, Empty takeoff/land, its camera topic; needs "
             ".venv-ros2); ADDRESS = the drone's namespace, / for none"),
    "ros1": ("looming.vehicles.ros.ros1", "Ros1Vehicle", "ros1",
             "AR.Drone 2.0 through ardrone_autonomy on ROS 1 (needs .venv-ros1); ADDRESS = the "
             "ROS master URI"),
}


def config_sections() -> list[tuple[str, type]]:
    """``(table, dataclass)`` of every adapter's configuration, in the order above (imports the
    adapter modules, not their optional packages)."""
    sections: dict[str, type] = {}
    for module_name, class_name, section, _ in VEHICLES.values():
        cls = getattr(importlib.import_module(module_name), class_name)
        if cls.CONFIG is not None:
            sections.setdefault(section, cls.CONFIG)
    return list(sections.items())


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
