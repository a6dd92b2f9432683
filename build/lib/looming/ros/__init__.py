"""The looming ROS nodes (``looming ros2``, ``looming ros1``): :mod:`looming.ros.node`, a ROS
vehicle flown by the one flight loop, each frame's record published on the obstacles topic.

The ROS vehicles themselves (image source, link, vehicle; ROS 2 and ROS 1) are adapters like the
others, under :mod:`looming.vehicles.ros`; ROS image conversion is :mod:`looming.sources.ros_image`
(the bag source uses it too). Nothing here imports ``rclpy`` or ``rospy`` at import time: a link
imports its middleware when it opens.
"""
