#!/usr/bin/env bash
# Exports by `stride synth`, re-imported by real clients: the Khronos glTF validator (0 errors,
# 0 warnings), three.js GLTFLoader in Node and Blender 3.4 headless (joint world positions equal
# engine's forward kinematics within 1e-4 m), and the BVH export in Blender.
# usage: export_test.sh STRIDE_BINARY SOURCE_DIR
set -u
stride=$1
src=$2
here=$src/tests/export
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0
fail=0
run() {  # run NAME COMMAND...: must succeed; its output is shown
  local name=$1; shift
  if "$@" >"$tmp/out" 2>&1; then pass=$((pass + 1)); grep -v "^$" "$tmp/out" | grep -iv "warning: \|dbus\|^Read prefs\|^Blender quit\|^$" | tail -3 | sed "s/^/  /";
  else fail=$((fail + 1)); echo "FAIL: $name"; tail -30 "$tmp/out"; fi
}
need() {
  if ! command -v "$1" >/dev/null; then echo "FAIL: $1 is not installed (scripts/setup.sh installs it)"; exit 1; fi
}
need node
need blender
if [ ! -d "$src/tests/js/node_modules/gltf-validator" ] || [ ! -d "$src/tests/js/node_modules/three" ]; then
  echo "FAIL: tests/js/node_modules is missing: run 'npm ci --prefix tests/js' (scripts/setup.sh does)"; exit 1
fi

# The files, written by the CLI itself, with the joint positions engine's FK gives.
run "synth glb" "$stride" synth --quiet --path preset:figure-eight --duration 12 --out "$tmp/fig8.glb" --joints "$tmp/fig8.json"
run "synth gltf" "$stride" synth --quiet --path preset:s-curve --out "$tmp/scurve.gltf" --joints "$tmp/scurve.json"
run "synth in-place" "$stride" synth --quiet --path preset:circle --duration 8 --in-place --fps 24 --out "$tmp/inplace.glb" --joints "$tmp/inplace.json"
run "synth cycle" "$stride" synth --quiet --cycle 2 --in-place --speed 1.5 --out "$tmp/cycle.glb" --joints "$tmp/cycle.json"
run "synth bvh" "$stride" synth --quiet --path preset:s-curve --out "$tmp/scurve.bvh" --joints "$tmp/scurve_bvh.json"
[ -f "$tmp/scurve.bin" ] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: scurve.bin not written beside scurve.gltf"; }

run "validator" node "$here/validate.mjs" "$tmp/fig8.glb" "$tmp/scurve.gltf" "$tmp/inplace.glb" "$tmp/cycle.glb"
for f in fig8.glb scurve.gltf inplace.glb cycle.glb; do
  run "three.js $f" node "$here/threejs_check.mjs" "$tmp/$f" "$tmp/${f%.*}.json"
done
for f in fig8.glb scurve.gltf inplace.glb; do
  run "blender $f" blender -b --factory-startup --python-exit-code 1 --python "$here/blender_check.py" -- "$tmp/$f" "$tmp/${f%.*}.json" 1e-4
done
run "blender bvh" blender -b --factory-startup --python-exit-code 1 --python "$here/blender_check.py" -- "$tmp/scurve.bvh" "$tmp/scurve_bvh.json" 1e-4

# A failed export says why and leaves no file.
if "$stride" synth --quiet --path preset:line --out /nonexistent-dir/walk.glb 2>"$tmp/err"; then
  fail=$((fail + 1)); echo "FAIL: export into a missing folder succeeded"
elif grep -q "export failed" "$tmp/err" && [ ! -e /nonexistent-dir/walk.glb ]; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: no clear message"; cat "$tmp/err"; fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
