"""``looming ros2``: the avoidance node for ROS 2 (needs rclpy: see docs/ros.md)."""

from __future__ import annotations

import argparse

from looming._cli.common import number
from looming._cli.ros_common import (
    add_node_options,
    config_with_options,
    run_node,
    start_node_recording,
)

ORDER = 40
HELP = "ROS 2 node: sensor_msgs/Image in, geometry_msgs/Twist (m/s, rad/s) on cmd_vel out"


def register(p: argparse.ArgumentParser) -> None:
    add_node_options(p, "ros2", extra=("emergency_topic",))
    p.add_argument("--domain-id", type=number(0, 232, integer=True), default=None,
                   help="ROS_DOMAIN_ID for this node (default: the environment's)")


def run(args: argparse.Namespace) -> int:
    from looming.ros.node import Ros2Node

    cfg, mode = config_with_options(args, "ros2")
    node = Ros2Node(cfg, mode, takeoff=args.takeoff, domain_id=args.domain_id)
    return run_node(node, "ros2", start_node_recording(node, args, cfg, "ros2"))
