"""The ROS vehicle adapters: a drone behind a ROS 2 driver (:mod:`.ros2`) or behind ROS 1's
ardrone_autonomy (:mod:`.ros1`), each with its configuration table (``[ros2]``, ``[ros1]``).

:mod:`.base` holds what both share (the image source, the link, the vehicle) and imports no
ROS; the middleware is in :mod:`.ros2_link` (rclpy) and :mod:`.ros1_link` (rospy), imported when a
vehicle is made. ROS 2 and ROS 1 cannot share one Python environment (their message packages have the same
names): see ``docs/ros.md``. The nodes (``looming ros2``, ``looming ros1``) fly these vehicles with
the flight loop: :mod:`looming.ros.node`.
"""
