#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Lint: licence lines, formatting and clang-tidy over the project's own sources.
# Usage: tools/lint.sh [--tidy] [BUILD_DIR]  (BUILD_DIR holds compile_commands.json; default build/default)
#        tools/lint.sh --fix                  (rewrites the formatting in place instead of checking it)
# Always: SPDX lines and clang-format-16. With --tidy also clang-tidy-16 over the project's own
# translation units with the checks of .clang-tidy. CI runs the default (no --tidy): a full
# clang-tidy pass took over 8 minutes on the 2-core CI machine class, more than its budget allows.
set -euo pipefail
cd "$(dirname "$0")/.."
fix=0
tidy=0
build=build/default
for arg in "$@"; do
  case "$arg" in
    --fix) fix=1 ;;
    --tidy) tidy=1 ;;
    *) build=$arg ;;
  esac
done

mapfile -t sources < <(git ls-files '*.c' '*.h' '*.cpp' '*.hpp' | grep -v '^tests/fixtures/')
status=0

missing_spdx=()
for f in "${sources[@]}" $(git ls-files '*.py' '*.sh' 'CMakeLists.txt' '*/CMakeLists.txt' '*.cmake' '.ci/run'); do
  head -n 3 "$f" | grep -q 'SPDX-License-Identifier:' || missing_spdx+=("$f")
done
if [ ${#missing_spdx[@]} -gt 0 ]; then
  printf 'lint: no SPDX-License-Identifier line in the first 3 lines of %s\n' "${missing_spdx[@]}" >&2
  status=1
fi

if [ $fix -eq 1 ]; then
  clang-format-16 -i "${sources[@]}"
  exit $status
fi
if ! clang-format-16 --dry-run --Werror "${sources[@]}" 2>/tmp/calib-lint-format.$$; then
  head -n 40 /tmp/calib-lint-format.$$ >&2
  echo "lint: formatting differs from .clang-format in $(grep -c 'error:' /tmp/calib-lint-format.$$) places; run tools/lint.sh --fix" >&2
  status=1
fi
rm -f /tmp/calib-lint-format.$$

[ $tidy -eq 1 ] || exit $status
[ -f "$build/compile_commands.json" ] || { echo "lint: $build/compile_commands.json missing; build first" >&2; exit 1; }
mapfile -t tidy_units < <(printf '%s\n' "${sources[@]}" | grep -E '\.(c|cpp)$' | grep -v '^tests/')
if ! run-clang-tidy-16 -quiet -p "$build" -j "$(nproc)" "${tidy_units[@]/#/$PWD/}" >/tmp/calib-lint-tidy.$$ 2>&1; then
  grep -E 'error:|warning:' /tmp/calib-lint-tidy.$$ | sort -u | head -n 60 >&2
  echo "lint: clang-tidy found problems" >&2
  status=1
fi
rm -f /tmp/calib-lint-tidy.$$
exit $status
