#!/bin/sh
# SPDX-License-Identifier: MIT
# Measures a rig-driven session's wall time against the still and move time its plan
# requires: starts mock_device (pty + rig socket) and calibd in a temp dir, runs
# `calibctl calibrate --rig ... --json`, and prints wall_s, the commanded rig move time,
# poses × (still_s + collect_s) and their ratio.
# Usage: tools/examples/rig_walltime.sh BUILD_DIR [PLAN] [COLLECT_S] [extra calibctl args...]
set -eu
B=${1:?build dir}; PLAN=${2:-12}; COLLECT=${3:-2.0}; shift $(( $# < 3 ? $# : 3 ))
STILL_S=0.5   # calibd's default still_s (thresholds)
D=$(mktemp -d /tmp/calibd-walltime-XXXXXX)
cleanup() { kill "$DPID" "$MPID" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$D"; }
"$B/mock_device/mock_device" --pty "$D/imu0" --rig "$D/rig.sock" --seed 7 --flash "$D/flash.bin" >"$D/mock.log" 2>&1 &
MPID=$!
DPID=
trap cleanup EXIT
for _ in $(seq 100); do [ -e "$D/imu0" ] && [ -S "$D/rig.sock" ] && break; sleep 0.05; done
"$B/daemon/calibd" --socket "$D/run/calibd.sock" --db "$D/calibd.db" --device "$D/imu0" --no-discover --log-level warn >"$D/calibd.log" 2>&1 &
DPID=$!
for _ in $(seq 200); do
  "$B/tools/calibctl" devices --json --socket "$D/run/calibd.sock" 2>/dev/null | grep -q '"id"' && break; sleep 0.05
done
DEV=$("$B/tools/calibctl" devices --json --socket "$D/run/calibd.sock" | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["id"])')
"$B/tools/calibctl" calibrate "$DEV" --plan "$PLAN" --collect-s "$COLLECT" --rig "unix:$D/rig.sock" \
  --socket "$D/run/calibd.sock" --json "$@" >"$D/out.json"
python3 - "$D/out.json" "$STILL_S" "$COLLECT" <<'PY'
import json, sys
out = json.load(open(sys.argv[1])); still, collect = float(sys.argv[2]), float(sys.argv[3])
poses = len(out["devices"][0]["result"]["poses"])
required = out["rig_commanded_move_s"] + poses * (still + collect)
print("poses %d  wall_s %.2f  rig moves %d: commanded %.2f s, measured to settled %.2f s" % (
    poses, out["wall_s"], out["rig_moves"], out["rig_commanded_move_s"], out["rig_move_s"]))
print("required = moves + poses*(still_s+collect_s) = %.2f s   ratio wall/required = %.3f" % (
    required, out["wall_s"] / required))
tight = out["rig_commanded_move_s"] + poses * collect
print("stricter: moves + poses*collect_s = %.2f s   ratio = %.3f" % (tight, out["wall_s"] / tight))
PY
