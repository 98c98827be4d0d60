#!/usr/bin/env bash
# Installs exactly the Debian 12 packages semsuper needs to build, test and run headless on
# Mesa's software Vulkan driver (lavapipe). Idempotent; runs apt-get update once; works as root
# (no sudo needed) or with sudo for a normal user.
#
# Checked on a bare Debian 12 root by scripts/fresh-machine-test.sh (a host that already has a
# package hides a missing one). OpenImageIO is found through its pkg-config file
# (cmake/SemsuperOpenImageIO.cmake), so neither openimageio-tools - which Debian's OpenImageIO
# CMake package wrongly requires - nor Imath's PyImath library is needed.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # Vulkan: loader + headers, lavapipe, validation layers (tests), glslang (build-time shaders)
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools spirv-tools
  # libraries
  libglm-dev libeigen3-dev libopencv-dev libopenimageio-dev
  # file formats and the command line: JSON, YAML, CLI11
  nlohmann-json3-dev libyaml-cpp-dev libcli11-dev
  # tests (opencv-doc ships the Middlebury Aloe stereo pair with its ground truth)
  catch2 opencv-doc
  # tests and docs/many-recordings.md: GNU parallel runs many recordings on one machine
  parallel
  # formatting (STYLE.md: clang-format-14)
  clang-format
  # the Python module (python/) and its tests: pybind11, Python headers, numpy, pytest
  pybind11-dev python3-dev python3-numpy python3-pytest
  # tissue identification (docs/segmentation.md): training the segmentation networks with
  # Debian's PyTorch, their ONNX export and its check, the training plots
  python3-torch python3-torchvision python3-onnx python3-matplotlib
  # ROS 1 (SEMSUPER_ROS: bags as input, the live node `semsuper ros`; docs/ros.md): roscpp,
  # rosbag, cv_bridge, tf2, the message packages the node publishes, and roscore, roslaunch,
  # rosbag play and rostopic for its tests
  ros-core-dev libroscpp-dev librosbag-dev libcv-bridge-dev libimage-transport-dev
  libtf2-ros-dev libsensor-msgs-dev libgeometry-msgs-dev libvisualization-msgs-dev
  libdiagnostic-msgs-dev python3-rosbag ros-core
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep "install ok installed" > /dev/null || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: run as root or install sudo" >&2; exit 1; }
  SUDO="sudo"
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
