"""``looming ros1``: the avoidance node for ROS 1 and ardrone_autonomy (see docs/ros.md)."""

from __future__ import annotations

import argparse

from looming._cli.common import config_from_args
from looming._cli.ros_common import add_node_options, run_node
from looming.ros.ardrone import FULL_TILT_SPEED_MPS, FULL_VZ_MPS, FULL_YAW_RADPS

ORDER = 41
HELP = ("ROS 1 node for ardrone_autonomy: /ardrone/front/image_raw in, /cmd_vel (tilt fractions) "
        "out")


def register(p: argparse.ArgumentParser) -> None:
    add_node_options(p, image="/ardrone/front/image_raw", cmd="/cmd_vel",
                     takeoff="/ardrone/takeoff", land="/ardrone/land")
    p.add_argument("--reset-topic", default="/ardrone/reset",
                   help="std_msgs/Empty emergency-reset topic (default /ardrone/reset)")
    p.add_argument("--reset-first", action="store_true",
                   help="publish a reset (clears an emergency state) before the takeoff")
    p.add_argument("--full-tilt-speed", type=float, default=FULL_TILT_SPEED_MPS, metavar="M/S",
                   help="speed taken as a full tilt, cmd_vel linear x/y = 1 "
                        f"(default {FULL_TILT_SPEED_MPS} m/s)")
    p.add_argument("--full-vz", type=float, default=FULL_VZ_MPS, metavar="M/S",
                   help=f"vertical speed at linear.z = 1 (default {FULL_VZ_MPS} m/s, "
                        "ardrone control_vz_max)")
    p.add_argument("--full-yaw-rate", type=float, default=FULL_YAW_RADPS, metavar="RAD/S",
                   help=f"yaw rate at angular.z = 1 (default {FULL_YAW_RADPS:.3f} rad/s, "
                        "ardrone control_yaw)")


def run(args: argparse.Namespace) -> int:
    from looming.errors import LoomingError
    from looming.ros.ardrone import ArdroneScale
    from looming.ros.ros1_node import Ros1Node

    cfg, mode = config_from_args(args)
    try:
        scale = ArdroneScale(args.full_tilt_speed, args.full_vz, args.full_yaw_rate)
    except ValueError as exc:
        raise LoomingError(str(exc)) from None
    node = Ros1Node(cfg, mode, image_topic=args.image_topic, takeoff=args.takeoff,
                    reset_first=args.reset_first, node_name=args.node_name,
                    cmd_topic=args.cmd_topic, takeoff_topic=args.takeoff_topic,
                    land_topic=args.land_topic, reset_topic=args.reset_topic,
                    obstacles_topic=args.obstacles_topic, compressed=args.compressed, scale=scale)
    return run_node(node, "ros1")
