#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer harnesses (clang-16, ASan+UBSan, build/fuzz, only the harness targets)
# and runs each one, one after another on one core, for SECONDS (default 20) from its seed
# corpus in tests/fuzz/corpus/<harness>/. Fails on any crash, leak, timeout or OOM; the input
# that failed is kept as build/fuzz/artifacts/<harness>-crash-… (add it to the corpus and a
# regression test to the unit suite once fixed). New inputs go to build/fuzz/corpus/, never
# into the repository. docs/testing.md §fuzzing.
# Usage: tools/fuzz.sh [SECONDS] [HARNESS...]     e.g. tools/fuzz.sh 10 fuzz_csv fuzz_varlink
# Environment: CALIB_FUZZ_RUNS=N also stops each harness after N inputs (whichever comes first);
#              CALIB_FUZZ_BUILD=DIR builds in DIR instead of build/fuzz.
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
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCALIB_BUILD_FUZZ=ON -DCALIB_BUILD_BENCH=OFF \
  -DCMAKE_C_COMPILER=clang-16 -DCMAKE_CXX_COMPILER=clang++-16 >/dev/null
cmake --build "$build" -j "$(nproc)" --target "${harnesses[@]}"

limit=(-max_total_time="$seconds")
if [ "${CALIB_FUZZ_RUNS:-0}" -gt 0 ]; then limit+=(-runs="$CALIB_FUZZ_RUNS"); fi
mkdir -p "$build/artifacts" "$build/logs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
for h in "${harnesses[@]}"; do
  exe=$build/tests/fuzz/$h
  work=$build/corpus/$h
  mkdir -p "$work"
  seeds=tests/fuzz/corpus/$h
  [ -d "$seeds" ] || seeds=$work
  log=$build/logs/$h.log
  start=$(date +%s)
  if "$exe" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$h-" "$work" "$seeds" >"$log" 2>&1; then
    status=ok
  else
    status=FAILED
    failed+=("$h")
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  printf '%-18s %-6s %10s execs %5d s  (%s)\n' "$h" "$status" "${runs:-?}" $(($(date +%s) - start)) "$log"
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (see the logs above and $build/artifacts/)" >&2
  for h in "${failed[@]}"; do grep -m 5 -E 'ERROR|SUMMARY|Test unit written' "$build/logs/$h.log" >&2 || true; done
  exit 1
fi
echo "fuzz: all ${#harnesses[@]} harnesses passed"
