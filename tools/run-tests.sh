#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The README's test command: installs dependencies, builds everything and runs the whole
# ctest suite. Usage: tools/run-tests.sh [extra ctest args]. Build dir: build/default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
jobs=$(nproc)
cmake --preset default >/dev/null
cmake --build --preset default -j "$jobs"
ctest --preset default -j "$((jobs + 1))" "$@"  # the sim tests mostly wait: one more than the cores
