#!/usr/bin/env bash
# Held-out sweep of fit options: prints the cascade figures of each configuration.
# usage: scripts/sweep.sh "OPTIONS" ["OPTIONS" ...]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
M=${STRIDE_MOCAP:-$here/../shared/mocap/cmu}
clips=$(cat "$here/assets/training_clips.txt" | sed "s|^|$M/|")
for cfg in "$@"; do
  echo "== $cfg"
  # shellcheck disable=SC2086
  "$here/build/ident/stride" fit $clips --out /tmp/sweep_model.json --quiet $cfg 2>/dev/null | tail -8
done
