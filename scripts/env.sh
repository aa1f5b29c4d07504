# shellcheck shell=bash
# Source me: puts the project's virtualenv (or a sourced ROS 2 install) on the environment.
# Used by every script in scripts/. Works two ways:
#   (a) a sourced ROS 2 installation with this package built by colcon (ROS_DISTRO is set and
#       resilient_mas_ros is importable): nothing to do;
#   (b) the PyPI-wheel virtualenv made by scripts/bootstrap.sh (.venv next to scripts/).

# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

_RMAS_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_RMAS_VENV="${RESILIENT_MAS_VENV:-$_RMAS_ROOT/.venv}"
# A script started by another one (run_scenario.sh starts one per agent) inherits an environment
# already set up and checked: _RMAS_ENV_OK names the venv choice and the python3 it was checked
# with, and the checks below (Python start-ups importing rclpy, about 0.4 s of CPU each time an
# agent starts) are not made again.
_rmas_checked=""
if [[ -n "${_RMAS_ENV_OK:-}" && -n "${ROS_DISTRO:-}" \
      && "$_RMAS_ENV_OK" == "${RESILIENT_MAS_VENV:-}:$(command -v python3 2>/dev/null)" ]]; then
  _rmas_checked=1
fi
if [[ -n "$_rmas_checked" ]]; then
  :   # set up by the script that started this one
elif [[ -n "${ROS_DISTRO:-}" ]] && python3 -c 'import rclpy, resilient_mas_ros' 2>/dev/null; then
  :   # (a) a sourced ROS 2 installation with this package: use it as it is
elif [[ -x "$_RMAS_VENV/bin/python" ]]; then
  export VIRTUAL_ENV="$_RMAS_VENV"
  export PATH="$_RMAS_VENV/bin:$PATH"
  # The ament index lives in the venv prefix; without it package lookups fail.
  export AMENT_PREFIX_PATH="$_RMAS_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
else
  echo "resilient_mas_ros: no environment: run scripts/bootstrap.sh (PyPI wheels) or source" \
       "a ROS 2 installation with this package built (source install/setup.bash) first" >&2
  # shellcheck disable=SC2317  # the exit is reached when this file is run, not sourced
  return 1 2>/dev/null || exit 1
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# One BLAS thread per process: numpy's OpenBLAS starts one per core and spins it after each call,
# while the team's matrices are small and its processes share the cores (the fast tests took
# 115 CPU s with them, 90 without). Set OPENBLAS_NUM_THREADS to use more.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# Loopback-only discovery unless the user asks for the network (multi-host runs).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# The distribution of the wheels (bag_metadata.WHEEL_DISTRO, pinned by requirements.txt) unless
# a sourced ROS 2 set it: ros2 doctor and rosbag2 tools read ROS_DISTRO. Read while checking that
# the package and rclpy import.
if [[ -n "$_rmas_checked" ]]; then
  _RMAS_DISTRO="$ROS_DISTRO"
elif ! _RMAS_DISTRO="$(python3 -c 'import rclpy
from resilient_mas_ros.recording.bag_metadata import ros_distro
print(ros_distro())' 2>/dev/null)"; then
  echo "resilient_mas_ros: python cannot import resilient_mas_ros and rclpy;" \
       "run scripts/bootstrap.sh" >&2
  # shellcheck disable=SC2317  # the exit is reached when this file is run, not sourced
  return 1 2>/dev/null || exit 1
fi
export ROS_DISTRO="$_RMAS_DISTRO"
_RMAS_ENV_OK="${RESILIENT_MAS_VENV:-}:$(command -v python3)"
export _RMAS_ENV_OK
