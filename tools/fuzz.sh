#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer harnesses (clang-16, ASan+UBSan, build/fuzz, only the harness targets)
# and runs each one, CALIB_FUZZ_JOBS at a time (default: one per core), for SECONDS (default 20) from its seed
# corpus in tests/fuzz/corpus/<harness>/, with tests/fuzz/dict/<harness>.dict when there is one.
# Fails on any crash, leak, timeout or OOM; the input
# that failed is kept as build/fuzz/artifacts/<harness>-crash-… (add it to the corpus and a
# regression test to the unit suite once fixed). New inputs go to build/fuzz/corpus/, never
# into the repository. docs/testing.md §fuzzing.
# Usage: tools/fuzz.sh [--runs N] [SECONDS] [HARNESS...]     e.g. tools/fuzz.sh 10 fuzz_csv fuzz_varlink
#   --runs N   the long run: each harness stops after N inputs (1e7 is accepted), with no time
#              limit unless SECONDS is given, at nice 19 so that it takes only spare CPU.
# Environment: CALIB_FUZZ_RUNS=N also stops each harness after N inputs (whichever comes first);
#              CALIB_FUZZ_BUILD=DIR builds in DIR instead of build/fuzz;
#              CALIB_FUZZ_BUILD_ONLY=1 builds the harnesses and runs none (CI builds them ahead);
#              CALIB_FUZZ_NICE=N runs the harnesses at that niceness (default 0, 19 with --runs);
#              CALIB_FUZZ_TIMEOUT=S is the time one input may take (default 10 s, 300 s with --runs);
#              CALIB_FUZZ_OWN_SESSION=1 nices the harnesses' own session too (see below).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${CALIB_FUZZ_RUNS:-0}
seconds=20
niceness=${CALIB_FUZZ_NICE:-0}
timeout=${CALIB_FUZZ_TIMEOUT:-10}
if [ "${1:-}" = --runs ]; then
  runs=$(printf '%.0f' "$2")
  seconds=0
  niceness=${CALIB_FUZZ_NICE:-19}
  # libFuzzer's timeout is wall time, and at nice 19 on a busy machine a harness can wait
  # more than 10 s for a core: the long run only reports inputs that hang.
  timeout=${CALIB_FUZZ_TIMEOUT:-300}
  shift 2
fi
if [[ "${1:-}" =~ ^[0-9]+$ ]]; then
  seconds=$1
  shift
fi
build=${CALIB_FUZZ_BUILD:-build/fuzz}
harnesses=("$@")
if [ ${#harnesses[@]} -eq 0 ]; then
  harnesses=(fuzz_wire fuzz_cal_record fuzz_mavlink fuzz_ximu3 fuzz_witmotion fuzz_text_stream fuzz_varlink
    fuzz_csv fuzz_options)
fi
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
if [ -z "${CALIB_FUZZ_SESSION:-}" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCALIB_BUILD_FUZZ=ON -DCALIB_BUILD_BENCH=OFF -DCMAKE_UNITY_BUILD=ON \
    -DCMAKE_C_COMPILER=clang-16 -DCMAKE_CXX_COMPILER=clang++-16 >/dev/null
  cmake --build "$build" -j "$(nproc)" --target "${harnesses[@]}"
fi
[ "${CALIB_FUZZ_BUILD_ONLY:-0}" = 0 ] || exit 0
# With the scheduler's autogroups (sched_autogroup, on in most distributions' kernels) a nice
# value ranks a process only inside its own session: the harnesses yield to the caller's other
# work, and the session as a whole keeps its fair share. CALIB_FUZZ_OWN_SESSION=1 runs them (not
# their build) in a session of their own, niced as a whole, so they yield to every other session.
if [ "${CALIB_FUZZ_OWN_SESSION:-0}" = 1 ] && [ -z "${CALIB_FUZZ_SESSION:-}" ] && [ -w /proc/self/autogroup ]; then
  CALIB_FUZZ_SESSION=1 CALIB_FUZZ_NICE=$niceness CALIB_FUZZ_RUNS=$runs CALIB_FUZZ_TIMEOUT=$timeout exec setsid -w bash "$0" "$seconds" "$@"
fi
[ -n "${CALIB_FUZZ_SESSION:-}" ] && echo "$niceness" >/proc/self/autogroup 2>/dev/null || true

limit=(-max_total_time="$seconds")
if [ "$runs" -gt 0 ]; then limit+=(-runs="$runs"); fi
mkdir -p "$build/artifacts" "$build/logs"
# A 16 MB quarantine instead of ASan's 256 MB: freed memory is still poisoned for far longer
# than one input lives, and the harnesses no longer fault in fresh pages for every input
# (fuzz_varlink: 1.45x the inputs per CPU-second, 96 MB instead of 520 MB resident).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:quarantine_size_mb=16}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# One harness: runs it, prints one line, returns its status.
run_one() {
  local h=$1 exe=$build/tests/fuzz/$1 work=$build/corpus/$1 seeds=tests/fuzz/corpus/$1 log=$build/logs/$1.log
  local start status executed dict=()
  mkdir -p "$work"
  [ -d "$seeds" ] || seeds=$work
  [ -f "tests/fuzz/dict/$h.dict" ] && dict=(-dict="tests/fuzz/dict/$h.dict")
  start=$(date +%s)
  if nice -n "$niceness" "$exe" "${limit[@]}" "${dict[@]}" -timeout="$timeout" -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$h-" "$work" "$seeds" >"$log" 2>&1; then
    status=ok
  else
    status=FAILED
  fi
  local elapsed=$(($(date +%s) - start))
  executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  printf '%-18s %-6s %10s execs %6d s %8s exec/s  (%s)\n' "$h" "$status" "${executed:-?}" "$elapsed" \
    "$(( ${executed:-0} / (elapsed > 0 ? elapsed : 1) ))" "$log"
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
