#!/usr/bin/env bash
# The main job: set up (installs what is missing, builds), then open the viewer with the bundled
# model. Arguments go to stride-viewer (see stride-viewer --help). Usage: scripts/run.sh [OPTIONS]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh" "$here/build"
exec "$here/build/viewer/stride-viewer" "$@"
