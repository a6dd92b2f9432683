"""``looming ros2``: the avoidance node for ROS 2 (needs rclpy: see docs/ros.md)."""

from __future__ import annotations

import argparse

from looming._cli.common import config_from_args
from looming._cli.ros_common import add_node_options, run_node

ORDER = 40
HELP = "ROS 2 node: sensor_msgs/Image in, geometry_msgs/Twist (m/s, rad/s) on cmd_vel out"


def register(p: argparse.ArgumentParser) -> None:
    add_node_options(p, image="/camera/image_raw", cmd="cmd_vel", takeoff="takeoff", land="land")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID for this node (default: the environment's)")


def run(args: argparse.Namespace) -> int:
    from looming.ros.ros2_node import Ros2Node

    cfg, mode = config_from_args(args)
    node = Ros2Node(cfg, mode, image_topic=args.image_topic, takeoff=args.takeoff,
                    node_name=args.node_name, cmd_topic=args.cmd_topic,
                    takeoff_topic=args.takeoff_topic, land_topic=args.land_topic,
                    obstacles_topic=args.obstacles_topic, compressed=args.compressed,
                    domain_id=args.domain_id)
    return run_node(node, "ros2")
