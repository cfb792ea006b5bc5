#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""ctest driver: a client that knows only the spec (proto/wire/tools/wire_probe.py) talks to
the real mock_device over a pty created in a private temp dir: it must get INFO, CAL_INFO,
write a calibration (stage, read back, commit, confirm) to a flash file in that dir, see
calibrated output in µm/s², and an 8 kHz sample stream without gaps or dropped frames
(issue 3 acceptance).
Usage: probe_mock.py MOCK_DEVICE WIRE_PROBE"""
import os
import subprocess
import sys
import tempfile
import time


def main() -> int:
    mock, probe = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory(prefix="calib-probe-") as tmp:
        pty = os.path.join(tmp, "imu0")
        proc = subprocess.Popen([mock, "--pty", pty, "--seed", "7", "--flash", os.path.join(tmp, "flash.bin")],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 5
            while not os.path.exists(pty) and time.monotonic() < deadline:
                time.sleep(0.02)
            if not os.path.exists(pty):
                print("mock_device did not create its pty")
                return 1
            out = subprocess.run([sys.executable, probe, pty, "--cal-roundtrip", "--rate", "8000", "--stream", "1.5"],
                                 capture_output=True, text=True, timeout=30)
            print(out.stdout, out.stderr)
            if out.returncode != 0:
                return 1
            if " 0 samples missing" not in out.stdout or "receiver dropped: nothing" not in out.stdout:
                print("FAIL: samples missing or frames dropped on a fault-free link")
                return 1
            return 0
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


if __name__ == "__main__":
    sys.exit(main())
