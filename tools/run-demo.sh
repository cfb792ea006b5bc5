#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The README's main job: installs dependencies, builds, starts one mock device and calibd,
# runs a complete automated 12-pose m9 calibration through the mock rig with write-back,
# and prints the result next to the mock's true parameters. Leaves nothing running.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target calibd calibctl mock_device >/dev/null
bin=build/release

work=$(mktemp -d -t calibd-demo.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

echo "== starting mock_device (seed 7) in $work"
"$bin/mock_device/mock_device" --pty "$work/imu0" --rig "$work/rig.sock" --seed 7 \
  --flash "$work/flash.bin" --truth-out "$work/truth.json" &
pids+=($!)
for _ in $(seq 50); do [ -e "$work/imu0" ] && [ -e "$work/truth.json" ] && break; sleep 0.1; done
[ -e "$work/truth.json" ] || { echo "mock_device did not start" >&2; exit 1; }

echo "== starting calibd"
"$bin/daemon/calibd" --socket "$work/calibd.sock" --db "$work/calibd.db" \
  --device "$work/imu0" --no-discover --log-level warn &
pids+=($!)
for _ in $(seq 50); do [ -S "$work/calibd.sock" ] && break; sleep 0.1; done
[ -S "$work/calibd.sock" ] || { echo "calibd did not start" >&2; exit 1; }

ctl=("$bin/tools/calibctl" --socket "$work/calibd.sock")
serial=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["serial"])' "$work/truth.json")
for _ in $(seq 50); do "${ctl[@]}" devices --json | grep -q "$serial" && break; sleep 0.1; done

echo "== calibrating $serial: 12-pose plan, m9, autocal, automated rig, write-back"
"${ctl[@]}" calibrate "$serial" --plan 12 --model m9 --method autocal \
  --rig "unix:$work/rig.sock" --write --yes --json > "$work/result.json"

"${ctl[@]}" device-info "$serial" --json > "$work/device.json"
python3 tools/demo_report.py "$work/result.json" "$work/device.json" "$work/truth.json"
