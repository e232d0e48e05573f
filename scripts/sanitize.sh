#!/usr/bin/env bash
# Builds Stride with AddressSanitizer + UndefinedBehaviorSanitizer and assertions on (a debug build
# at -O1) in a second build directory, and runs the unit tests, the viewer's GL-free app test and
# the command-line test there. (The Xvfb viewer test and the export re-import test run in the
# ordinary build: scripts/test.sh.) Usage: scripts/sanitize.sh [BUILD_DIR]   (default build-asan)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build-asan}
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" \
  -DCMAKE_C_FLAGS_DEBUG="-O1 -g" -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" >/dev/null
cmake --build "$build" -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" -E '^(viewer_test|export_test)$'
