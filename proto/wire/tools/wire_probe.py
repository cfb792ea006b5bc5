#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Spec-only client for a device speaking the calibd wire protocol v1 on a tty (a real
UART/USB-CDC device or the mock device's pty). It knows nothing but proto/wire/README.md
(encoder here, decoder in wire_dump.py) — use it to bring up new firmware:

    wire_probe.py /dev/ttyACM0 [--baud 921600] [--stream SECONDS] [--rate HZ] [--cal-roundtrip]

It sends 0x00 then GET_INFO and prints INFO; CAL_READ and prints CAL_INFO; with --stream
it sets the rate, streams for the given time and reports frames, samples, sequence gaps,
the measured sample rate and the frames the receiver had to drop; with --cal-roundtrip it
writes a test calibration (calibration-record.md §4) and checks calibrated output. Exit
status 0 when every reply came and matched its request, 1 otherwise.
"""
import argparse
import os
import select
import struct
import sys
import termios
import time
import tty
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import wire_dump  # noqa: E402  (the independent decoder next to this file)

BAUDS = {115200: termios.B115200, 230400: termios.B230400, 460800: termios.B460800,
         921600: termios.B921600}


def cobs_encode(data: bytes) -> bytes:
    out = bytearray([0])
    code_pos, code = 0, 1
    for b in data:
        if b == 0:
            out[code_pos] = code
            code_pos, code = len(out), 1
            out.append(0)
            continue
        out.append(b)
        code += 1
        if code == 0xFF:
            out[code_pos] = code
            code_pos, code = len(out), 1
            out.append(0)
    out[code_pos] = code
    return bytes(out)


def frame(mtype: int, seq: int, payload: bytes = b"") -> bytes:
    body = struct.pack("<BBH", 1, mtype, seq) + payload
    return cobs_encode(body + struct.pack("<I", wire_dump.crc32c(body))) + b"\0"


def build_record(generation: int) -> bytes:
    """An m9 record per calibration-record.md §1 (K ≈ 1/2048 g per count, small offsets)."""
    k = 9.80665 / 2048.0
    matrix = [k, 0.0, 0.0, 1e-5, k * 1.01, 0.0, -2e-5, 3e-5, k * 0.99]
    floats = matrix + [12.5, -30.25, 3.0] + [0.0] * 9 + [25.0, 9.80665]
    body = struct.pack("<IHHIHH", 0x424C4143, 1, 2, generation, 0, 0) + struct.pack("<23f", *floats)
    body += struct.pack("<Q", int(time.time())) + bytes(8)
    return body + struct.pack("<I", wire_dump.crc32c(body))


class Link:
    def __init__(self, path: str, baud: int):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        attrs = termios.tcgetattr(self.fd)
        attrs[4] = attrs[5] = BAUDS[baud]
        termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        self.pending = b""
        self.seq = 0
        self.dropped = {}

    def frames(self, timeout_s: float, total_s: float = float("inf")):
        """Yields decoded (type, seq, payload) until timeout_s passes without a frame, or
        total_s passes in all."""
        deadline = time.monotonic() + timeout_s
        end = time.monotonic() + total_s
        while True:
            left = min(deadline, end) - time.monotonic()
            if left <= 0:
                return
            ready, _, _ = select.select([self.fd], [], [], left)
            if not ready:
                return
            try:
                chunk = os.read(self.fd, 65536)
            except BlockingIOError:
                continue
            data = self.pending + chunk
            cut = data.rfind(b"\0") + 1
            self.pending = data[cut:]
            for item in wire_dump.frames(data[:cut]):
                if item[0] == "drop":
                    self.dropped[item[1]] = self.dropped.get(item[1], 0) + 1
                else:
                    yield item[2], item[3], item[4]
                    deadline = time.monotonic() + timeout_s

    def request(self, mtype: int, payload: bytes = b"", timeout_s: float = 0.25, retries: int = 3):
        """Sends a request (same seq on retries, README §6) and returns (type, fields)."""
        self.seq = (self.seq + 1) & 0xFFFF
        for _ in range(retries + 1):
            os.write(self.fd, frame(mtype, self.seq, payload))
            for rtype, rseq, rpayload in self.frames(timeout_s):
                if rtype == 0x10 or rseq != self.seq:
                    continue  # samples, or a stale reply
                return rtype, wire_dump.parse_payload(rtype, rpayload)
        return None, None


def cal_roundtrip(link: Link, active_generation: int) -> bool:
    """calibration-record.md §4: stage → read back → commit → confirm, comparing every step."""
    gen = active_generation + 1
    rec = build_record(gen)
    want = wire_dump.parse_record(rec)
    steps = [("CAL_STAGE", 0x22, rec, 0x7E, 3.0), ("CAL_READ_STAGED", 0x23, b"", 0x21, 0.25),
             ("CAL_COMMIT", 0x24, struct.pack("<I", gen), 0x21, 3.0),
             ("CAL_CONFIRM", 0x25, struct.pack("<I", gen), 0x21, 3.0)]
    for name, mtype, payload, reply, timeout_s in steps:
        rtype, fields = link.request(mtype, payload, timeout_s=timeout_s)
        print(f"{name} ->", wire_dump.TYPES.get(rtype, rtype), fields if rtype != 0x21 else
              {"active_slot": fields["active_slot"], "generation": fields["generation"]})
        if rtype != reply:
            print(f"FAIL: {name} answered {rtype}")
            return False
        if reply == 0x21 and (fields.get("record") != want or fields["generation"] != gen):
            print(f"FAIL: {name} returned a different record")
            return False
    rtype, fields = link.request(0x06, b"\x01")
    print("SET_OUTPUT_MODE calibrated ->", wire_dump.TYPES.get(rtype, rtype), fields)
    if rtype != 0x7E:
        return False
    link.request(0x04)
    batches = [wire_dump.parse_payload(t, p) for t, _, p in link.frames(0.3, 0.3) if t == 0x10]
    link.request(0x05)
    link.request(0x06, b"\x00")
    calibrated = [b for b in batches[2:] if b["flags"] & 4]  # the first may predate the switch
    print(f"calibrated batches: {len(calibrated)} of {len(batches[2:])} flagged")
    if not calibrated or len(calibrated) != len(batches[2:]):
        return False
    # Units check (README §4.5, µm/s²): a still device reads |a| ≈ g; the test record is only
    # nominal, so allow the truth's scale and offset errors.
    acc = [s["accel"] for b in calibrated for s in b["samples"]]
    mean = [sum(a[i] for a in acc) / len(acc) for i in range(3)]
    norm_mps2 = (sum(m * m for m in mean) ** 0.5) * 1e-6
    print(f"calibrated |a| = {norm_mps2:.3f} m/s²")
    return 0.8 * 9.80665 < norm_mps2 < 1.2 * 9.80665


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tty")
    ap.add_argument("--baud", type=int, default=921600, choices=sorted(BAUDS))
    ap.add_argument("--stream", type=float, default=0.0, help="stream for this many seconds")
    ap.add_argument("--rate", type=int, default=0, help="SET_RATE before streaming")
    ap.add_argument("--cal-roundtrip", action="store_true",
                    help="write a test record: stage, read back, commit, confirm, then stream "
                         "0.3 s in calibrated mode (CHANGES THE DEVICE'S CALIBRATION)")
    args = ap.parse_args()
    link = Link(args.tty, args.baud)
    os.write(link.fd, b"\0")
    ok = True

    rtype, info = link.request(0x01)
    print("GET_INFO ->", wire_dump.TYPES.get(rtype, rtype), info)
    ok = ok and rtype == 0x02
    rtype, cal = link.request(0x20)
    print("CAL_READ ->", wire_dump.TYPES.get(rtype, rtype), cal)
    ok = ok and rtype == 0x21
    if args.cal_roundtrip and ok:
        ok = cal_roundtrip(link, cal.get("generation", 0)) and ok
    if args.stream > 0:
        if args.rate:
            rtype, ack = link.request(0x03, struct.pack("<I", args.rate))
            print("SET_RATE ->", wire_dump.TYPES.get(rtype, rtype), ack)
            ok = ok and rtype == 0x7E
        rtype, ack = link.request(0x04)
        print("STREAM_START ->", wire_dump.TYPES.get(rtype, rtype), ack)
        ok = ok and rtype == 0x7E
        frames = samples = gaps = 0
        next_seq = None
        first_t = last_t = None
        end = time.monotonic() + args.stream
        while time.monotonic() < end:
            for mtype, _, payload in link.frames(0.5):
                if mtype != 0x10:
                    continue
                batch = wire_dump.parse_payload(mtype, payload)
                frames += 1
                samples += len(batch["samples"])
                if next_seq is not None and batch["first_seq"] != next_seq:
                    gaps += (batch["first_seq"] - next_seq) & 0xFFFFFFFF
                next_seq = (batch["first_seq"] + len(batch["samples"])) & 0xFFFFFFFF
                first_t = batch["t0_us"] if first_t is None else first_t
                last_t = batch["samples"][-1]["t_us"]
                if time.monotonic() >= end:
                    break
            else:
                break
        rtype, ack = link.request(0x05)
        print("STREAM_STOP ->", wire_dump.TYPES.get(rtype, rtype), ack)
        ok = ok and rtype == 0x7E and frames > 0
        span = samples + gaps - 1  # sample periods between the first and the last sample
        rate = span / ((last_t - first_t) * 1e-6) if span > 0 and last_t > first_t else 0.0
        print(f"stream: {frames} frames, {samples} samples, {gaps} samples missing by sequence, "
              f"rate by device clock {rate:.1f} Hz")
        if args.rate and abs(rate - args.rate) > 0.01 * args.rate:
            print(f"FAIL: rate {rate:.1f} Hz differs from the requested {args.rate} Hz")
            ok = False
    print("receiver dropped:", link.dropped or "nothing")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
