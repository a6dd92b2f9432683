"""Configuration tables that live beside their adapters: registered with looming.config, they are
read, written, overridden, checked and listed exactly like the stages' own."""

from __future__ import annotations

import copy
import importlib
import pickle
import subprocess
import sys
from dataclasses import dataclass

import pytest

from looming import config
from looming.bounds import param
from looming.config import (
    Config,
    add_sections,
    apply_overrides,
    describe,
    from_dict,
    keys,
    load_toml,
    registered_sections,
    to_toml,
)
from looming.errors import ConfigError

STAGES = ["image", "foreground", "features", "clustering", "tracking", "depth", "proximity", "decision",
          "course", "space", "risk", "safety"]
ADAPTERS = ["tello", "mavlink", "ardrone", "ros2", "ros1"]


def _tables() -> list[str]:
    seen: dict[str, None] = {}
    for key, *_ in describe():
        seen.setdefault(key.split(".")[0], None)
    return list(seen)


def test_the_adapters_tables_follow_the_stages_in_the_registry_order():
    assert _tables() == STAGES + ADAPTERS
    assert list(registered_sections()) == ADAPTERS
    from looming.vehicles.registry import VEHICLES

    cfg = Config()
    for name, (module, class_name, section, _) in VEHICLES.items():
        vehicle = getattr(importlib.import_module(module), class_name)
        assert type(getattr(cfg, section)) is vehicle.CONFIG, name


def test_an_adapter_table_takes_files_overrides_and_bounds_like_a_stage(tmp_path):
    cfg = apply_overrides(Config(), ["tello.state_port=9000", "ros2.cmd_topic=drone/cmd"])
    assert cfg.tello.state_port == 9000 and cfg.ros2.cmd_topic == "drone/cmd"
    assert Config().tello.state_port == 8890  # defaults untouched
    path = tmp_path / "drone.toml"
    path.write_text(to_toml(cfg))
    assert load_toml(path) == cfg and load_toml(path) != Config()
    with pytest.raises(ConfigError, match=r"^tello.rc_rate_hz must be a number in \[1, 50\] Hz, "
                                          r"got 500.0$"):
        apply_overrides(Config(), ["tello.rc_rate_hz=500"])
    with pytest.raises(ConfigError, match="unknown configuration key 'tello.state_prot'; did you "
                                          "mean 'tello.state_port'"):
        apply_overrides(Config(), ["tello.state_prot=1"])
    with pytest.raises(ConfigError, match="unknown configuration table 'telo'; did you mean "
                                          "'tello'"):
        from_dict({"telo": {"state_port": 1}})
    path.write_text("[mavlink]\nautopilot = 'betaflight'\n")
    with pytest.raises(ConfigError, match="drone.toml: mavlink.autopilot must be one of auto, "
                                          "px4, ardupilot, got 'betaflight'"):
        load_toml(path)


def test_a_configuration_with_adapter_tables_copies_and_pickles_whole():
    """Sweeps and experiments hand configurations to other processes."""
    cfg = apply_overrides(Config(), ["ardrone.full_tilt_mps=2.5", "decision.hold_s=1.0"])
    for other in (cfg.copy(), copy.deepcopy(cfg), pickle.loads(pickle.dumps(cfg))):
        assert other == cfg and other.ardrone.full_tilt_mps == 2.5
        assert other.ardrone is not cfg.ardrone
    assert "ardrone=ArdroneConfig(" in repr(cfg)
    with pytest.raises(AttributeError, match="no table 'telo'; did you mean 'tello'"):
        _ = cfg.telo


@dataclass
class WinchConfig:
    """A made-up adapter's table, registered from outside looming.config."""

    cable_m: float = param(5.0, "cable paid out before the drone lets go", unit="m", lo=0.0,
                           hi=50.0)
    port: str = param("/dev/ttyUSB0", "serial port of the winch")


@pytest.fixture
def winch(monkeypatch):
    monkeypatch.setattr(config, "_providers", list(config._providers))
    monkeypatch.setattr(config, "_registered", None)  # restored afterwards: the usual tables
    add_sections(lambda: [("winch", WinchConfig)])


def test_a_new_table_needs_no_change_to_the_config_module(winch):
    assert _tables() == STAGES + ADAPTERS + ["winch"]
    assert "winch.cable_m" in keys() and Config().winch == WinchConfig()
    cfg = apply_overrides(Config(), ["winch.cable_m=7.5"])
    assert cfg.winch.cable_m == 7.5 and "[winch]\ncable_m = 7.5" in to_toml(cfg)
    assert "# A made-up adapter's table" in to_toml(cfg)
    with pytest.raises(ConfigError, match=r"winch.cable_m must be a number in \[0, 50\] m"):
        apply_overrides(Config(), ["winch.cable_m=80"])


def test_two_tables_of_one_name_are_a_schema_error(winch):
    add_sections(lambda: [("tello", WinchConfig)])
    with pytest.raises(TypeError, match="two configuration tables are named 'tello'"):
        Config()


def test_loading_the_configuration_imports_no_optional_vehicle_package():
    """The adapters' modules hold their tables, so loading the configuration imports them: they
    import pymavlink, rclpy, rospy, PyAV or OpenCV only when a vehicle is made."""
    code = ("import sys; from looming.config import Config, to_toml; to_toml(Config()); "
            "print(sorted({'cv2', 'av', 'pymavlink', 'rclpy', 'rospy', 'djitellopy'} "
            "& set(sys.modules)), sorted(m for m in sys.modules if m.startswith('looming.vehicles."
            "ros.ros')))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert run.stdout.strip() == "[] ['looming.vehicles.ros.ros1', 'looming.vehicles.ros.ros2']"
