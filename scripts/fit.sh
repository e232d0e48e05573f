#!/usr/bin/env bash
# Set up, build, fit the walking model from the CMU clips (into build/model.json, with its training
# pack), and print the leave-one-subject-out evaluation table. Usage: scripts/fit.sh
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh" "$here/build"
mocap=${STRIDE_MOCAP:-$here/../shared/mocap/cmu}
if [ ! -d "$mocap" ]; then
  echo "run: no mocap clips at $mocap (set STRIDE_MOCAP to the folder of CMU BVH files)" >&2
  exit 1
fi
clips=$(sed "s|^|$mocap/|" "$here/assets/training_clips.txt")
# shellcheck disable=SC2086
"$here/build/ident/stride" fit $clips --out "$here/build/model.json" --pack "$here/build/model.pack"
echo
echo "Open it in the viewer: build/viewer/stride-viewer --model build/model.json"
