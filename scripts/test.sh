#!/usr/bin/env bash
# Set up, build, and run every test (ctest). Usage: scripts/test.sh
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh" "$here/build"
ctest --test-dir "$here/build" --output-on-failure -j"$(nproc)"
