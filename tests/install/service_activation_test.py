#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""service_activation_test: calibd as systemd runs it.

Starts the real calibd through `systemd-socket-activate` (the socket is created by the
activator, calibd must take the passed descriptor), with a NOTIFY_SOCKET of our own, and checks:
the first client request is served on the passed socket, READY=1 arrives, SIGHUP reloads
(RELOADING=1 then READY=1, the daemon keeps serving), SIGTERM stops it cleanly (STOPPING=1, exit 0).

Usage: service_activation_test.py CALIBD CALIBCTL
"""
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def read_notifications(sock, want, timeout_s):
    """Reads sd_notify datagrams until one contains `want`; returns all seen."""
    seen = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        try:
            seen.append(sock.recv(4096).decode())
        except socket.timeout:
            break
        if any(want in s for s in seen):
            return seen
    fail(f"no {want} from calibd within {timeout_s} s; got {seen}")


def calibctl(calibctl_bin, sock_path):
    r = subprocess.run([calibctl_bin, "--socket", sock_path, "devices", "--json"], capture_output=True, text=True,
                       timeout=30)
    if r.returncode != 0:
        fail(f"calibctl devices: {r.returncode} {r.stdout} {r.stderr}")
    return r.stdout


def main():
    calibd, calibctl_bin = sys.argv[1], sys.argv[2]
    activator = shutil.which("systemd-socket-activate")
    if not activator:
        print("systemd-socket-activate not installed (package systemd): skipped")
        print("service_activation_test: 0 passed, 0 failed, 1 skipped")
        return
    tmp = tempfile.mkdtemp(prefix="calibd-activate-")
    proc = None
    try:
        sock_path = os.path.join(tmp, "calibd.sock")
        notify_path = os.path.join(tmp, "notify")
        notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        notify.bind(notify_path)
        proc = subprocess.Popen([activator, "-l", sock_path, f"--setenv=NOTIFY_SOCKET={notify_path}",
                                 calibd, "--db", os.path.join(tmp, "calibd.db"), "--no-discover",
                                 "--socket", os.path.join(tmp, "unused.sock")],
                                stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp, "calibd.log"), "w"))
        deadline = time.monotonic() + 10
        while not os.path.exists(sock_path):
            if time.monotonic() > deadline:
                fail("the activator did not create the socket")
            time.sleep(0.02)
        # The first connection makes the activator exec calibd with the socket as fd 3.
        out = calibctl(calibctl_bin, sock_path)
        if out.strip() != "[]":
            fail(f"unexpected device list {out!r}")
        if os.path.exists(os.path.join(tmp, "unused.sock")):
            fail("calibd bound its own socket although systemd passed one")
        read_notifications(notify, "READY=1", 10)
        print("socket activation: request served on the passed socket; READY=1")

        proc.send_signal(signal.SIGHUP)
        seen = read_notifications(notify, "READY=1", 10)
        if not any("RELOADING=1" in s for s in seen):
            fail(f"SIGHUP: no RELOADING=1, got {seen}")
        if proc.poll() is not None:
            fail(f"calibd exited on SIGHUP with {proc.returncode}")
        calibctl(calibctl_bin, sock_path)
        print("SIGHUP: RELOADING=1, READY=1, still serving")

        proc.send_signal(signal.SIGTERM)
        read_notifications(notify, "STOPPING=1", 10)
        rc = proc.wait(timeout=20)
        if rc != 0:
            fail(f"calibd exited {rc} on SIGTERM; log: {open(os.path.join(tmp, 'calibd.log')).read()}")
        proc = None
        print("SIGTERM: STOPPING=1, exit 0")
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        shutil.rmtree(tmp, ignore_errors=True)
    print("service_activation_test: 1 passed, 0 failed")


if __name__ == "__main__":
    main()
