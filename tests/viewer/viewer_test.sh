#!/usr/bin/env bash
# The viewer headless under Xvfb (Mesa llvmpipe), driven like a person with xdotool: screenshots
# checked against engine's FK; clicks that add control points, a drag, an order slider, undo, the
# Export button (its .glb through the Khronos validator), Ctrl+Q and closing the window; and the
# failure paths (no display, missing shaders, broken model).
# usage: viewer_test.sh VIEWER VIEWER_CHECK WM_CLOSE SOURCE_DIR
set -u
viewer=$1 check=$2 wmclose=$3 src=$4
here=$src/tests/viewer
tmp=$(mktemp -d)
pass=0
fail=0
xpid=""
vpid=""
cleanup() {
  [ -n "$vpid" ] && kill "$vpid" 2>/dev/null
  [ -n "$xpid" ] && kill "$xpid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }
for tool in Xvfb xdotool python3 node; do
  command -v $tool >/dev/null || { echo "FAIL: $tool is not installed (scripts/setup.sh installs it)"; exit 1; }
done
cd "$tmp"

# --- No display: a clear message, exit 1.
if env -u DISPLAY "$viewer" --no-autosave --screenshot none.png >out 2>err; then bad "ran without a display"
elif grep -q "xvfb-run" err; then ok "no display: says how to run headless"; else bad "no display message"; cat err; fi

# --- Our own X server.
for n in $(seq 91 160); do [ -e /tmp/.X$n-lock ] || { disp=:$n; break; }; done
Xvfb "$disp" -screen 0 1280x720x24 -nolisten tcp >/dev/null 2>&1 &
xpid=$!
export DISPLAY=$disp
for _ in $(seq 50); do xdotool getmouselocation >/dev/null 2>&1 && break; sleep 0.1; done

# --- Screenshots against engine's FK.
"$viewer" --no-autosave --screenshot a.png --frames 60 --dump-state a.json >log_a 2>&1 || { bad "screenshot run"; cat log_a; }
"$viewer" --no-autosave --screenshot b.png --frames 96 --dump-state b.json >log_b 2>&1 || { bad "screenshot run 2"; cat log_b; }
"$check" pose a.json a.png && ok "mesh around the FK joints, grid (frame 60)" || bad "pose check frame 60"
"$check" pose b.json b.png && ok "mesh around the FK joints, grid (frame 96)" || bad "pose check frame 96"
"$check" moved a.json a.png b.json b.png && ok "screenshots differ where the character moved" || bad "moved check"
cp a.png "$tmp/screenshot.png"
# --- A crowd (issue 11): 60 characters in lanes around the path, drawn instanced: each one in view
# is drawn around its hips (against the same frame with the walker alone), and the walker is too.
"$viewer" --no-autosave --crowd 60 --screenshot crowd.png --frames 60 --dump-state crowd.json >log_c 2>&1 || { bad "crowd screenshot run"; cat log_c; }
if python3 -c "import json,sys; s=json.load(open('crowd.json')); sys.exit(0 if s['characters'] == 60 and len(s['crowd']) == 60 else 1)"; then
  ok "--crowd 60: the state has 60 characters"; else bad "--crowd 60 state"; fi
# The render state is set once per run of draws of one pass, not for every draw.
if python3 -c "import json,sys; s=json.load(open('crowd.json'))['stats']; print('  render state set %d times for %d draws' % (s['render_state_changes'], s['render_draws'])); sys.exit(0 if 0 < s['render_state_changes'] < s['render_draws'] and s['render_state_changes'] <= 10 else 1)"; then
  ok "render state once per pass"; else bad "render state changes"; fi
"$check" crowd crowd.json crowd.png a.png && ok "every character of the crowd in view drawn where it is" || bad "crowd check"
# The wander mode: 30 characters about the path, each drawn where the state says it is, none
# through another or the walker.
"$viewer" --no-autosave --crowd 30 --wander --screenshot wander.png --frames 60 --dump-state wander.json >log_w 2>&1 || { bad "wander screenshot run"; cat log_w; }
if python3 -c "import json,sys; s=json.load(open('wander.json')); c=s['crowd_closest']; sys.exit(0 if s['crowd_mode'] == 'wander' and len(s['crowd']) == 30 and c['walkers'] >= 0.5 and c['walker'] >= 0.5 else 1)"; then
  ok "--crowd 30 --wander: 30 characters wandering, hips at least a body width apart"; else bad "--wander state"; fi
"$check" crowd wander.json wander.png a.png && ok "every wandering character in view drawn where it is" || bad "wander crowd check"

# --- Missing shaders: a message naming the file; it still draws (skeleton) and exits 0.
if "$viewer" --no-autosave --shaders /nonexistent-shaders --screenshot noshader.png --frames 5 >out 2>err &&
   grep -q "/nonexistent-shaders/skinned.vert" err && [ -s noshader.png ]; then ok "missing shader named, viewer goes on"
else bad "missing shader handling"; cat err; fi
# --- A broken shader: the compiler's complaint, naming the file.
mkdir -p broken_shaders && cp "$src"/shaders/* broken_shaders/ && echo "this is not GLSL" >> broken_shaders/ground.frag
if "$viewer" --no-autosave --shaders broken_shaders --screenshot broken.png --frames 5 >out 2>err &&
   grep -q "broken_shaders/ground.frag: does not compile" err && [ -s broken.png ]; then ok "broken shader named, viewer goes on"
else bad "broken shader handling"; cat err; fi
# --- A broken model: a clear message, exit 1.
echo '{"format": "stride-walk-model", "version": 1' > broken.json
if "$viewer" --no-autosave --model broken.json --screenshot x.png >out 2>err; then bad "broken model accepted"
elif grep -q "broken.json" err; then ok "broken model: message names the file"; else bad "broken model message"; cat err; fi

# --- A person at the window.
printf '{"format": "stride-path", "version": 1, "points": []}\n' > empty.json
"$viewer" --path empty.json --autosave "$tmp/autosave.json" --dump-state s.json >log_v 2>&1 &
vpid=$!
wid=$(timeout 20 xdotool search --sync --name '^Stride$' | head -1)
[ -n "$wid" ] || { bad "no viewer window"; cat log_v; echo "$pass passed, $fail failed"; exit 1; }
xdotool windowfocus --sync "$wid" 2>/dev/null
sleep 2
dump() {  # F2: the viewer writes s.json and s.json.png of the frame it has just drawn
  local i try
  # Again while the frame was mid cross-fade (its joints then blend in the walk before the last
  # edit): on a loaded machine the 0.35 s fade spans more time than the test waits.
  for try in $(seq 20); do
    rm -f s.json s.json.png
    xdotool key F2
    for i in $(seq 200); do [ -s s.json ] && [ -s s.json.png ] && break; sleep 0.05; done
    sleep 0.2
    python3 -c "import json,sys; sys.exit(1 if json.load(open('s.json')).get('fading') else 0)" 2>/dev/null && return
    sleep 0.3
  done
  echo "note: every dump fell in a cross-fade"
}
q() { python3 -c "import json,sys; s=json.load(open('s.json')); print($1)"; }
# Scrolls the panel (mouse wheel over it) until widget $1 is inside the window: a walk warning
# above it lengthens the panel.
reveal() {
  local i where
  for i in $(seq 12); do
    dump
    where=$(q "'up' if s['widgets']['$1'][1] < 0 else 'down' if s['widgets']['$1'][3] > s['window']['height'] - 30 else 'in'")
    case "$where" in
      up) xdotool mousemove --window "$wid" 200 300 click 4 ;;
      down) xdotool mousemove --window "$wid" 200 300 click 5 ;;
      *) return 0 ;;
    esac
    sleep 0.2
  done
}
dump
[ "$(q 'len(s["path"]["control_points"])')" = 0 ] && ok "starts with the empty path" || bad "empty path at start"
xdotool key space   # pause, so that only our actions change the picture
sleep 0.3
for p in "0 0" "0 3" "2 5"; do
  read -r x y < <(python3 "$here/project.py" s.json ground $p)
  xdotool mousemove --window "$wid" "$x" "$y" click 1
  sleep 0.4
done
dump
got=$(q '" ".join("%.2f,%.2f" % tuple(p) for p in s["path"]["control_points"])')
python3 - "$got" <<'PY' && ok "three clicks added three control points where clicked ($got)" || bad "clicks: $got"
import sys
pts = [tuple(map(float, p.split(","))) for p in sys.argv[1].split()]
want = [(0, 0), (0, 3), (2, 5)]
sys.exit(0 if len(pts) == 3 and all(abs(a - c) < 0.06 and abs(b - d) < 0.06 for (a, b), (c, d) in zip(pts, want)) else 1)
PY
"$check" path s.json s.json.png >/dev/null && ok "the anchors are drawn where they are" || bad "anchor pixels"
# Issue 12, bug 7: a click in the frame the pointer comes into the view from the panel (a fast
# move and click) was dropped. It adds a point; Ctrl+Z takes it back.
xdotool mousemove --window "$wid" 200 300
sleep 0.5
read -r x y < <(python3 "$here/project.py" s.json ground -3 1)  # away from every point and handle
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.4
dump
if [ "$(q 'len(s["path"]["control_points"])')" = 4 ]; then
  ok "a move from the panel and a click at once add a point"
  xdotool key ctrl+z
  sleep 0.4
  dump
else bad "a fast move-and-click from the panel: $(q 'len(s["path"]["control_points"])') points (wanted 4)"; fi
[ "$(q 's["walk_ok"]')" = True ] && ok "the walk follows the new path" || bad "no walk on the new path"
# Walk for two seconds, then pause again (mid-stride: what the order change will alter).
xdotool key space
sleep 2
xdotool key space
sleep 0.3
# Drag the middle point.
read -r x y < <(python3 "$here/project.py" s.json ground 0 3)
read -r x2 y2 < <(python3 "$here/project.py" s.json ground -1.5 3.5)
xdotool mousemove --window "$wid" "$x" "$y" mousedown 1
for f in 0.25 0.5 0.75 1.0; do
  xdotool mousemove --window "$wid" "$(python3 -c "print(int($x + $f * ($x2 - $x)))")" "$(python3 -c "print(int($y + $f * ($y2 - $y)))")"
  sleep 0.1
done
xdotool mouseup 1
sleep 0.4
dump
got=$(q '"%.2f,%.2f" % tuple(s["path"]["control_points"][1])')
python3 -c "import sys; a,b=map(float,'$got'.split(',')); sys.exit(0 if abs(a+1.5)<0.08 and abs(b-3.5)<0.08 else 1)" &&
  ok "dragged point 1 to $got" || bad "drag: point 1 at $got"
"$check" path s.json s.json.png >/dev/null && ok "the dragged anchor is drawn at its new place" || bad "anchor pixels after drag"
cp s.json.png before_slider.png
# An order slider.
# The oscillator's: with the phase and speed inputs, the chains' orders barely change the walk
# (left_leg 10 -> 1 moves a joint by 6 mm at most), the oscillator's changes the sway.
before=$(q 's["orders"]["oscillator"]')
# (slider frames are 160 px wide; the oscillator's slider runs from 1 to its largest order)
read -r x y < <(python3 "$here/project.py" s.json slider order:oscillator 4 1 "$(q 's["max_orders"]["oscillator"]')" 160)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.8
dump
after=$(q 's["orders"]["oscillator"]')
[ "$after" = 4 ] && [ "$before" = 6 ] && ok "order slider: oscillator $before -> $after" || bad "order slider: oscillator $before -> $after (wanted 4)"
ms=$(q '"%.1f" % s["stats"]["reident_to_frame_ms"]')
cms=$(q '"%.1f" % s["stats"]["reident_compute_ms"]')
fms=$(q '"%.1f" % s["stats"]["frame_ms"]')
python3 -c "import sys; sys.exit(0 if $ms >= 0 else 1)" &&
  ok "order slider move to the end of the first frame drawn with the new model: $ms ms (re-identification $cms ms; a frame takes $fms ms)" || bad "no re-identification timing"
python3 - <<'PY' && ok "the character changed in the pixels after the order change" || bad "no pixel change after the order change"
import sys, json
import struct, zlib
def png(f):  # minimal PNG reader for 8-bit RGB without interlace
    d = open(f, "rb").read(); i = 8; w = h = 0; idat = b""
    while i < len(d):
        n, t = struct.unpack(">I4s", d[i:i + 8]); c = d[i + 8:i + 8 + n]; i += 12 + n
        if t == b"IHDR": w, h = struct.unpack(">II", c[:8])
        elif t == b"IDAT": idat += c
    raw = zlib.decompress(idat); rows = []; prev = bytearray(w * 3); k = 0
    for y in range(h):
        ft = raw[k]; k += 1; line = bytearray(raw[k:k + w * 3]); k += w * 3
        for x in range(w * 3):
            a = line[x - 3] if x >= 3 else 0; b = prev[x]; c = prev[x - 3] if x >= 3 else 0
            if ft == 1: line[x] = (line[x] + a) & 255
            elif ft == 2: line[x] = (line[x] + b) & 255
            elif ft == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif ft == 4:
                p = a + b - c; pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line); prev = line
    return w, h, rows
w, h, A = png("before_slider.png"); _, _, B = png("s.json.png")
v = json.load(open("s.json"))["view"]
diff = sum(1 for y in range(int(v[1]), int(v[3]) - 2) for x in range(int(v[0]) + 2, int(v[2]) - 2)
           if sum(abs(A[y][3 * x + c] - B[y][3 * x + c]) for c in range(3)) > 60)
print("  pixels changed in the 3D view:", diff)
sys.exit(0 if diff > 30 else 1)
PY
# Issue 12, bugs 5 and 6: left_leg dragged to its top order (seconds on the worker): the progress
# bar moves; right_leg clicked meanwhile is queued, not lost, and applied when the worker is free.
top=$(q 's["max_orders"]["left_leg"]')
read -r x y < <(python3 "$here/project.py" s.json slider order:left_leg "$(q 's["orders"]["left_leg"]')" 1 "$top" 160)
read -r x2 y2 < <(python3 "$here/project.py" s.json slider order:left_leg "$top" 1 "$top" 160)
xdotool mousemove --window "$wid" "$x" "$y" mousedown 1
for f in 0.25 0.5 0.75 1.0; do
  xdotool mousemove --window "$wid" "$(python3 -c "print(int($x + $f * ($x2 + 20 - $x)))")" "$y"
  sleep 0.15
done
xdotool mouseup 1
sleep 0.2
read -r x y < <(python3 "$here/project.py" s.json slider order:right_leg 12 1 "$(q 's["max_orders"]["right_leg"]')" 160)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.2
dump
busy=$(q 's["worker"]["busy"]'); queued=$(q 's["queued_orders"].get("right_leg")'); progress=$(q '"%.2f" % s["worker"]["progress"]')
for _ in $(seq 120); do dump >/dev/null; [ "$(q 's["worker"]["busy"]')" = False ] && [ "$(q 'len(s["queued_orders"])')" = 0 ] && break; sleep 0.5; done
got="left_leg $(q 's["orders"]["left_leg"]'), right_leg $(q 's["orders"]["right_leg"]')"
[ "$busy" = True ] && [ "$queued" = 12 ] && [ "$got" = "left_leg $top, right_leg 12" ] &&
  ok "a drag to left_leg's top order ($top) on the worker (progress $progress when looked at), right_leg 12 queued meanwhile: $got" ||
  bad "long order change: busy=$busy queued=$queued progress=$progress, then $got (wanted left_leg $top, right_leg 12)"
# Undo the order? Undo the drag: Ctrl+Z.
xdotool key ctrl+z
sleep 0.4
dump
got=$(q '"%.2f,%.2f" % tuple(s["path"]["control_points"][1])')
python3 -c "import sys; a,b=map(float,'$got'.split(',')); sys.exit(0 if abs(a)<0.08 and abs(b-3)<0.08 else 1)" &&
  ok "Ctrl+Z undid the drag ($got)" || bad "undo: point 1 at $got"
# Export from the UI (the panel scrolled until the button shows, as a person would).
for _ in $(seq 10); do
  [ "$(q 'int(s["widgets"]["export"][3] < s["window"]["height"] - 40)')" = 1 ] && break
  xdotool mousemove --window "$wid" 200 400 click 5
  sleep 0.3
  dump
done
read -r x y < <(python3 "$here/project.py" s.json widget export)
xdotool mousemove --window "$wid" "$x" "$y" click 1
for _ in $(seq 100); do [ -s walk.glb ] && break; sleep 0.1; done
sleep 0.5
dump
if [ -s walk.glb ] && q '"\n".join(s["log"][-6:])' | grep -q "exported" && node "$src/tests/export/validate.mjs" walk.glb >val 2>&1; then
  ok "Export button wrote walk.glb: $(cat val)"
else bad "export from the UI"; q 's["status"]'; cat val 2>/dev/null; fi
python3 -c "import json,sys; p=json.load(open('$tmp/autosave.json')); sys.exit(0 if len(p['points'])==3 else 1)" &&
  ok "autosave holds the edited path" || bad "autosave"
# A point's own speed (issue 11): the last point, clicked to select it, gets "own speed", its
# slider dragged up; the walk then speeds up toward it.
read -r x y < <(python3 "$here/project.py" s.json ground 2 5)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.5
dump
if [ "$(q '"point_own_speed" in s["widgets"]')" = True ]; then
  reveal point_own_speed
  read -r x y < <(python3 "$here/project.py" s.json widget point_own_speed 0.05)
  xdotool mousemove --window "$wid" "$x" "$y" click 1
  sleep 0.5
  reveal point_speed
  read -r x0 y0 < <(python3 "$here/project.py" s.json widget point_speed 0.3)
  read -r x1 y1 < <(python3 "$here/project.py" s.json widget point_speed 0.95)
  xdotool mousemove --window "$wid" "$x0" "$y0" mousedown 1
  sleep 0.2
  xdotool mousemove --window "$wid" "$x1" "$y1"
  sleep 0.3
  xdotool mouseup 1
  sleep 1
  dump
  if [ "$(q 's["walk_ok"] and max(s["path"]["speeds"]) > 1.7 and s["walk_speed"]["max"] > 1.7 and s["walk_speed"]["min"] < 1.4')" = True ]; then
    ok "own speed ticked and its slider dragged: the point walks at $(q '"%.2f" % max(s["path"]["speeds"])') m/s"
  else bad "point speed: $(q 's["path"]["speeds"], s["walk_speed"]')"; fi
else bad "no selected point to give a speed"; fi
# Slider pushed to its extremes (the oscillator's top order, then 1), a tiny window and back.
read -r x y < <(python3 "$here/project.py" s.json widget order:oscillator 0.999)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 1
read -r x y < <(python3 "$here/project.py" s.json widget order:oscillator 0.0)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 1
xdotool windowsize "$wid" 90 60
sleep 1
xdotool windowsize "$wid" 1280 720
sleep 1.5
f0=$(q 's["frame"]')
dump
if kill -0 "$vpid" 2>/dev/null && [ "$(q 's["walk_ok"]')" = True ] && [ "$(q 's["frame"]')" -gt "$f0" ] &&
   [ "$(q 's["orders"]["oscillator"]')" = 1 ]; then
  ok "slider extremes and a 90x60 window: still drawing, walk fine"
else bad "slider extremes / tiny window"; fi
xdotool key space  # play: the frame time of a walking character
sleep 4
dump
echo "  frame time at $(q '"%dx%d" % (s["window"]["width"], s["window"]["height"])') under llvmpipe (one character): mean $(q '"%.1f" % s["stats"]["mean_frame_ms"]') ms over $(q 's["stats"]["frames_timed"]') frames"
# Ctrl+Q quits cleanly and writes the state at exit.
rm -f s.json
xdotool key ctrl+q
for _ in $(seq 100); do kill -0 "$vpid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$vpid" 2>/dev/null; then bad "Ctrl+Q did not quit"; else
  wait "$vpid"; rc=$?; vpid=""
  [ "$rc" = 0 ] && [ -s s.json ] && ok "Ctrl+Q quit cleanly (exit 0, state written at exit)" || bad "Ctrl+Q exit $rc"
fi
# Closing the window (WM_DELETE_WINDOW, as a window manager sends it) quits cleanly too.
"$viewer" --no-autosave --path preset:line --dump-state c.json >log_c 2>&1 &
vpid=$!
timeout 20 xdotool search --sync --name '^Stride$' >/dev/null
sleep 1
"$wmclose" Stride
for _ in $(seq 100); do kill -0 "$vpid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$vpid" 2>/dev/null; then bad "closing the window did not quit"; else
  wait "$vpid"; rc=$?; vpid=""
  [ "$rc" = 0 ] && [ -s c.json ] && ok "closing the window quit cleanly" || bad "window close exit $rc"
fi
# --- Your own character (issue 10): Blender's own metarig, skinned by Blender, loaded from the
# Files panel as a person does (open the panel, scroll to it, type the file, press the button),
# then drawn where engine's retargeting puts its bones.
if command -v blender >/dev/null &&
   blender -b --factory-startup --python-exit-code 1 --python "$src/tests/retarget/make_rig.py" -- rig.glb >log_rig 2>&1; then
  "$viewer" --no-autosave --path preset:line --dump-state s.json >log_ch 2>&1 &
  vpid=$!
  wid=$(timeout 20 xdotool search --sync --name '^Stride$' | head -1)
  xdotool windowfocus --sync "$wid" 2>/dev/null
  sleep 2
  xdotool mousemove --window "$wid" 200 400
  for _ in $(seq 30); do xdotool click 5; done  # scroll the panel to its end
  sleep 0.5
  dump
  read -r x y < <(python3 "$here/project.py" s.json widget header:Files)
  xdotool mousemove --window "$wid" "$x" "$y" click 1
  sleep 0.3
  for _ in $(seq 30); do xdotool click 5; done  # and again, with the panel open
  sleep 0.5
  dump
  read -r x y < <(python3 "$here/project.py" s.json widget character_file)
  xdotool mousemove --window "$wid" "$x" "$y" click 1
  sleep 0.2
  xdotool type --delay 20 "$tmp/rig.glb"
  sleep 0.2
  read -r x y < <(python3 "$here/project.py" s.json widget load_character)
  xdotool mousemove --window "$wid" "$x" "$y" click 1
  sleep 1.5
  dump
  said=$(q '[m for m in s["log"] if m.startswith("walking")][-1:]')
  if [ "$(q 's["character"] and s["character"]["mapped"]')" = 23 ] && echo "$said" | grep -q "rig.glb"; then
    ok "Files > Load character: $said"
  else bad "load character from the Files panel: $(q 's["log"][-4:]')"; fi
  # Walk for a second and look: the rig's mesh around its retargeted bones.
  sleep 1
  dump
  "$check" pose s.json s.json.png && ok "the character's mesh around its bones as engine retargets them" || bad "character pose check"
  cp s.json.png character.png
  kill "$vpid" 2>/dev/null; wait "$vpid" 2>/dev/null; vpid=""
else bad "Blender could not build the test rig"; tail -5 log_rig; fi
# --- Issue 12, what a first hour looked for: F2 without --dump-state (a default file, named in
# the status line), camera keys, frame steps, Shift+click inserting a point on the path, and the
# mocap clip walking beside the walker.
mkdir -p first && cd first
clip_args=()
clip=$src/../shared/mocap/cmu/07_05.bvh
[ -s "$clip" ] && clip_args=(--clip "$clip")
"$viewer" --no-autosave --path preset:line "${clip_args[@]}" >log_f 2>&1 &
vpid=$!
wid=$(timeout 20 xdotool search --sync --name '^Stride$' | head -1)
xdotool windowfocus --sync "$wid" 2>/dev/null
sleep 2
xdotool mousemove --window "$wid" 900 300
sleep 3   # a few steps along the line
xdotool key space  # pause
sleep 0.3
dumpf() {
  rm -f stride_state.json stride_state.json.png
  xdotool key F2
  for _ in $(seq 200); do [ -s stride_state.json ] && [ -s stride_state.json.png ] && break; sleep 0.05; done
  sleep 0.2
}
qf() { python3 -c "import json,math,sys; s=json.load(open('stride_state.json')); print($1)"; }
dumpf
if [ -s stride_state.json ] && [ -s stride_state.json.png ] && grep -q "state written to stride_state.json" log_f; then
  ok "F2 without --dump-state: $(grep -o 'state written to stride_state.json.*' log_f | tail -1)"
else bad "F2 without --dump-state"; ls; tail -3 log_f; fi
t0=$(qf 's["time"]')
xdotool key period
sleep 0.2
xdotool key period
sleep 0.4
dumpf
stepped=$(qf '"%.4f" % (s["time"] - '"$t0"')')
[ "$(qf 's["playing"]')" = False ] && python3 -c "import sys; sys.exit(0 if abs($stepped - 2/30) < 1e-4 else 1)" &&
  ok "'.' twice stepped two frames ($stepped s)" || bad "frame steps: $stepped s (wanted 0.0667)"
xdotool key 1
sleep 0.6
dumpf
side=$(qf '"%.3f" % (math.cos(s["camera"]["pitch"]) * (math.sin(s["camera"]["yaw"]) * math.cos(s["heading"]) - math.cos(s["camera"]["yaw"]) * math.sin(s["heading"])))')
python3 -c "import sys; sys.exit(0 if $side > 0.95 else 1)" && [ "$(qf 's["camera"]["follow"]')" = True ] &&
  ok "key 1: the camera looks from the walker's left ($side) and follows" || bad "side camera: $side"
xdotool key 3
sleep 0.6
dumpf
read -r x y < <(python3 "$here/project.py" stride_state.json ground 0 6.5)
xdotool mousemove --window "$wid" "$x" "$y" keydown shift click 1 keyup shift
sleep 0.5
dumpf
got=$(qf '" ".join("%.2f,%.2f" % tuple(p) for p in s["path"]["control_points"])')
python3 - "$got" <<'PY' && ok "Shift+click on the path inserted a point there ($got)" || bad "insert point: $got"
import sys
pts = [tuple(map(float, p.split(","))) for p in sys.argv[1].split()]
sys.exit(0 if len(pts) == 3 and abs(pts[1][0]) < 0.05 and abs(pts[1][1] - 6.5) < 0.15 else 1)
PY
if [ ${#clip_args[@]} -gt 0 ]; then
  gap=$(qf '"%.2f" % math.hypot(s["clip"]["root"][0] - s["joints"][0][0] - s["clip"]["offset"] * math.cos(s["heading"]), s["clip"]["root"][2] - s["joints"][0][2] + s["clip"]["offset"] * math.sin(s["heading"]))')
  python3 -c "import sys; sys.exit(0 if $gap < 0.4 else 1)" && [ "$(qf 's["footprints"] > 2')" = True ] &&
    ok "the clip walks beside the walker ($gap m from its place), footprints drawn ($(qf 's["footprints"]'))" || bad "clip beside the walker: $gap m"
fi
# Display > Screenshot and Record frames (the panel scrolled to them, as a person would).
xdotool mousemove --window "$wid" 200 400
for _ in $(seq 30); do xdotool click 5; done
sleep 0.4
dumpf
read -r x y < <(python3 "$here/project.py" stride_state.json widget header:Display)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.3
for _ in $(seq 30); do xdotool click 5; done
sleep 0.4
dumpf
read -r x y < <(python3 "$here/project.py" stride_state.json widget screenshot)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.5
read -r x y < <(python3 "$here/project.py" stride_state.json widget record)
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 1
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 0.5
frames=$(ls stride_frames 2>/dev/null | wc -l)
[ -s stride_screenshot_1.png ] && [ "$frames" -ge 3 ] && [ -s stride_frames/frame_00000.png ] &&
  ok "Display > Screenshot wrote stride_screenshot_1.png; Record frames wrote $frames frames" ||
  bad "screenshot / record from the UI: $(ls)"
kill "$vpid" 2>/dev/null; wait "$vpid" 2>/dev/null; vpid=""
cd "$tmp"
# The screenshot for the README.
[ -n "${STRIDE_SCREENSHOT_OUT:-}" ] && cp "$tmp/screenshot.png" "$STRIDE_SCREENSHOT_OUT"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
