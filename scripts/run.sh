#!/usr/bin/env bash
# The main job: set up, build, fit the walking model from the CMU clips, and print the
# leave-one-subject-out evaluation table. Usage: scripts/run.sh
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
"$here/build/ident/stride" fit $clips --out "$here/build/model.json"
echo
echo "The interactive viewer is not built yet (issue 4); the bundled model is assets/default_model.json."
