#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Drive a whole calibd calibration session over its varlink socket, stdlib only.

This is the reference for rigs and test benches that integrate with calibd without
calibctl. Everything it does is plain JSON over two Unix sockets:

calibd (varlink, proto/control/io.calibd.varlink)
    Each message is one JSON object followed by a NUL byte. A call is
    {"method": "io.calibd.X", "parameters": {...}}; the reply is {"parameters": {...}}
    or {"error": "io.calibd.SomeError", "parameters": {...}}. A call with "more": true
    (Subscribe) gets many replies, each with "continues": true except the last.
    Calls on one connection are answered in order, so a stream occupies its connection:
    use one connection for Subscribe and another for commands.

the rig (positioner; proto/rig/README.md)
    Newline-delimited JSON: {"cmd": "move", "gravity": [x, y, z], "duration_s": d} and
    {"cmd": "status"} -> {"ok": true, "settled": true|false, ...}. "gravity" is the wanted
    "up" direction in the device frame -- exactly the prompt's target_gravity.

How a rig integrates:
  1. StartSession(devices, plan, model, method, ...) -> session id and the pose list.
  2. Subscribe(session) with "more": each event has session, seq, state and type.
  3. On a "prompt" event, move the fixture so that prompt.target_gravity points up, and
     hold it still. calibd detects stillness, classifies the orientation (any pending pose
     is accepted, in any order) and collects; "progress" events report stillness and
     collection progress in 0..1; a "retry" event says why an attempt did not count.
     Without a rig, a human does the moving; ConfirmPose tells calibd to look now.
  4. After the "finished" event, GetResult(session) returns one outcome per device.

Usage:
  calibrate_session.py --socket /run/calibd/calibd.sock --rig /tmp/rig.sock DEVICE [DEVICE...]
      [--plan 12] [--model m9] [--method autocal] [--collect-s 2] [--write]
Prints the GetResult reply as JSON on stdout; progress goes to stderr. Exit status 0 when
every device has a result and no error.
"""

import argparse
import json
import math
import os
import socket
import sys
import time


class VarlinkConnection:
    """One varlink connection: NUL-framed JSON calls and replies."""

    def __init__(self, path, timeout_s=120.0):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(timeout_s)
        self.sock.connect(path)
        self.buf = b""

    def send(self, method, parameters=None, more=False):
        msg = {"method": method, "parameters": parameters or {}}
        if more:
            msg["more"] = True
        self.sock.sendall(json.dumps(msg).encode() + b"\0")

    def receive(self):
        while b"\0" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("calibd closed the connection")
            self.buf += chunk
        raw, self.buf = self.buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method, parameters=None):
        self.send(method, parameters)
        reply = self.receive()
        if "error" in reply:
            raise RuntimeError("%s: %s %s" % (method, reply["error"], json.dumps(reply.get("parameters", {}))))
        return reply.get("parameters", {})


class Rig:
    """The positioner: newline-delimited JSON requests and replies."""

    def __init__(self, path):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(30.0)
        self.sock.connect(path)
        self.buf = b""

    def request(self, command):
        self.sock.sendall(json.dumps(command).encode() + b"\n")
        while b"\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("rig closed the connection")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        reply = json.loads(line)
        if not reply.get("ok"):
            raise RuntimeError("rig refused %s: %s" % (command.get("cmd"), reply))
        return reply

    def move_and_settle(self, gravity, duration_s, timeout_s=60.0):
        self.request({"cmd": "move", "gravity": gravity, "duration_s": duration_s})
        deadline = time.monotonic() + timeout_s
        while not self.request({"cmd": "status"}).get("settled"):
            if time.monotonic() > deadline:
                raise TimeoutError("rig did not settle")
            time.sleep(0.02)


def angle_deg(a, b):
    dot = sum(x * y for x, y in zip(a, b))
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(x * x for x in b))
    return math.degrees(math.acos(max(-1.0, min(1.0, dot / (na * nb)))))


def log(text):
    print(text, file=sys.stderr, flush=True)


def main():
    default_socket = os.path.join(os.environ.get("XDG_RUNTIME_DIR", "/run"), "calibd", "calibd.sock")
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("devices", nargs="+", help="device ids (calibctl devices)")
    ap.add_argument("--socket", default=default_socket)
    ap.add_argument("--rig", required=True, help="rig socket path")
    ap.add_argument("--plan", default="12", choices=["6", "12", "18", "26"])
    ap.add_argument("--model", default="m9")
    ap.add_argument("--method", default="autocal")
    ap.add_argument("--collect-s", type=float, default=2.0)
    ap.add_argument("--rig-speed-dps", type=float, default=90.0)
    ap.add_argument("--write", action="store_true", help="write accepted results to flash (admin)")
    args = ap.parse_args()

    commands = VarlinkConnection(args.socket)
    events = VarlinkConnection(args.socket)
    rig = Rig(args.rig)

    started = commands.call("io.calibd.StartSession", {
        "devices": args.devices, "plan": args.plan, "model": args.model, "method": args.method,
        "collect_s": args.collect_s, "write": args.write, "verify": True,
    })
    session = started["session"]
    log("session %s: %d poses" % (session, started["pose_count"]))

    events.send("io.calibd.Subscribe", {"session": session}, more=True)
    last_seq = 0
    position = rig.request({"cmd": "status"}).get("gravity")  # where the fixture is now
    target = None
    while True:
        msg = events.receive()
        if "error" in msg:
            raise RuntimeError("Subscribe: %s %s" % (msg["error"], msg.get("parameters")))
        ev = msg["parameters"]["event"]
        if ev["seq"] != last_seq + 1:
            log("warning: events %d..%d lost" % (last_seq + 1, ev["seq"] - 1))
        last_seq = ev["seq"]
        kind = ev["type"]
        if kind == "prompt":
            p = ev["prompt"]
            target = p["target_gravity"]
            log("pose %d/%d: %s" % (p["pose_index"] + 1, p["pose_count"], p["label"]))
        elif kind == "retry":
            log("  retry: %s (%s)" % (ev["retry"]["reason"], ev["retry"].get("detail", "")))
            if ev["retry"]["reason"] not in ("off_plan", "not_still_timeout", "already_done"):
                target = None  # staying put is the right answer (e.g. moved during collection)
            else:
                position = None  # move again
        elif kind == "pose_done":
            log("  pose %d collected" % (ev["pose_index"] + 1))
        elif kind == "device_done":
            o = ev["outcome"]
            log("  %s: %s" % (o["id"], o["error"] or "ok"))
        if target is not None and target != position:
            angle = angle_deg(position, target) if position else 180.0
            if angle >= 0.5:  # below that the fixture is already there
                rig.move_and_settle(target, max(0.2, angle / args.rig_speed_dps))
            position = target
        if not msg.get("continues"):
            break

    result = commands.call("io.calibd.GetResult", {"session": session})
    print(json.dumps(result, indent=2))
    ok = result.get("state") == "done" and all(
        d.get("error") is None and d.get("result") is not None for d in result.get("devices", []))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
