#!/usr/bin/env bash
# Installs every Debian 12 package UPM needs to build, test and plot. Run as root.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends \
  build-essential cmake ninja-build pkg-config \
  libtbb-dev libeigen3-dev libvtk9-dev libcli11-dev nlohmann-json3-dev libvalijson-dev libhwy-dev \
  libgtest-dev libgmock-dev \
  clang libclang-rt-14-dev \
  python3 python3-matplotlib python3-scipy python3-vtk9 xz-utils
