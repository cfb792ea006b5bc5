#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Prints the main job's outcome: the fitted parameters, their 1σ and the mock's truth.

Usage: demo_report.py RESULT.json DEVICE_INFO.json TRUTH.json
Exits non-zero when the calibration was not written and verified.
"""
import json
import sys


def main() -> int:
    result = json.load(open(sys.argv[1]))
    info = json.load(open(sys.argv[2]))
    truth = json.load(open(sys.argv[3]))
    dev = result["devices"][0]
    fit = dev["result"]
    print(f"session {result['session']}  wall time {result['wall_s']:.1f} s")
    print(f"device {dev['id']}  serial {dev['serial']}  model {fit['model']}  method {fit['method']}")
    print(f"{'parameter':<10}{'fitted':>16}{'1 sigma':>12}{'truth':>16}{'error/sigma':>13}")
    worst = 0.0
    for i in range(3):
        for j in range(3):
            f, s, t = fit["matrix"][i][j], fit["matrix_std"][i][j], truth["matrix"][i][j]
            if s == 0:  # held at zero by the model's gauge (m9: K lower-triangular)
                print(f"K[{i}][{j}]    {f:>16.9f}{'fixed':>12}{t:>16.9f}{'-':>13}")
                continue
            z = abs(f - t) / s
            worst = max(worst, z)
            print(f"K[{i}][{j}]    {f:>16.9f}{s:>12.2e}{t:>16.9f}{z:>13.2f}")
    for i in range(3):
        f, s, t = fit["bias"][i], fit["bias_std"][i], truth["bias"][i]
        z = abs(f - t) / s if s > 0 else float("nan")
        worst = max(worst, z)
        print(f"b[{i}]       {f:>16.3f}{s:>12.3f}{t:>16.3f}{z:>13.2f}")
    print(f"RMS(|a|-g) before {fit['rms_norm_error_before']:.5f} m/s², after {fit['rms_norm_error_after']:.6f} m/s²")
    print(f"verdict: {'accepted' if fit['accepted'] else 'rejected'}  reasons: {fit.get('reasons', [])}")
    print(f"written: {dev['written']}  verified: {dev['verified']}  generation: {dev['generation']}"
          f"  error: {dev['error']}")
    cal = info.get("calibration")
    print(f"device flash now holds generation {cal['generation'] if cal else None}")
    print(f"largest |fitted - truth| / sigma over the parameters: {worst:.2f}")
    ok = dev["written"] and dev["verified"] and cal is not None and cal["generation"] == dev["generation"]
    print("MAIN JOB: OK" if ok else "MAIN JOB: FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
