#!/usr/bin/env bash
# Installs whatever Stride needs on Debian 12 (only what is missing), then configures and builds.
# Run as root or with sudo available. Usage: scripts/setup.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
# Build and test tools; the viewer's GL stack (GLFW, Mesa, Xvfb for headless runs, xdotool for the
# input tests); the export checks' clients (Node for the glTF validator and three.js, Blender).
packages=(build-essential cmake g++ gfortran pkg-config python3 git
  libeigen3-dev nlohmann-json3-dev libtinygltf-dev libstb-dev
  libglfw3-dev libglm-dev libimgui-dev python3-glad
  libgl1-mesa-dri libglx-mesa0 libegl-mesa0 libgl-dev libegl-dev libx11-dev xvfb xauth xdotool
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
  libslicot-dev liblapack-dev libblas-dev)
lean=(blender python3-numpy)  # installed without Recommends (Blender's pull in ~100 MB more)
command -v node >/dev/null || lean+=(nodejs)
command -v npm >/dev/null || lean+=(npm)
missing() {
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"
  done
}
mapfile -t need < <(missing "${packages[@]}")
mapfile -t need_lean < <(missing "${lean[@]}")
sudo_cmd=""
[ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
apt_install() {
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get -o DPkg::Lock::Timeout=600 install -y -qq "$@"
}
if [ ${#need[@]} -gt 0 ] || [ ${#need_lean[@]} -gt 0 ]; then
  echo "setup: installing ${need[*]} ${need_lean[*]}"
  $sudo_cmd apt-get update -qq
  if [ ${#need[@]} -gt 0 ]; then apt_install "${need[@]}"; fi
  if [ ${#need_lean[@]} -gt 0 ]; then apt_install --no-install-recommends "${need_lean[@]}"; fi
fi
# The glTF validator and three.js for the export tests (versions pinned by package-lock.json).
if [ ! -d "$here/tests/js/node_modules/gltf-validator" ] || [ ! -d "$here/tests/js/node_modules/three" ]; then
  (cd "$here/tests/js" && npm ci --no-audit --no-fund --loglevel=error)
fi
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j"$(nproc)"
