"""``looming ros1``: the avoidance node for ROS 1 and ardrone_autonomy (see docs/ros.md)."""

from __future__ import annotations

import argparse

from looming._cli.ros_common import (
    add_node_options,
    config_with_options,
    run_node,
    start_node_recording,
)

ORDER = 41
HELP = ("ROS 1 node for ardrone_autonomy: /ardrone/front/image_raw in, /cmd_vel (tilt fractions) "
        "out")


def register(p: argparse.ArgumentParser) -> None:
    add_node_options(p, "ros1", extra=("reset_topic",))
    p.add_argument("--reset-first", action="store_true",
                   help="publish a reset (clears an emergency state) before the takeoff")


def run(args: argparse.Namespace) -> int:
    from looming.ros.node import Ros1Node

    cfg, mode = config_with_options(args, "ros1")
    node = Ros1Node(cfg, mode, takeoff=args.takeoff, reset_first=args.reset_first)
    return run_node(node, "ros1", start_node_recording(node, args, cfg, "ros1"))
