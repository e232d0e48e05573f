#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) and runs each for a given time or number of
# inputs, seeded from tests/fuzz/corpus/<reader>; new inputs go to build-fuzz/corpus/<reader>,
# findings to build-fuzz/findings/<target>/. Prints executions, coverage and findings per target.
# Usage: scripts/fuzz.sh [--runs N] [--jobs J] [SECONDS_PER_TARGET] [TARGET...]
#   SECONDS_PER_TARGET  default 60; with --runs N a target stops at N inputs or the time
#   TARGET              bvh path model pack csv jointmap character (default: all)
#   --jobs J            targets run J at a time (default 1)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$here/build-fuzz
runs=-1
jobs=1
while [[ $# -gt 0 && $1 == --* ]]; do
  case $1 in
    --runs) runs=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    *) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
seconds=${1:-60}
shift || true
targets=("$@")
[[ ${#targets[@]} -eq 0 ]] && targets=(bvh path model pack csv jointmap character)
command -v clang++ >/dev/null || { echo "fuzz.sh: needs clang (apt-get install clang)" >&2; exit 2; }
cmake -S "$here" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
  -DSTRIDE_BUILD_FUZZERS=ON -DSTRIDE_BUILD_VIEWER=OFF -DSTRIDE_BUILD_SLICOT_CHECK=OFF \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined" >/dev/null
cmake --build "$build" -j"$(nproc)" --target $(printf '%s_fuzzer ' "${targets[@]}") >/dev/null
run_one() {
  local t=$1 log=$build/findings/$1/log.txt
  mkdir -p "$build/corpus/$t" "$build/findings/$t"
  # -max_len: the seeds' largest (the model seed is a whole model file).
  local max_len
  max_len=$(find "$here/tests/fuzz/corpus/$t" -type f -printf '%s\n' | sort -n | tail -1)
  max_len=$(( max_len > 4096 ? max_len + max_len / 4 : 4096 ))
  set +e
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    "$build/tests/${t}_fuzzer" -max_total_time="$seconds" -runs="$runs" -max_len="$max_len" \
    -timeout=20 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix="$build/findings/$t/" "$build/corpus/$t" "$here/tests/fuzz/corpus/$t" >"$log" 2>&1
  local rc=$?
  set -e
  local execs cov ft crashes
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  crashes=$(find "$build/findings/$t" -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' | wc -l)
  printf '%-6s %12s execs  cov %-6s ft %-7s findings %s  (exit %s, log %s)\n' \
    "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$crashes" "$rc" "$log"
  [[ $rc -eq 0 && $crashes -eq 0 ]]
}
status=0
pids=()
for t in "${targets[@]}"; do
  run_one "$t" &
  pids+=($!)
  if [[ ${#pids[@]} -ge $jobs ]]; then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
