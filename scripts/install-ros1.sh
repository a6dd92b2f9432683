#!/usr/bin/env bash
# ROS 1 (rospy, rosmaster, message packages) from Debian for looming, and a venv that sees them.
# Idempotent: installed packages and an existing venv are kept.
#
# Debian's ROS 1 lives in the system Python (/usr/bin/python3), so the venv is made from it with
# --system-site-packages: .venv-ros1 (override with LOOMING_ROS1_VENV). ROS 1 and ROS 2 cannot
# share an environment (their message packages have the same import names).
#
#   bash scripts/install-ros1.sh
#   .venv-ros1/bin/python -m pytest tests/ros -m ros1
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${LOOMING_ROS1_VENV:-$root/.venv-ros1}"
packages=(python3-rospy python3-rosmaster python3-sensor-msgs python3-geometry-msgs
          python3-std-msgs python3-venv)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [ ! -x "$venv/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
if ! "$venv/bin/python" -c "import looming, rosbags, pytest, foxglove, mcap_protobuf" 2>/dev/null; then
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -e "$root[bag,test,foxglove]" \
    2>&1 | grep -v '^WARNING: Location' || true
fi
"$venv/bin/python" -c "import rospy, rosmaster, sensor_msgs.msg, geometry_msgs.msg, std_msgs.msg; print('rospy ready in $venv')"
