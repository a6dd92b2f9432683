"""Options and the run loop shared by ``looming ros2`` and ``looming ros1``."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any

from looming._cli.common import add_config_options


def add_node_options(p: argparse.ArgumentParser, image: str, cmd: str, takeoff: str, land: str,
                     ) -> None:
    p.add_argument("--image-topic", default=image, help=f"camera topic (default {image})")
    p.add_argument("--compressed", action="store_true",
                   help="the image topic carries sensor_msgs/CompressedImage")
    p.add_argument("--cmd-topic", default=cmd, help=f"geometry_msgs/Twist output (default {cmd})")
    p.add_argument("--takeoff-topic", default=takeoff,
                   help=f"std_msgs/Empty takeoff topic (default {takeoff}; '' disables it)")
    p.add_argument("--land-topic", default=land,
                   help=f"std_msgs/Empty land topic (default {land}; '' disables it)")
    p.add_argument("--obstacles-topic", default="looming/obstacles",
                   help="std_msgs/String JSON of each frame's result (default looming/obstacles; "
                        "'' disables it)")
    p.add_argument("--takeoff", action="store_true",
                   help="publish a takeoff when the first frame arrives")
    p.add_argument("--node-name", default="looming", help="ROS node name (default looming)")
    add_config_options(p)


def run_node(node: Any, name: str) -> int:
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
    core = node.core
    last = node.loop.last
    reason = last.reason if last is not None else ""
    print(f"looming {name}: landed ({reason}); {core.processed} frames processed, "
          f"{core.dropped} dropped, {core.errors} pipeline errors", file=sys.stderr)
    return 0 if requested else 1
