#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer harnesses (clang-16, ASan+UBSan, build/fuzz, only the harness targets)
# and runs each one, CALIB_FUZZ_JOBS at a time (default: one per core), for SECONDS (default 20) from its seed
# corpus in tests/fuzz/corpus/<harness>/. Fails on any crash, leak, timeout or OOM; the input
# that failed is kept as build/fuzz/artifacts/<harness>-crash-… (add it to the corpus and a
# regression test to the unit suite once fixed). New inputs go to build/fuzz/corpus/, never
# into the repository. docs/testing.md §fuzzing.
# Usage: tools/fuzz.sh [SECONDS] [HARNESS...]     e.g. tools/fuzz.sh 10 fuzz_csv fuzz_varlink
# Environment: CALIB_FUZZ_RUNS=N also stops each harness after N inputs (whichever comes first);
#              CALIB_FUZZ_BUILD=DIR builds in DIR instead of build/fuzz;
#              CALIB_FUZZ_BUILD_ONLY=1 builds the harnesses and runs none (CI builds them ahead).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
[ $# -gt 0 ] && shift
build=${CALIB_FUZZ_BUILD:-build/fuzz}
harnesses=("$@")
if [ ${#harnesses[@]} -eq 0 ]; then
  harnesses=(fuzz_wire fuzz_cal_record fuzz_mavlink fuzz_ximu3 fuzz_witmotion fuzz_text_stream fuzz_varlink
    fuzz_csv fuzz_options)
fi
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCALIB_BUILD_FUZZ=ON -DCALIB_BUILD_BENCH=OFF -DCMAKE_UNITY_BUILD=ON \
  -DCMAKE_C_COMPILER=clang-16 -DCMAKE_CXX_COMPILER=clang++-16 >/dev/null
cmake --build "$build" -j "$(nproc)" --target "${harnesses[@]}"
[ "${CALIB_FUZZ_BUILD_ONLY:-0}" = 0 ] || exit 0

limit=(-max_total_time="$seconds")
if [ "${CALIB_FUZZ_RUNS:-0}" -gt 0 ]; then limit+=(-runs="$CALIB_FUZZ_RUNS"); fi
mkdir -p "$build/artifacts" "$build/logs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# One harness: runs it, prints one line, returns its status.
run_one() {
  local h=$1 exe=$build/tests/fuzz/$1 work=$build/corpus/$1 seeds=tests/fuzz/corpus/$1 log=$build/logs/$1.log
  local start status runs
  mkdir -p "$work"
  [ -d "$seeds" ] || seeds=$work
  start=$(date +%s)
  if "$exe" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$h-" "$work" "$seeds" >"$log" 2>&1; then
    status=ok
  else
    status=FAILED
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  printf '%-18s %-6s %10s execs %5d s  (%s)\n' "$h" "$status" "${runs:-?}" $(($(date +%s) - start)) "$log"
  [ "$status" = ok ]
}

jobs=${CALIB_FUZZ_JOBS:-$(nproc)}
rm -f "$build/logs/"*.status
for h in "${harnesses[@]}"; do
  (run_one "$h" && echo ok >"$build/logs/$h.status" || echo failed >"$build/logs/$h.status") &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 0.2; done
done
wait
failed=()
for h in "${harnesses[@]}"; do
  [ "$(cat "$build/logs/$h.status" 2>/dev/null)" = ok ] || failed+=("$h")
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (see the logs above and $build/artifacts/)" >&2
  for h in "${failed[@]}"; do grep -m 5 -E 'ERROR|SUMMARY|Test unit written' "$build/logs/$h.log" >&2 || true; done
  exit 1
fi
echo "fuzz: all ${#harnesses[@]} harnesses passed"
