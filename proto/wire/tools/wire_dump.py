#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Independent reference decoder for the calibd wire protocol v1, written from
proto/wire/README.md alone (no code shared with the C++ codec).

Use it to check what a device under development sends:

    wire_dump.py capture.bin            # raw bytes captured from the serial line
    wire_dump.py --hex frame.hex ...    # golden-frame text files (proto/wire/examples)
    wire_dump.py --selftest EXAMPLES    # cross-check every golden frame (run by ctest)

It survives the same hazards as any receiver (README §1): it resynchronises on 0x00, drops
oversize runs, bad COBS, short frames, bad CRCs and unknown versions, and reports each.
"""
import struct
import sys
from pathlib import Path

MAX_COBS_RUN = 511  # bytes before the delimiter
MAX_DECODED = 506

TYPES = {
    0x01: "GET_INFO", 0x02: "INFO", 0x03: "SET_RATE", 0x04: "STREAM_START", 0x05: "STREAM_STOP",
    0x06: "SET_OUTPUT_MODE", 0x07: "REBOOT", 0x10: "SAMPLES", 0x20: "CAL_READ", 0x21: "CAL_INFO",
    0x22: "CAL_STAGE", 0x23: "CAL_READ_STAGED", 0x24: "CAL_COMMIT", 0x25: "CAL_CONFIRM",
    0x7E: "ACK", 0x7F: "NAK",
}
NAK_CODES = {
    1: "unknown_type", 2: "bad_length", 3: "bad_value", 4: "unsupported", 5: "busy",
    6: "no_staged", 7: "record_invalid", 8: "flash_error", 9: "write_refused",
    10: "generation_mismatch", 11: "version",
}


def crc32c(data: bytes) -> int:
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
    return crc ^ 0xFFFFFFFF


def cobs_decode(enc: bytes):
    out = bytearray()
    i = 0
    while i < len(enc):
        code = enc[i]
        if code == 0 or i + code > len(enc):
            return None
        out += enc[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(enc):
            out.append(0)
    return bytes(out)


class Malformed(Exception):
    pass


def _cstr(raw: bytes) -> str:
    text, _, rest = raw.partition(b"\0")
    if any(rest):
        raise Malformed("bytes after a string's NUL")
    return text.decode("latin-1")


def parse_record(rec: bytes) -> dict:
    if len(rec) != 128:
        raise Malformed("record is not 128 bytes")
    magic, version, model, gen, flags, res0 = struct.unpack_from("<IHHIHH", rec, 0)
    if magic != 0x424C4143:
        raise Malformed("record magic")
    if version != 1:
        raise Malformed("record format version")
    if struct.unpack_from("<I", rec, 124)[0] != crc32c(rec[:124]):
        raise Malformed("record CRC")
    floats = struct.unpack_from("<23f", rec, 16)
    if not 1 <= model <= 5 or flags & ~0x3 or res0 or any(rec[116:124]):
        raise Malformed("record value")
    if any(f != f or f in (float("inf"), float("-inf")) for f in floats):
        raise Malformed("record non-finite value")
    return {"generation": gen, "model_id": model, "flags": flags, "matrix": floats[0:9],
            "bias": floats[9:12], "quadratic": floats[12:15], "bias_tc": floats[15:18],
            "scale_tc": floats[18:21], "ref_temp_c": floats[21], "g_mps2": floats[22],
            "calibrated_unix_s": struct.unpack_from("<Q", rec, 108)[0]}


def parse_payload(mtype: int, p: bytes) -> dict:
    def need(n):
        if len(p) != n:
            raise Malformed(f"payload length {len(p)}, expected {n}")

    if mtype in (0x01, 0x04, 0x05, 0x07, 0x20, 0x23):
        need(0)
        return {}
    if mtype in (0x03, 0x24, 0x25):
        need(4)
        return {"value": struct.unpack("<I", p)[0]}
    if mtype == 0x06:
        need(1)
        if p[0] > 1:
            raise Malformed("output mode")
        return {"mode": p[0]}
    if mtype == 0x02:
        if len(p) < 112:
            raise Malformed("info too short")
        strings = [_cstr(p[i * 24:(i + 1) * 24]) for i in range(4)]
        pv, slots, range_g, cpg, rate, caps, n, res = struct.unpack_from("<BBHfIHBB", p, 96)
        if n > 16 or len(p) != 112 + 4 * n or res or not (cpg == cpg and 0 < cpg < float("inf")):
            raise Malformed("info fields")
        return {"vendor": strings[0], "model": strings[1], "serial": strings[2],
                "firmware": strings[3], "protocol_version": pv, "flash_slots": slots,
                "range_g": range_g, "counts_per_g": cpg, "rate_hz": rate, "capabilities": caps,
                "rates_hz": list(struct.unpack_from(f"<{n}I", p, 112))}
    if mtype == 0x10:
        if len(p) < 18:
            raise Malformed("samples header")
        first_seq, t0_us, period_ns, flags, count = struct.unpack_from("<IQIBB", p, 0)
        size = 12 + (12 if flags & 1 else 0) + (2 if flags & 2 else 0)
        if flags & ~0x7 or count == 0 or count > min(40, (498 - 18) // size) \
                or len(p) != 18 + count * size:
            raise Malformed("samples layout")
        samples = []
        for i in range(count):
            off = 18 + i * size
            s = {"seq": (first_seq + i) & 0xFFFFFFFF, "t_us": t0_us + (i * period_ns) // 1000,
                 "accel": struct.unpack_from("<3i", p, off)}
            off += 12
            if flags & 1:
                s["gyro"] = struct.unpack_from("<3i", p, off)
                off += 12
            if flags & 2:
                s["temp_centi_c"] = struct.unpack_from("<h", p, off)[0]
            samples.append(s)
        return {"first_seq": first_seq, "t0_us": t0_us, "period_ns": period_ns, "flags": flags,
                "samples": samples}
    if mtype == 0x22:
        return {"record": parse_record(p)}
    if mtype == 0x21:
        if len(p) not in (8, 136):
            raise Malformed("cal_info length")
        slot, flags, res, gen = struct.unpack_from("<BBHI", p, 0)
        if flags & ~1 or res or bool(flags & 1) != (len(p) == 136):
            raise Malformed("cal_info header")
        out = {"active_slot": slot, "generation": gen}
        if flags & 1:
            out["record"] = parse_record(p[8:])
            if out["record"]["generation"] != gen:
                raise Malformed("cal_info generation differs from its record")
        return out
    if mtype == 0x7E:
        need(3)
        t, seq = struct.unpack("<BH", p)
        return {"acked_type": t, "acked_seq": seq}
    if mtype == 0x7F:
        need(5)
        t, seq, code = struct.unpack("<BHH", p)
        if code == 0:
            raise Malformed("nak code 0")
        return {"refused_type": t, "refused_seq": seq, "code": code,
                "code_name": NAK_CODES.get(code, "unknown")}
    raise Malformed(f"unknown message type 0x{mtype:02x}")


def frames(stream: bytes):
    """Yields ('frame', version, type, seq, payload) or ('drop', reason, run_length)."""
    run = bytearray()
    for b in stream:
        if b:
            run.append(b)
            continue
        n = len(run)
        if n == 0:
            continue
        if n > MAX_COBS_RUN:
            yield ("drop", "oversize", n)
        else:
            dec = cobs_decode(bytes(run))
            if dec is None or len(dec) > MAX_DECODED:
                yield ("drop", "cobs", n)
            elif len(dec) < 8:
                yield ("drop", "short", n)
            elif struct.unpack_from("<I", dec, len(dec) - 4)[0] != crc32c(dec[:-4]):
                yield ("drop", "crc", n)
            elif dec[0] != 1:
                yield ("drop", "version", n)
            else:
                yield ("frame", dec[0], dec[1], struct.unpack_from("<H", dec, 2)[0], dec[4:-4])
        run.clear()


def load_hex(path: Path) -> bytes:
    data = bytearray()
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            continue
        data += bytes.fromhex(line)
    return bytes(data)


def dump(stream: bytes) -> int:
    bad = 0
    for item in frames(stream):
        if item[0] == "drop":
            print(f"dropped {item[2]}-byte run: {item[1]}")
            continue
        _, _, mtype, seq, payload = item
        name = TYPES.get(mtype, f"0x{mtype:02x}")
        try:
            print(f"{name} seq={seq} {parse_payload(mtype, payload)}")
        except Malformed as e:
            bad += 1
            print(f"{name} seq={seq} MALFORMED payload ({len(payload)} bytes): {e}")
    return bad


def selftest(examples: Path) -> int:
    failures = []

    def check(cond, what):
        if not cond:
            failures.append(what)

    check(crc32c(b"123456789") == 0xE3069283, "CRC-32C check value")
    check(cobs_decode(bytes([0x03, 0x11, 0x22, 0x02, 0x33])) == bytes([0x11, 0x22, 0, 0x33]), "COBS")
    files = sorted(examples.glob("*.hex"))
    check(len(files) >= 17, f"expected at least 17 golden frames, found {len(files)}")
    seen_types = set()
    parsed = {}
    for f in files:
        stream = load_hex(f)
        check(stream.endswith(b"\0") and stream.count(0) == 1, f"{f.name}: one delimiter at the end")
        items = list(frames(stream))
        if len(items) != 1 or items[0][0] != "frame":
            failures.append(f"{f.name}: not exactly one valid frame: {items}")
            continue
        _, _, mtype, seq, payload = items[0]
        seen_types.add(mtype)
        try:
            parsed[f.stem] = (seq, parse_payload(mtype, payload))
        except Malformed as e:
            failures.append(f"{f.name}: {e}")
    check(seen_types >= set(TYPES), f"message types without a golden frame: {set(TYPES) - seen_types}")
    # Spot checks of values documented in the files' comment headers.
    if "info" in parsed:
        info = parsed["info"][1]
        check(info["serial"] == "MK0000000007" and info["counts_per_g"] == 2048.0
              and info["rates_hz"][-1] == 8000 and info["flash_slots"] == 2, "info values")
    if "samples_gyro_temp" in parsed:
        s = parsed["samples_gyro_temp"][1]["samples"]
        check(s[1]["seq"] == 0 and s[1]["t_us"] == 9000000125 and s[1]["temp_centi_c"] == -1005,
              "samples_gyro_temp expansion")
    if "cal_info" in parsed:
        ci = parsed["cal_info"][1]
        check(ci["active_slot"] == 1 and ci["record"]["generation"] == 3
              and ci["record"]["model_id"] == 2, "cal_info values")
    if "nak" in parsed:
        check(parsed["nak"][1]["code_name"] == "generation_mismatch", "nak code")
    # Receiver robustness on a spliced stream: garbage, an oversize run, a torn frame.
    good = load_hex(examples / "samples.hex")
    stream = b"\x13\x37\x00" + b"\x55" * 600 + b"\x00" + good[:20] + b"\x00" + good + good
    kinds = [i[0] if i[0] == "frame" else i[1] for i in frames(stream)]
    check(kinds.count("frame") == 2 and "oversize" in kinds, f"spliced stream: {kinds}")
    for msg in failures:
        print("FAIL:", msg)
    print(f"{len(files)} golden frames checked, {len(failures)} failures")
    return 1 if failures else 0


def main(argv) -> int:
    if len(argv) == 3 and argv[1] == "--selftest":
        return selftest(Path(argv[2]))
    if len(argv) >= 3 and argv[1] == "--hex":
        return 1 if sum(dump(load_hex(Path(p))) for p in argv[2:]) else 0
    if len(argv) == 2:
        return 1 if dump(Path(argv[1]).read_bytes()) else 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
