#!/usr/bin/env bash
# Installs whatever Stride needs on Debian 12 (only what is missing), then configures and builds.
# Run as root or with sudo available. Usage: scripts/setup.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
packages=(build-essential cmake g++ gfortran pkg-config python3 git
  libeigen3-dev nlohmann-json3-dev libtinygltf-dev libstb-dev
  libglfw3-dev libglm-dev libimgui-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libslicot-dev liblapack-dev libblas-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get -o DPkg::Lock::Timeout=600 install -y -qq "${missing[@]}"
fi
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j"$(nproc)"
