#!/usr/bin/env bash
# The walk on rigs no one here wrote: Blender's own human metarig (Rigify add-on) skinned with
# Blender's automatic weights, exported to .glb headless, once in T-pose in metres and once in
# A-pose with a centimetre armature. On each, `stride synth --character` must write a .glb the
# Khronos validator passes (0 errors, 0 warnings), that three.js and Blender play with every mapped
# bone where engine's FK of the retargeted rig puts it (1e-4 m), that keeps the input's meshes,
# materials and images, whose limb segments point within 10 degrees (mean) of the walk on the
# mannequin, whose feet skate no more than the mannequin's (the rig's own foot plants and IK) and
# never go more than 1 cm below the ground; and a BVH in the rig's own skeleton that Blender plays
# with every mapped bone where engine's FK puts it; in place and .gltf; a BVH skeleton as the
# character.
# usage: retarget_test.sh STRIDE_BINARY SOURCE_DIR
set -u
stride=$1
src=$2
here=$src/tests/retarget
exp=$src/tests/export
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0
fail=0
run() {  # run NAME COMMAND...: must succeed; the last lines of its output are shown
  local name=$1; shift
  if "$@" >"$tmp/out" 2>&1; then pass=$((pass + 1)); grep -v "^$" "$tmp/out" | grep -iv "warning: \|dbus\|^Read prefs\|^Blender quit\|EGL\|^$" | tail -2 | sed "s/^/  /";
  else fail=$((fail + 1)); echo "FAIL: $name"; tail -30 "$tmp/out"; fi
}
for tool in blender node python3; do
  command -v $tool >/dev/null || { echo "FAIL: $tool is not installed (scripts/setup.sh installs it)"; exit 1; }
done
blend() { blender -b --factory-startup --python-exit-code 1 --python "$@"; }
run "metarig T-pose" blend "$here/make_rig.py" -- "$tmp/t_rig.glb"
run "metarig A-pose cm" blend "$here/make_rig.py" -- "$tmp/a_rig.glb" --a-pose --cm
for rig in t_rig a_rig; do
  run "synth on $rig" "$stride" synth --character "$tmp/$rig.glb" --path preset:s-curve \
    --out "$tmp/$rig.walk.glb" --joints "$tmp/$rig.json"
  run "validator $rig" node "$exp/validate.mjs" "$tmp/$rig.walk.glb"
  run "three.js $rig" node "$exp/threejs_check.mjs" "$tmp/$rig.walk.glb" "$tmp/$rig.json"
  run "blender $rig" blend "$exp/blender_check.py" -- "$tmp/$rig.walk.glb" "$tmp/$rig.json" 1e-4
  run "directions $rig" python3 "$here/compare_directions.py" "$tmp/$rig.json" 10
  # BVH in the rig's own skeleton: Blender puts every mapped bone where engine's FK does.
  run "synth bvh on $rig" "$stride" synth --quiet --character "$tmp/$rig.glb" --path preset:s-curve \
    --out "$tmp/$rig.walk.bvh" --joints "$tmp/$rig.bvh.json"
  run "blender bvh $rig" blend "$exp/blender_check.py" -- "$tmp/$rig.walk.bvh" "$tmp/$rig.bvh.json" 1e-4
  run "content and feet $rig" python3 - "$tmp/$rig.glb" "$tmp/$rig.walk.glb" "$tmp/$rig.json" <<'PY'
import json, struct, sys
def gltf(path):
    b = open(path, "rb").read()
    n = struct.unpack("<I", b[12:16])[0]
    return json.loads(b[20:20 + n])
a, b = gltf(sys.argv[1]), gltf(sys.argv[2])
for key in ("meshes", "materials", "images", "textures", "skins"):
    na, nb = len(a.get(key, [])), len(b.get(key, []))
    assert na == nb, f"{key}: {na} in the rig, {nb} in the walk"
assert [m["name"] for m in a["meshes"]] == [m["name"] for m in b["meshes"]]
assert any(x.get("name") == "Stride walk" for x in b["animations"])
feet = json.load(open(sys.argv[3]))["rig_feet"]
assert feet["deepest_m"] >= -0.01, feet
# The rig's own foot plants: no more skating than the walk on the mannequin, and less than the
# retargeted rotations alone leave.
assert feet["skating_cm_s"] <= 1.1 * feet["mannequin_skating_cm_s"], feet
assert feet["skating_cm_s"] < feet["without_rig_ik_skating_cm_s"], feet
print(f"meshes, materials, images kept; feet: lowest {-1000 * feet['deepest_m']:.1f} mm below the "
      f"floor, skating {feet['skating_cm_s']:.1f} cm/s (without the rig's IK "
      f"{feet['without_rig_ik_skating_cm_s']:.1f}, mannequin {feet['mannequin_skating_cm_s']:.1f})")
PY
done
# In place (no root bone on the metarig: it walks on the spot), and .gltf + .bin: valid, and
# three.js plays them where engine's FK puts the bones.
run "synth in place" "$stride" synth --quiet --character "$tmp/t_rig.glb" --path preset:s-curve --in-place \
  --out "$tmp/t_rig.ip.glb" --joints "$tmp/t_rig.ip.json"
run "validator in place" node "$exp/validate.mjs" "$tmp/t_rig.ip.glb"
run "three.js in place" node "$exp/threejs_check.mjs" "$tmp/t_rig.ip.glb" "$tmp/t_rig.ip.json"
run "on the spot" python3 - "$tmp/t_rig.ip.json" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
hips = j["joints"][j["stride_joints"]["Hips"]]
far = max(math.hypot(p[0], p[2]) for p in hips)
assert far < 0.3, f"the hips go {far:.2f} m from the spot"
print(f"in place: the hips stay within {100 * far:.0f} cm of the spot")
PY
run "synth gltf" "$stride" synth --quiet --character "$tmp/a_rig.glb" --path preset:line \
  --out "$tmp/a_rig.walk.gltf" --joints "$tmp/a_rig.gltf.json"
run "validator gltf" node "$exp/validate.mjs" "$tmp/a_rig.walk.gltf"
run "three.js gltf" node "$exp/threejs_check.mjs" "$tmp/a_rig.walk.gltf" "$tmp/a_rig.gltf.json"
# A BVH skeleton as the character (Stride's own BVH, in centimetres: its unit read off the legs):
# the walk in that skeleton, played by Blender where engine's FK puts it, limbs as on the mannequin.
run "a bvh skeleton" "$stride" synth --quiet --path preset:line --out "$tmp/skeleton.bvh"
run "synth on a bvh skeleton" "$stride" synth --quiet --character "$tmp/skeleton.bvh" --path preset:s-curve \
  --out "$tmp/on_skeleton.bvh" --joints "$tmp/on_skeleton.json"
run "blender on a bvh skeleton" blend "$exp/blender_check.py" -- "$tmp/on_skeleton.bvh" "$tmp/on_skeleton.json" 1e-4
run "directions on a bvh skeleton" python3 "$here/compare_directions.py" "$tmp/on_skeleton.json" 10
# A picture of the character walking (side view, four frames of a stride), for the README:
# STRIDE_CHARACTER_PICTURE_OUT=PATH keeps it.
run "render t_rig" blend "$here/render_walk.py" -- "$tmp/t_rig.walk.glb" "$tmp/character.png" 90 98 106 114
[ -n "${STRIDE_CHARACTER_PICTURE_OUT:-}" ] && cp "$tmp/character.png" "$STRIDE_CHARACTER_PICTURE_OUT"
# Not a humanoid: the required bones it could not find are named.
run "a box" blend "$here/make_rig.py" -- "$tmp/box.glb" --not-human
if "$stride" synth --character "$tmp/box.glb" --path preset:line --out "$tmp/x.glb" 2>"$tmp/err"; then
  fail=$((fail + 1)); echo "FAIL: a rig without legs was accepted"
elif grep -q "not a humanoid Stride can map: no bone for .*LeftUpLeg" "$tmp/err" && [ ! -e "$tmp/x.glb" ]; then
  pass=$((pass + 1)); sed "s/^/  /" "$tmp/err"
else fail=$((fail + 1)); echo "FAIL: no clear message"; cat "$tmp/err"; fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
