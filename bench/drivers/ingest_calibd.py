#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The whole daemon's ingest cost: mock_device with N devices at R Hz and calibd on them.

Starts `mock_device --fixture N --rate R --pty DIR/imu --stats-out DIR/stats.json` and
`calibd --no-discover --device DIR/imu0 ... --device DIR/imu{N-1}`, waits until ListDevices
shows N streaming devices, lets it run T seconds and reads calibd's CPU time (utime + stime)
from /proc/PID/stat at both ends of that window. Then it reads each device's link statistics
over the varlink socket, SIGTERMs both, and compares the samples calibd received with the
mock's own samples_sent (which also counts the samples sent before the window and after the
last ListDevices, so received <= sent and the difference is what was in flight).

Usage: ingest_calibd.py --calibd PATH --mock PATH [--devices N] [--rate R] [--seconds T]
Exit status 0 when every device shows 0 sequence gaps, 0 ring overruns, 0 frames rejected.
"""
import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time


def varlink_call(path, method, parameters=None):
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(5.0)
        s.connect(path)
        s.sendall(json.dumps({"method": method, "parameters": parameters or {}}).encode() + b"\0")
        data = b""
        while not data.endswith(b"\0"):
            chunk = s.recv(65536)
            if not chunk:
                raise ConnectionError("calibd closed the connection")
            data += chunk
    return json.loads(data[:-1])


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def streaming_devices(sock):
    try:
        reply = varlink_call(sock, "io.calibd.ListDevices")
    except OSError:
        return []
    return [d for d in reply.get("parameters", {}).get("devices", []) if d.get("state") == "streaming"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibd", required=True)
    ap.add_argument("--mock", required=True)
    ap.add_argument("--devices", type=int, default=16)
    ap.add_argument("--rate", type=int, default=8000)
    ap.add_argument("--seconds", type=float, default=30.0)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="calib-ingestd-") as d:
        sock, imu = os.path.join(d, "calibd.sock"), os.path.join(d, "imu")
        stats_path = os.path.join(d, "stats.json")
        with open(os.path.join(d, "mock.log"), "w") as mlog, open(os.path.join(d, "calibd.log"), "w") as clog:
            mock = subprocess.Popen([a.mock, "--fixture", str(a.devices), "--rate", str(a.rate), "--pty", imu,
                                     "--seed", "1", "--stats-out", stats_path], stdout=mlog, stderr=mlog)
            calibd = None
            try:
                deadline = time.monotonic() + 10
                while not all(os.path.exists(f"{imu}{i}") for i in range(a.devices)):
                    if time.monotonic() > deadline:
                        sys.exit("the mock's ptys did not appear")
                    time.sleep(0.05)
                args = [a.calibd, "--socket", sock, "--db", os.path.join(d, "calibd.db"), "--no-discover",
                        "--log-level", "warn"]
                for i in range(a.devices):
                    args += ["--device", f"{imu}{i}"]
                calibd = subprocess.Popen(args, stdout=clog, stderr=clog)
                deadline = time.monotonic() + 30
                while len(streaming_devices(sock)) < a.devices:
                    if time.monotonic() > deadline or calibd.poll() is not None:
                        sys.exit(f"calibd did not stream {a.devices} devices (log: calibd.log)")
                    time.sleep(0.2)
                time.sleep(1.0)  # past the attach work
                cpu0, t0 = cpu_seconds(calibd.pid), time.monotonic()
                time.sleep(a.seconds)
                cpu1, t1 = cpu_seconds(calibd.pid), time.monotonic()
                devices = streaming_devices(sock)
            finally:
                for p in (calibd, mock):
                    if p is not None and p.poll() is None:
                        p.send_signal(signal.SIGTERM)
                        try:
                            p.wait(timeout=10)
                        except subprocess.TimeoutExpired:
                            p.kill()
                            p.wait()
        try:
            with open(stats_path) as f:
                sent = json.load(f).get("samples_sent", 0)
        except (OSError, ValueError):
            sent = 0
    totals = {k: sum(dev["stats"][k] for dev in devices)
              for k in ("samples_received", "sequence_gaps", "ring_overruns", "frames_rejected", "bytes_discarded")}
    wall, cpu = t1 - t0, cpu1 - cpu0
    print(f"ingest_calibd devices={a.devices} rate_hz={a.rate} seconds={a.seconds:.1f} (window {wall:.2f} s)")
    print(f"  devices streaming at the end  {len(devices)}")
    for k, v in totals.items():
        print(f"  {k.replace('_', ' '):<29} {v}")
    print(f"  samples sent (mock, whole run) {sent}")
    print(f"  cpu (calibd, /proc stat)      {cpu:.2f} s = {100.0 * cpu / wall:.1f} % of one core")
    ok = (len(devices) == a.devices and totals["sequence_gaps"] == 0 and totals["ring_overruns"] == 0
          and totals["frames_rejected"] == 0 and 0 < totals["samples_received"] <= sent)
    print(f"  verdict                       {'PASS (0 gaps, 0 overruns, 0 rejected)' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
