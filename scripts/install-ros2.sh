#!/usr/bin/env bash
# ROS 2 (rclpy) for looming in its own venv, idempotent.
#
# rclpy from PyPI (ros-rclpy) adds a .pth file that re-executes Python with its library paths, and
# its message packages (std_msgs, sensor_msgs, ...) have the same import names as ROS 1's, so ROS 2
# lives in a venv of its own: .venv-ros2 (override with LOOMING_ROS2_VENV).
#
#   bash scripts/install-ros2.sh
#   .venv-ros2/bin/python -m pytest tests/ros -m ros2
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${LOOMING_ROS2_VENV:-$root/.venv-ros2}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import looming, rosbags, pytest, foxglove, mcap_protobuf, rclpy, sensor_msgs.msg, geometry_msgs.msg, std_msgs.msg" 2>/dev/null; then
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -e "$root[bag,test,ros2,foxglove]" \
    2>&1 | grep -v '^WARNING: Location' || true
fi
"$venv/bin/python" -c "import rclpy, sensor_msgs.msg, geometry_msgs.msg, std_msgs.msg; print('rclpy ready in $venv')"
