"""Options and the run loop shared by ``looming ros2`` and ``looming ros1``."""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import threading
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
    """The recorders asked for on the command line, fed by the node's core: each processed frame
    with what the fail-safe lets through at that moment (``None`` when nothing is asked)."""
    try:
        recording = start_recording(args, lossless=False, config=cfg, node=name,
                                    image_topic=getattr(cfg, name).image_topic)
    except BaseException:
        node.close()
        raise
    if recording is None:
        return None
    from looming.record import FrameRecord
    from looming.types import Command, Velocity

    d = cfg.decision

    def observer(frame: Any, result: Any) -> None:
        safe = node.core.tick()
        velocity = (Velocity() if safe.control.command is Command.LAND else
                    safe.control.velocity.clamped(d.max_speed_mps, d.max_vz_mps,
                                                  d.max_yaw_rate_radps))
        sent = {"command": safe.control.command.value,
                "velocity": [round(v, 4) for v in velocity.as_list()],
                "health": safe.health.value, "reason": safe.reason}
        recording.submit(FrameRecord(frame.image.copy(), result, sent=sent,
                                     centre_width=d.centre_width))

    node.core.observers.append(observer)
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
    """Start ``node``, land on SIGINT / SIGTERM or on a fail-safe landing, and return the exit
    code (0 after a requested landing, 1 after a fail-safe one)."""
    stop = threading.Event()
    requested: list[str] = []

    def on_signal(signum: int, _frame: object) -> None:
        reason = signal.Signals(signum).name
        requested.append(reason)
        node.land(reason)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        node.start()
        print(f"looming {name}: running (Ctrl-C lands)", file=sys.stderr)
        node.wait_landed(stop)
    finally:
        node.close()
        for s, handler in old.items():
            signal.signal(s, handler)
        finish_recording(recording, None)
    core = node.core
    last = node.loop.last
    reason = last.reason if last is not None else ""
    print(f"looming {name}: landed ({reason}); {core.processed} frames processed, "
          f"{core.dropped} dropped, {core.errors} pipeline errors", file=sys.stderr)
    return 0 if requested else 1
