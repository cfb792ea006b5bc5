#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Regenerates the libFuzzer seed corpora under tests/fuzz/corpus/<harness>/ from the golden
# frames and test vectors already in the repository (proto/wire/examples, the family unit
# tests' vectors, tests/fixtures, proto/control/examples, dist/config). Small files only; the
# first byte of a seed is the harness's mode byte where it has one (see each harness).
# Usage: python3 tests/fuzz/corpus/make_seeds.py   (rewrites the seed_* files)
import json
import pathlib
import re
import struct

ROOT = pathlib.Path(__file__).resolve().parents[3]
OUT = pathlib.Path(__file__).resolve().parent


def write(harness, name, data):
    d = OUT / harness
    d.mkdir(exist_ok=True)
    (d / f"seed_{name}").write_bytes(data)


def unhex(text):
    return bytes.fromhex("".join(l for l in text.splitlines() if not l.lstrip().startswith("#")))


def crc_x25(data, crc=0xFFFF):
    for b in data:
        tmp = (b ^ (crc & 0xFF)) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def mavlink_v2(msgid, crc_extra, payload, seq=0):
    while len(payload) > 1 and payload[-1] == 0:
        payload = payload[:-1]
    body = bytes([len(payload), 0, 0, seq, 1, 1]) + struct.pack("<I", msgid)[:3] + payload
    crc = crc_x25(body + bytes([crc_extra]))
    return b"\xfd" + body + struct.pack("<H", crc)


def mavlink_v1(msgid, crc_extra, payload, seq=0):
    body = bytes([len(payload), seq, 1, 1, msgid]) + payload
    crc = crc_x25(body + bytes([crc_extra]))
    return b"\xfe" + body + struct.pack("<H", crc)


def wire():
    frames = sorted((ROOT / "proto/wire/examples").glob("*.hex"))
    for f in frames:
        write("fuzz_wire", f.stem, b"\x00\x00" + unhex(f.read_text()))
    stream = b"".join(unhex(f.read_text()) for f in frames[:4])
    write("fuzz_wire", "stream_split", b"\x00\x07" + stream)
    for name in ("cal_stage", "cal_read"):  # frames carrying a record: a start for the record parser
        write("fuzz_cal_record", name, unhex((ROOT / f"proto/wire/examples/{name}.hex").read_text()))


def mavlink():
    vectors = {  # tests/unit/drivers/families/mavlink_test.cpp
        "heartbeat_v1": "FE 09 4E 01 01 00 00 00 00 00 02 03 51 04 03 1C 7F",
        "param_set_v2": "FD 17 00 00 00 FF BE 17 00 00 CD CC CC 3D 01 01 49 4E 53 5F 41 43 43 4F 46 46 53 5F 58 00 "
                        "00 00 09 E4 9F",
        "param_value_v2": "FD 19 00 00 00 01 01 16 00 00 CD CC CC 3D E8 03 2A 00 49 4E 53 5F 41 43 43 4F 46 46 53 5F "
                          "58 00 00 00 09 11 31",
    }
    for name, h in vectors.items():
        write("fuzz_mavlink", name, b"\x00" + bytes.fromhex(h))
    raw_imu = struct.pack("<Q9hBh", 123456, 10, -20, 16384, 1, 2, 3, 4, 5, 6, 0, 2500)
    scaled = struct.pack("<I9hh", 1000, 5, -3, 1000, 0, 0, 0, 0, 0, 0, 2500)
    highres = struct.pack("<Q13fHB", 99, 0.1, 0.2, 9.8, 0, 0, 0, 0, 0, 0, 1013, 0, 0, 25.0, 0x1FFF, 0)
    ack = struct.pack("<HBBiBB", 511, 0, 0, 0, 255, 190)
    text = struct.pack("<B50sH B", 6, b"PreArm: accelerometers not calibrated", 0, 0)
    write("fuzz_mavlink", "raw_imu_v2", b"\x05" + mavlink_v2(27, 144, raw_imu))
    write("fuzz_mavlink", "scaled_imu_v2", b"\x00" + mavlink_v2(26, 170, scaled))
    write("fuzz_mavlink", "scaled_imu2_v1", b"\x00" + mavlink_v1(116, 76, scaled[:22]))
    write("fuzz_mavlink", "highres_imu_v2", b"\x00" + mavlink_v2(105, 93, highres))
    write("fuzz_mavlink", "command_ack_v2", b"\x00" + mavlink_v2(77, 143, ack))
    write("fuzz_mavlink", "statustext_v2", b"\x00" + mavlink_v2(253, 83, text))
    write("fuzz_mavlink", "garbage_then_frame", b"\x03" + bytes.fromhex("FD FE 00 13 FD 05 FE") +
          mavlink_v2(27, 144, raw_imu, seq=7))


def witmotion():
    def packet(t, words):
        body = bytes([0x55, t]) + struct.pack("<4h", *words)
        return body + bytes([sum(body) & 0xFF])
    write("fuzz_witmotion", "real_accel", b"\x00" + bytes.fromhex("55 51 03 00 0B 00 4D 08 DE 09 F0"))
    write("fuzz_witmotion", "torn_tail", b"\x05" + bytes.fromhex("4D 08 DE 09 F0 55 55") +
          packet(0x51, [3, 11, 2125, 2526]))
    write("fuzz_witmotion", "angle_regs", b"\x00" + packet(0x53, [100, -200, 300, 0x1234]) +
          packet(0x5F, [1, 2, 3, 4]) + packet(0x52, [0, 0, 0, 0]))


def ximu3():
    rows = (ROOT / "tests/fixtures/x-imu3/logged-673B204B-udp/Inertial.csv").read_text().splitlines()[1:4]
    ascii_lines = b"".join(b"I," + r.encode() + b"\n" for r in rows)
    write("fuzz_ximu3", "inertial_ascii", b"\x00" + ascii_lines)
    write("fuzz_ximu3", "temperature", b"\x00T,1,25.0000\n")
    write("fuzz_ximu3", "notification", b"\x00N,123,Hello, world\n")
    # Binary Inertial (C9) and Temperature (D4) from tests/unit/drivers/families/x_imu3_test.cpp.
    write("fuzz_ximu3", "inertial_binary", b"\x00" + bytes.fromhex("C9 40 42 0F 00 00 00 00 00") + bytes(20) +
          bytes.fromhex("00 00 80 3F 0A"))
    write("fuzz_ximu3", "temperature_binary", b"\x00" + bytes.fromhex("D4 40 42 0F 00 00 00 00 00 00 00 C8 41 0A"))
    write("fuzz_ximu3", "stuffed", b"\x00" + bytes.fromhex("45 DB DC 41 DB DD 0A"))
    commands = json.loads((ROOT / "tests/fixtures/x-imu3/logged-673B204B-udp/Command.json").read_text())
    write("fuzz_ximu3", "ping", b"\x00" + json.dumps(commands[0], separators=(",", ":")).encode() + b"\n")
    write("fuzz_ximu3", "calibration", b"\x00" + b'{"accelerometer_offset":[0.0,0.0,0.0]}\n'
          b'{"accelerometer_sensitivity":[1.0,1.0,1.0]}\n'
          b'{"accelerometer_misalignment":[1,0,0,0,1,0,0,0,1]}\n'
          b'{"accelerometer_offset":{"error":"Unable to write read-only setting"}}\n')


def text_stream():
    # Lines as tests/unit/drivers/text_stream_test.cpp and text_layouts_test.cpp use them.
    seeds = {
        "xyz_g": b"\x00" + b"0.01,-0.02,1.00\n0.00 0.00 1.00\n# comment\n\n",
        "time_xyz": b"\x00" + b"0.010,0.01,-0.02,1.00\n0.020;0.01;-0.02;1.00\n",
        "counts": b"\x13" + b"-12,-812,15032\n",
        "six_axis": b"\x01" + b"-12\t-812\t15032\t-447\t156\t-86\n",
        "i2cdevlib": b"\x13" + b"a/g:\t-12\t-812\t15032\t-447\t156\t-86\n",
        "labelled": b"\x13" + b"ax:296 ay:-442 az:17344 gx:1 gy:2 gz:3\nax=1 ay=2 az=3 t=5\n",
        "header": b"\x00" + b"ax,ay,az,gx,gy,gz\n",
        "mps2": b"\x02" + b"0.1,0.2,9.80665\n",
    }
    for name, data in seeds.items():
        write("fuzz_text_stream", name, data)


def varlink():
    calls = []
    for md in sorted((ROOT / "proto/control/examples").glob("*.md")):
        for m in re.finditer(r"^→ (\{.*\})\s*$", md.read_text(), re.M):
            calls.append(m.group(1).encode())
    for i, c in enumerate(calls[:24]):
        write("fuzz_varlink", f"example_{i:02d}", c + b"\0")
    write("fuzz_varlink", "pipelined", b"\0".join(calls[:3]) + b"\0")
    write("fuzz_varlink", "more_oneway",
          b'{"method":"io.calibd.Watch","parameters":{},"more":true}\0{"method":"x.y","oneway":true}\0')


def csv():
    for name, rel in {"mpu6050": "tests/fixtures/real/mpu6050-uncuyo/mpu6050_uncuyo.csv",
                      "xsens": "tests/fixtures/real/xsens-mti/xsens_mti.csv",
                      "ximu3": "tests/fixtures/x-imu3/logged-673B204B-udp/Inertial.csv"}.items():
        head = "\n".join((ROOT / rel).read_text().splitlines()[:12]) + "\n"
        write("fuzz_csv", name, b"\x00" + head.encode())
    write("fuzz_csv", "metadata_no_time", b"\x01" + b"\xef\xbb\xbfFs,100\r\nLogging Type,0\r\nax;ay;az\r\n"
          b"0.01;0.02;1.0\r\n0.01;0.02;1.0\r\n")
    write("fuzz_csv", "no_header_units", b"\x00" + b"t (ms)\tax (mg)\tay (mg)\taz (mg)\ttemp\n0\t1\t2\t1000\t25\n"
          b"10\t1\t2\t1000\t25\n")
    write("fuzz_csv", "bare", b"\x01" + b"1 2 3\n1  2  3\n\"4\" 5 nan\n")


def options():
    config = json.loads((ROOT / "dist/config/calibd.json").read_text())
    write("fuzz_options", "config_session", b"\x00" + json.dumps(config["session"]).encode())
    requests = []
    text = (ROOT / "proto/control/examples/session.md").read_text()
    for m in re.finditer(r'"method":"io\.calibd\.StartSession","parameters":(\{.*\})\}\s*$', text, re.M):
        requests.append(json.loads(m.group(1)))
    requests.append({"device": "calibd-wire:MOCK0001", "plan": "12", "model": "m12", "method": "lm",
                     "write": True, "thresholds": {"still_s": 1.0, "pose_timeout_s": 60}})
    requests.append({"plan": "custom", "poses": [{"name": "z up", "gravity": [0, 0, 1]},
                                                  {"name": "z down", "gravity": [0, 0, -1]}],
                     "g_mps2": 9.81, "tolerance_mg": 2})
    for i, r in enumerate(requests):
        write("fuzz_options", f"request_{i:02d}", b"\x01" + json.dumps(r).encode())
    write("fuzz_options", "stored", b"\x02" + json.dumps({"plan": "6", "model": "m6", "method": "closed_form",
                                                           "uid": 1000, "robust": False, "collect_s": 2}).encode())


if __name__ == "__main__":
    for gen in (wire, mavlink, witmotion, ximu3, text_stream, varlink, csv, options):
        gen()
