#!/usr/bin/env bash
# Build the interface package mtc_planner_msgs (msg_defs/) against the ros-* wheels of the
# virtual environment and install it into the environment's prefix, the layout the wheels use.
# On a ROS 2 install, colcon builds msg_defs/ instead and this script is not needed.
set -euo pipefail
venv=${1:?usage: build_msgs.sh VENV}
venv=$(cd "$venv" && pwd)
src=$(cd "$(dirname "$0")/../msg_defs" && pwd)
build="$venv/.build/mtc_planner_msgs"
mkdir -p "$venv/.build"
export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv"
rm -rf "$build"
cmake -S "$src" -B "$build" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$venv" \
  -DPython3_EXECUTABLE="$venv/bin/python" \
  -DBUILD_TESTING=OFF \
  -DCMAKE_PROJECT_INCLUDE="$src/cmake/ros_wheels_fixup.cmake" > "$build.configure.log" 2>&1 \
  || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" > "$build.build.log" 2>&1 || { tail -50 "$build.build.log"; exit 1; }
cmake --install "$build" > "$build.install.log" 2>&1 || { cat "$build.install.log"; exit 1; }
