#!/usr/bin/env bash
# End-to-end tests of the `stride` command line: sysid on CSV data, bad input, eval --json.
# usage: cli_test.sh STRIDE_BINARY SOURCE_DIR
set -u
stride=$1
src=$2
mocap=${STRIDE_MOCAP:-$src/../shared/mocap/cmu}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0
fail=0
check() {  # check NAME COMMAND...: the command must succeed
  local name=$1; shift
  if "$@" >"$tmp/out" 2>"$tmp/err"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: $name"; cat "$tmp/err"; fi
}
refuse() {  # refuse NAME PATTERN COMMAND...: must exit non-zero with PATTERN on stderr
  local name=$1 pattern=$2; shift 2
  if "$@" >"$tmp/out" 2>"$tmp/err"; then fail=$((fail + 1)); echo "FAIL: $name (exit 0)";
  elif grep -q -- "$pattern" "$tmp/err"; then pass=$((pass + 1));
  else fail=$((fail + 1)); echo "FAIL: $name: stderr lacks '$pattern'"; cat "$tmp/err"; fi
}

# A known second-order system, two experiments, written by python3.
python3 - "$tmp" <<'PY'
import math, random, sys
random.seed(1)
for k in range(2):
    x = [0.5 * k, -0.3]
    with open(f"{sys.argv[1]}/exp{k}.csv", "w") as f:
        f.write("u1,y1\n")
        for t in range(400):
            u = random.gauss(0, 1)
            y = x[0] + 0.5 * u
            f.write(f"{u},{y}\n")
            x = [0.9 * x[0] + 0.2 * x[1] + u, -0.2 * x[0] + 0.7 * x[1]]
PY
check "sysid json" "$stride" sysid --order 2 --alpha 6 --json "$tmp/exp0.csv" "$tmp/exp1.csv"
cp "$tmp/out" "$tmp/sysid.json"
check "sysid result" python3 - "$tmp/sysid.json" <<'PY'
import cmath, json, sys
j = json.load(open(sys.argv[1]))
a = j["A"]; tr = a[0][0] + a[1][1]; det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
ev = sorted([(tr + s * cmath.sqrt(tr * tr - 4 * det)) / 2 for s in (1, -1)], key=lambda z: z.real)
true = sorted([(1.6 + s * cmath.sqrt(1.6 ** 2 - 4 * (0.63 + 0.04))) / 2 for s in (1, -1)], key=lambda z: z.real)
# Noise-free data makes the Gram matrix rank-deficient; its Cholesky compression (with a tiny
# ridge) then limits agreement to ~2e-5 (measured), so 1e-4 is the bound.
assert all(abs(x - y) < 1e-4 for x, y in zip(ev, true)), (ev, true)
assert abs(j["D"][0][0] - 0.5) < 1e-4, j["D"]
assert len(j["fit"]) == 2 and min(j["fit"]) > 99.5, j["fit"]
assert len(j["B"]) == 2 and len(j["B"][0]) == 1
PY
# Autonomous: no u column.
python3 -c "
import math
with open('$tmp/osc.csv','w') as f:
    f.write('y1,y2\n')
    for t in range(300): f.write(f'{math.sin(0.3*t)},{math.cos(0.3*t)+0.2*math.sin(0.6*t)}\n')"
check "sysid autonomous" "$stride" sysid --order 4 --alpha 8 --json "$tmp/osc.csv"
cp "$tmp/out" "$tmp/osc.json"
check "autonomous B has zero columns" python3 -c "
import json; j=json.load(open('$tmp/osc.json')); assert len(j['B'])==4 and j['B'][0]==[] and j['D'][0]==[], j['B']"
# Bad inputs.
printf 'u1,z1\n1,2\n' > "$tmp/bad_col.csv"
refuse "bad column" "bad_col.csv:1: column 2 'z1'" "$stride" sysid --order 1 --alpha 2 "$tmp/bad_col.csv"
printf 'u1,y1\n1,2\n3\n' > "$tmp/short.csv"
refuse "short row" "short.csv:3: expected 2 values" "$stride" sysid --order 1 --alpha 2 "$tmp/short.csv"
printf 'u1,y1\n1,abc\n' > "$tmp/nan.csv"
refuse "non-number" "nan.csv:2: column 'y1'" "$stride" sysid --order 1 --alpha 2 "$tmp/nan.csv"
refuse "order too high" "outside" "$stride" sysid --order 50 --alpha 6 "$tmp/exp0.csv"
refuse "missing args" "required" "$stride" sysid "$tmp/exp0.csv"
refuse "unknown command" "unknown command" "$stride" frobnicate
refuse "fit without out" "--out is required" "$stride" fit x.bvh
refuse "bad order name" "--order: expects NAME=N" "$stride" fit x.bvh --out m.json --order foot=3
refuse "ridge out of range" "--bd-ridge: expects R or NAME=R with R in \[0, 1)" "$stride" fit x.bvh \
  --out m.json --bd-ridge 1.5
refuse "slow margin out of range" "--slow-margin: expects a number in \[0, 10\], got '-1'" \
  "$stride" fit x.bvh --out m.json --slow-margin -1
refuse "ridge of no driven model" "got 'oscillator=0.1'" "$stride" fit x.bvh --out m.json \
  --bd-ridge 0.03,oscillator=0.1
printf 'HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.01\n1 2 3 4 5 6\n' > "$tmp/trunc.bvh"
refuse "truncated bvh" "trunc.bvh:11: motion is truncated" "$stride" fit "$tmp/trunc.bvh" --out "$tmp/m.json"
test ! -e "$tmp/m.json" && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: a failed fit left a file"; }
echo '{"format": "stride-walk-model", "version": 1' > "$tmp/broken.json"
refuse "corrupt model" "broken.json:2: not valid JSON" "$stride" eval --model "$tmp/broken.json" x.bvh
for c in fit eval sysid; do check "$c --help" "$stride" $c --help; done

# eval --json on real clips with the bundled model.
if [ -f "$mocap/07_01.bvh" ]; then
  check "eval json" "$stride" eval --model "$src/assets/default_model.json" --json "$mocap/07_01.bvh" "$mocap/02_01.bvh"
  cp "$tmp/out" "$tmp/eval.json"
  check "eval json schema" python3 - "$tmp/eval.json" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
names = ["sp", "left_leg", "right_leg", "spine", "left_arm", "right_arm", "oscillator"]
for n in names:
    for mode in ("measured", "cascade"):
        s = j["chains"][n][mode]
        assert set(s) == {"fit", "angle_err_deg", "fit_b0", "mean_pose_err_deg"}, s
        assert math.isfinite(s["fit"])
        if n == "oscillator":
            assert s["angle_err_deg"] is None
        else:
            assert 0 < s["angle_err_deg"] < 90 and 0 < s["mean_pose_err_deg"] < 90, s
assert [c["name"] for c in j["clips"]] == ["07_01", "02_01"]
assert set(j["clips"][0]["chains"]) == set(names)
# Per subject (every subject weighs the same) and the worst subject.
assert set(j["subjects"]) == {"07", "02"}, j["subjects"].keys()
for n in names[:-1]:
    a = j["subjects"]["07"][n]["cascade"]["angle_err_deg"]
    b = j["subjects"]["02"][n]["cascade"]["angle_err_deg"]
    assert abs(j["chains"][n]["cascade"]["angle_err_deg"] - (a + b) / 2) < 1e-9
    assert abs(j["worst"][n]["cascade"]["angle_err_deg"] - max(a, b)) < 1e-9
assert j["clips"][1]["subject"] == "02"
PY
  # stride select: the rule and its table, on three subjects (fast: a small candidate set).
  check "select" "$stride" select --quiet --candidate "" --candidate "--harmonics 0" \
    "$mocap/02_01.bvh" "$mocap/05_01.bvh" "$mocap/07_01.bvh" "$mocap/07_03.bvh"
  cp "$tmp/out" "$tmp/select.txt"
  check "select table" grep -q "rule: beat the reference on the mean and on at least 2 subjects" "$tmp/select.txt"
  # More inputs per chain on so few clips lower a fold's alpha below what a default order needs:
  # the order follows it down (it was an error, "order 8 is outside [1, 5] for alpha = 2").
  check "select, more inputs, few clips" "$stride" select --quiet --candidate "" \
    --candidate "--speed-harmonics 2 --turn-input --max-radius 0.7 --bd-ridge 0.03" \
    "$mocap/02_01.bvh" "$mocap/05_01.bvh" "$mocap/07_01.bvh" "$mocap/07_03.bvh"
  # Per-subsystem ridges: "R" sets every one (and clears their own), "NAME=R" one, in order.
  check "fit with ridges" "$stride" fit --quiet --no-held-out --out "$tmp/ridges.json" \
    --bd-ridge 0.02,left_arm=0.2 --bd-ridge spine=0.25 "$mocap/07_01.bvh" "$mocap/02_01.bvh"
  check "the model holds the ridges" python3 -c "
import json, sys
o = json.load(open('$tmp/ridges.json'))['options']
assert o['bd_ridge'] == 0.02 and o['bd_ridges'] == {'left_arm': 0.2, 'spine': 0.25}, o
assert o['slow_margin'] == 0.5 and o['subject_balance'] == 0.1, o"
  check "fit with a slow margin" "$stride" fit --quiet --no-held-out --out "$tmp/slow.json" \
    --slow-margin 0.25 "$mocap/07_01.bvh" "$mocap/02_01.bvh"
  check "the model holds the slow margin" python3 -c "
import json
o = json.load(open('$tmp/slow.json'))['options']
assert o['slow_margin'] == 0.25 and o['speed_min'] < o['speed_max'], o"
  refuse "select needs a candidate" "at least one --candidate" "$stride" select "$mocap/07_01.bvh"
  refuse "select rejects a bad candidate" "not a model option" "$stride" select --candidate "--bogus" \
    "$mocap/07_01.bvh"
elif [ "${CI:-}" = "true" ]; then
  fail=$((fail + 1)); echo "FAIL: mocap data missing at $mocap (needed under CI=true)"
else
  echo "skipping eval tests: no mocap at $mocap"
fi
# synth: the extension in any case, and --quiet prints nothing but errors.
check "synth upper-case extension" "$stride" synth --path preset:line --out "$tmp/WALK.GLB" --quiet
check "synth wrote WALK.GLB" test -s "$tmp/WALK.GLB"
check "synth --quiet is quiet" test ! -s "$tmp/out"
refuse "synth path number overflow" "big.json:1: expected numbers a double can hold" \
  bash -c "printf '{\"format\": \"stride-path\", \"version\": 1, \"points\": [{\"anchor\": [0, 0]}, {\"anchor\": [1e400, 5]}]}' > '$tmp/big.json' && '$stride' synth --path '$tmp/big.json' --out '$tmp/x.glb'"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
