#!/usr/bin/env bash
# Installs everything the scanner package needs from Debian 12's own packages.
# Idempotent: when every package is present it only checks and returns in about a second.
# Run as root (or with sudo available). Works on a bare Debian 12 (no compiler, no ROS).
set -euo pipefail

PACKAGES=(
  # toolchain (ccache: a rebuild in another workspace reuses what an earlier build compiled)
  build-essential cmake pkg-config git ccache
  # ROS 1 as Debian ships it
  ros-base-dev catkin ros-message-generation ros-environment
  libroscpp-dev libtf2-ros-dev libtf2-eigen-dev libtf2-geometry-msgs-dev
  libpcl-ros-dev libpcl-conversions-dev libcv-bridge-dev libimage-transport-dev
  librosbag-dev libnodelet-dev pluginlib-dev libdiagnostic-updater-dev libmessage-filters-dev
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  libsensor-msgs-dev libnav-msgs-dev libstd-msgs-dev libstd-srvs-dev python3-rostest python3-roslaunch rosbash topic-tools rviz
  # the command-line tools the README and the tests use on the nodes' services and topics
  python3-rosservice python3-rostopic python3-rosparam python3-rosnode python3-std-srvs
  # libraries
  libpcl-dev libopencv-dev libceres-dev libapriltag-dev libeigen3-dev libembree-dev
  libyaml-cpp-dev libgtest-dev googletest liblz4-dev libbz2-dev
  # headless display and screenshots for rviz and rendered frames
  xvfb x11-apps imagemagick
  # a venv for the PyPI packages tests read files with (scripts/python_deps.sh)
  python3-venv python3-pip
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
    echo "install_deps: ${#missing[@]} packages missing (${missing[*]}); run this script as root" >&2
    exit 1
  fi
fi
echo "install_deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install_deps: done"
