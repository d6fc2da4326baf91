#!/usr/bin/env bash
# Installs everything the build and the tests need on Debian bookworm (run as root).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(
  cmake ninja-build g++ pkg-config
  # the daemon's Debian package: cpack's DEB generator runs dpkg-shlibdeps
  dpkg-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # the three-daemon test's virtual LAN (network namespaces, veth, a bridge)
  iproute2
  libopencv-dev libtomlplusplus-dev nlohmann-json3-dev libeigen3-dev
  # drivers: GPIO wheel encoders (libgpiod 1.6) and MJPEG camera frames (libjpeg-turbo)
  libgpiod-dev libturbojpeg0-dev
  # the optional libcamera camera backend (cmake -DRATSLAM_LIBCAMERA=ON)
  libcamera-dev
  # ROS 1 bags (optional part of the build, RATSLAM_WITH_ROSBAG): rosbag_storage and
  # the message headers; they bring roscpp_serialization, rostime, cpp_common,
  # console_bridge, pluginlib and the lz4/bz2 libraries with them
  librosbag-storage-dev libsensor-msgs-dev libnav-msgs-dev
  # net/: peer-to-peer sharing (AEAD, template compression); clang and its libFuzzer
  # runtime (only recommended by clang, so named) build its fuzz targets
  libsodium-dev libzstd-dev clang libclang-rt-14-dev
  # cross-building the engine for the Raspberry Pi 3 and running its tests under qemu
  g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user
  # the daemon's arm64 build and package: its libraries for the robot (Debian
  # multiarch; they install beside the amd64 ones). No OpenCV: not co-installable,
  # and the robot's daemon reads a camera only.
  libsodium-dev:arm64 libzstd-dev:arm64 libgpiod-dev:arm64 libturbojpeg0-dev:arm64 libtomlplusplus-dev:arm64
)
# arm64 packages need the architecture first.
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  dpkg --add-architecture arm64
  fresh_architecture=1
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ] || [ -n "${fresh_architecture:-}" ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
