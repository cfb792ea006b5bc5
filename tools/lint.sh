#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Lint: licence lines, formatting and clang-tidy over the project's own sources.
# Usage: tools/lint.sh [--tidy | --tidy-only | --tidy-errors] [BUILD_DIR]  (BUILD_DIR holds
#                          compile_commands.json of a finished build; default build/default)
#        tools/lint.sh --fix                              (rewrites the formatting in place)
# Default: SPDX lines and clang-format-16. --tidy adds clang-tidy-16 over the project's own translation
# units (not the tests) with the checks of .clang-tidy; --tidy-only runs clang-tidy alone. The checks
# listed in WarningsAsErrors there are the ones the code passes: a finding of one of them fails the
# lint, the others are reported as warnings. --tidy-errors (CI) runs clang-tidy alone with only those
# error checks: the warning-only ones decide nothing, and they are the costly ones (the dataflow
# checks took over 400 CPU-s on one calibctl batch that the error checks finish in 17 CPU-s).
# CI runs the format part and --tidy-errors.
set -euo pipefail
cd "$(dirname "$0")/.."
fix=0
tidy=0
build=build/default
for arg in "$@"; do
  case "$arg" in
    --fix) fix=1 ;;
    --tidy) tidy=1 ;;
    --tidy-only) tidy=2 ;;
    --tidy-errors) tidy=3 ;;
    *) build=$arg ;;
  esac
done

mapfile -t sources < <(git ls-files '*.c' '*.h' '*.cpp' '*.hpp' | grep -v '^tests/fixtures/')
status=0

check_spdx() {
  local missing=() f
  for f in "${sources[@]}" $(git ls-files '*.py' '*.sh' 'CMakeLists.txt' '*/CMakeLists.txt' '*.cmake' '.ci/run'); do
    head -n 3 "$f" | grep -q 'SPDX-License-Identifier:' || missing+=("$f")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    printf 'lint: no SPDX-License-Identifier line in the first 3 lines of %s\n' "${missing[@]}" >&2
    status=1
  fi
}

check_format() {
  local log
  log=$(mktemp)
  if ! clang-format-16 --dry-run --Werror "${sources[@]}" 2>"$log"; then
    head -n 40 "$log" >&2
    echo "lint: formatting differs from .clang-format in $(grep -c 'error:' "$log") places; run tools/lint.sh --fix" >&2
    status=1
  fi
}

check_tidy() {
  [ -f "$build/compile_commands.json" ] || { echo "lint: $build/compile_commands.json missing; configure first" >&2; exit 1; }
  local log start errors warnings units
  log=$build/clang-tidy.log  # kept: the full findings, for cleaning the checks not yet clean
  start=$(date +%s)
  # The project's own translation units, not the tests or benchmarks: in a unity build (the
  # presets) the batch files CMake writes under BUILD/<dir>/CMakeFiles/*/Unity/, otherwise the
  # sources themselves. Diagnostics in the sources a batch includes are kept by -header-filter.
  local own='(common|proto|drivers|daemon|mock_device|tools)/' absbuild files
  absbuild=$(realpath "$build")
  files="^($PWD/$own|$absbuild/$own)"
  units=$(python3 -c 'import json, re, sys
print(sum(1 for e in json.load(open(sys.argv[1])) if re.match(sys.argv[2], e["file"])))' \
    "$build/compile_commands.json" "$files")
  # run-clang-tidy's exit status also reflects plain warnings; the errors decide.
  # The compile database is g++'s: clang-16 needs C++23 spelled c++2b and the __cpp_concepts value
  # libstdc++ 12's <expected> wants (cmake/CalibCommon.cmake); without them every unit fails to parse.
  # The static analyzer looks only at functions of a unit's main file, which in a unity batch
  # holds none: on a unity database it is left out (and said); configure a tree with
  # -DCMAKE_UNITY_BUILD=OFF to run it.
  local left_out=()
  if grep -q '/Unity/unity_' "$build/compile_commands.json"; then
    left_out+=('clang-analyzer-*')
    echo "lint: unity build: clang-analyzer-* left out (it needs -DCMAKE_UNITY_BUILD=OFF)"
  fi
  if [ $tidy -eq 3 ]; then
    # The checks WarningsAsErrors excludes (its `-name` lines) are left out altogether.
    mapfile -t -O ${#left_out[@]} left_out < <(sed -n '/^WarningsAsErrors:/,/^[A-Za-z]/s/^ *-\([a-z0-9*.-]*\),\{0,1\}$/\1/p' .clang-tidy)
    echo "lint: error checks only (the checks WarningsAsErrors excludes are left out)"
  fi
  local analyzer=()
  [ ${#left_out[@]} -eq 0 ] || analyzer=("-checks=$(printf -- '-%s,' "${left_out[@]}" | sed 's/,$//')")
  # C units (the firmware's store and record) get no C++ flags.
  run-clang-tidy-16 -quiet -p "$build" -j "$(nproc)" "${analyzer[@]}" -header-filter="$own" -extra-arg=-std=c++2b \
    -extra-arg=-D__cpp_concepts=202002L -extra-arg=-Wno-macro-redefined \
    "$files.*\.(cpp|cxx)$" >"$log" 2>&1 || true
  run-clang-tidy-16 -quiet -p "$build" -j "$(nproc)" "${analyzer[@]}" -header-filter="$own" "$files.*\.c$" \
    >>"$log" 2>&1 || true
  errors=$(grep -E '^[^ ]+:[0-9]+:[0-9]+: error:' "$log" | sort -u || true)
  warnings=$(grep -E '^[^ ]+:[0-9]+:[0-9]+: warning:' "$log" | sort -u | wc -l || true)
  echo "lint: clang-tidy over $units translation units in $(($(date +%s) - start)) s:" \
    "$(printf '%s' "$errors" | grep -c . || true) errors, $warnings warnings (all in $log)"
  # Distinct findings per check, most first.
  grep -E '^[^ ]+:[0-9]+:[0-9]+: (warning|error):' "$log" | sort -u | sed -n 's/.*\[\([a-zA-Z0-9.,-]*\)\]$/\1/p' |
    sort | uniq -c | sort -rn | sed 's/^/lint:   /' || true
  if [ -n "$errors" ]; then
    printf '%s\n' "$errors" | head -n 60 >&2
    echo "lint: clang-tidy found problems of checks the code passes (WarningsAsErrors in .clang-tidy)" >&2
    status=1
  fi
}

if [ $fix -eq 1 ]; then
  check_spdx
  clang-format-16 -i "${sources[@]}"
  exit $status
fi
[ $tidy -ge 2 ] || { check_spdx; check_format; }
[ $tidy -eq 0 ] || check_tidy
exit $status
