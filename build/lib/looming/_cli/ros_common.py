"""Options and the run loop shared by ``looming ros2`` and ``looming ros1``."""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
from typing import Any

from looming._cli.common import add_config_options, config_from_args
from looming._cli.record_options import add_record_options, finish_recording, start_recording
from looming.config import Config, Mode

#: option -> key of the ros1 / ros2 config section it overrides.
TOPIC_OPTIONS = ("image_topic", "cmd_topic", "takeoff_topic", "land_topic", "obstacles_topic",
                 "node_name")


def add_node_options(p: argparse.ArgumentParser, section: str, extra: tuple[str, ...] = ()) -> None:
    """Options that override the ``section`` (``ros1`` / ``ros2``) of the configuration; their
    defaults are the config's (``looming config show``)."""
    defaults = getattr(Config(), section)
    for key in TOPIC_OPTIONS + extra:
        f = next(f for f in dataclasses.fields(defaults) if f.name == key)
        p.add_argument("--" + key.replace("_", "-"), default=None,
                       help=f"{f.metadata['doc']} (default {getattr(defaults, key)!r}; "
                            f"{section}.{key})")
    p.add_argument("--compressed", action="store_true", default=None,
                   help=f"the camera topic carries sensor_msgs/CompressedImage ({section}.compressed)")
    p.add_argument("--takeoff", action="store_true",
                   help="publish a takeoff when the first frame arrives")
    add_config_options(p)
    add_record_options(p)


def start_node_recording(node: Any, args: argparse.Namespace, cfg: Config, name: str) -> Any:
    """The recorders asked for on the command line, as an observer of the node's flight loop:
    each processed frame with what was sent after it and the ROS vehicle's state (``None`` when
    nothing is asked)."""
    recording = start_recording(args, lossless=False, config=cfg, node=name,
                                image_topic=getattr(cfg, name).image_topic)
    if recording is None:
        return None
    from looming.record.observer import RecordingObserver

    node.loop.observers.append(RecordingObserver(recording, vehicle=node.vehicle,
                                                 centre_width=cfg.decision.centre_width))
    return recording


def config_with_options(args: argparse.Namespace, section: str) -> tuple[Config, Mode]:
    """The configuration with the node options written into its ``section``."""
    cfg, mode = config_from_args(args)
    sec = getattr(cfg, section)
    for f in dataclasses.fields(sec):
        value = getattr(args, f.name, None)
        if value is not None:
            setattr(sec, f.name, value)
    return cfg.validate(), mode


def run_node(node: Any, name: str, recording: Any = None) -> int:
    """Run ``node`` (a :class:`looming.ros.node.RosNode`: the flight loop on a ROS vehicle),
    land on SIGINT / SIGTERM or on a fail-safe landing, and return the exit code (0 after a
    requested landing, 1 after a fail-safe one). ``recording``: the recorders to close after."""
    requested: list[str] = []

    def on_signal(signum: int, _frame: object) -> None:
        reason = signal.Signals(signum).name
        requested.append(reason)
        node.land(reason)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        print(f"looming {name}: running (Ctrl-C lands)", file=sys.stderr)
        summary = node.run()
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        finish_recording(recording, None)
    f = summary["flight"]
    print(f"looming {name}: landed ({f['land_reason']}); {f['processed']} frames processed, "
          f"{f['dropped_frames']} dropped, {f['perception_errors']} pipeline errors",
          file=sys.stderr)
    return 0 if requested else 1
