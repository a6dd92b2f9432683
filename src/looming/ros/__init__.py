"""ROS 1 and ROS 2 nodes (ROS image conversion is :mod:`looming.sources.ros_image`).

Nothing here imports ``rclpy`` or ``rospy`` at import time: :mod:`looming.sources.ros_image` (the bag
source uses it too), :mod:`looming.ros.base` (the image source, link and vehicle that ROS 1 and
ROS 2 share) and :mod:`looming.ros.node` (a node: that vehicle flown by the one flight loop) are
middleware-free, and :mod:`looming.ros.ros2_node` / :mod:`looming.ros.ros1_node` import their
middleware when a node is made. ROS 2 and ROS 1 cannot share one Python environment (their message packages have the same
names): see ``docs/ros.md``.
"""
