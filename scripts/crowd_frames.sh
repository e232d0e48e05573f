#!/usr/bin/env bash
# Viewer frame times with a crowd (issue 11): 1, 100, 1000 and 10000 characters on the figure-eight,
# under Xvfb + Mesa llvmpipe at 1280x720, 4x MSAA off and on; each run draws 300 frames and reports
# the state's stats (mean over the frames after the first 30): frame time, the crowd's model steps
# (cascade, FK, skinning matrices) and its draw as the CPU sees it (culling, upload, instanced
# draws), and how many characters were drawn near / far.
# usage: scripts/crowd_frames.sh [BUILD_DIR] [COUNTS...]
set -eu
build=${1:-build}
shift || true
counts=${*:-1 100 1000 10000}
here=$(cd "$(dirname "$0")/.." && pwd)
viewer=$build/viewer/stride-viewer
[ -x "$viewer" ] || { echo "no viewer at $viewer (scripts/setup.sh builds it)"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf "%-6s %-5s %9s %9s %9s %13s\n" chars msaa frame_ms step_ms draw_ms drawn_near/far
for msaa in 0 4; do
  for n in $counts; do
    xvfb-run -a -s '-screen 0 1280x720x24' "$viewer" --no-autosave --path preset:figure-eight \
      --crowd "$n" --msaa "$msaa" --exit-after 300 --dump-state "$tmp/s.json" >/dev/null 2>&1
    python3 - "$tmp/s.json" "$n" "$msaa" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
st, d = s["stats"], s["crowd_drawn"]
print("%-6s %-5s %9.1f %9.2f %9.2f %6d/%d" % (sys.argv[2], sys.argv[3], st["mean_frame_ms"],
      st["crowd_step_ms"], st["crowd_draw_ms"], d["near"], d["far"]))
PY
  done
done
