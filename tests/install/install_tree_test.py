#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""install_tree_test: a DESTDIR install gives exactly the tree docs/install.md lists, the systemd
units pass `systemd-analyze verify`, the udev rules are well formed, and `uninstall` removes it all.

Usage: install_tree_test.py SOURCE_DIR BUILD_DIR
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

UDEV_KEYS = {"ACTION", "SUBSYSTEM", "SUBSYSTEMS", "KERNEL", "KERNELS", "ATTR", "ATTRS", "ENV", "TAG", "GROUP",
             "MODE", "SYMLINK", "GOTO", "LABEL", "DRIVER", "DRIVERS", "OWNER", "RUN"}
UDEV_PAIR = re.compile(r'\s*([A-Z]+)(\{[^}]+\})?\s*(==|!=|\+=|-=|:=|=)\s*"([^"]*)"\s*(,|$)')


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def expected_tree(source_dir):
    text = open(os.path.join(source_dir, "docs", "install.md"), encoding="utf-8").read()
    m = re.search(r"<!-- install-tree -->\s*```\n(.*?)```\s*<!-- /install-tree -->", text, re.S)
    if not m:
        fail("docs/install.md has no <!-- install-tree --> block")
    return sorted(line.strip() for line in m.group(1).splitlines() if line.strip())


def staged_tree(root):
    out = []
    for d, _, files in os.walk(root):
        for f in files:
            out.append(os.path.relpath(os.path.join(d, f), root))
    return sorted(out)


def check_udev_rules(path):
    """Checks the rules with `udevadm verify` where it exists, else parses every rule line."""
    if shutil.which("udevadm"):
        probe = subprocess.run(["udevadm", "verify", "--help"], capture_output=True, text=True)
        if probe.returncode == 0:
            r = subprocess.run(["udevadm", "verify", path], capture_output=True, text=True)
            if r.returncode != 0:
                fail(f"udevadm verify: {r.stdout}{r.stderr}")
            print("udevadm verify: ok")
            return
    logical, rules = "", 0
    for raw in open(path, encoding="utf-8"):
        line = raw.rstrip("\n")
        if line.endswith("\\"):
            logical += line[:-1]
            continue
        logical += line
        stripped = logical.strip()
        logical = ""
        if not stripped or stripped.startswith("#"):
            continue
        pos = 0
        while pos < len(stripped):
            m = UDEV_PAIR.match(stripped, pos)
            if not m:
                fail(f"70-calibd.rules: cannot parse at: {stripped[pos:]!r}")
            if m.group(1) not in UDEV_KEYS:
                fail(f"70-calibd.rules: unknown key {m.group(1)}")
            pos = m.end()
        rules += 1
    print(f"udev rules parsed: {rules} rules (this udevadm has no 'verify')")


def verify_units(stage):
    """systemd-analyze verify on the staged units. The units name their programs by installed path
    (/usr/sbin/calibd), which this machine does not have, so a copy points them at the staged
    binaries; everything else is verified as installed, against the host's own unit tree."""
    unit_dir = os.path.join(stage, "usr/lib/systemd/system")
    check_dir = tempfile.mkdtemp(prefix="calibd-units-")
    try:
        for unit in ("calibd.socket", "calibd.service"):
            text = open(os.path.join(unit_dir, unit), encoding="utf-8").read()
            text = re.sub(r"(Exec\w+=)(/usr/s?bin/)", lambda m: m.group(1) + stage + m.group(2), text)
            open(os.path.join(check_dir, unit), "w", encoding="utf-8").write(text)
        units = [os.path.join(check_dir, u) for u in ("calibd.socket", "calibd.service")]
        r = subprocess.run(["systemd-analyze", "verify", "--man=no", *units], capture_output=True, text=True)
        findings = [l for l in (r.stdout + r.stderr).splitlines() if "calibd" in l]
        if r.returncode != 0 or findings:
            fail("systemd-analyze verify:\n" + (r.stdout + r.stderr))
        print("systemd-analyze verify: ok")
    finally:
        shutil.rmtree(check_dir, ignore_errors=True)


def main():
    source_dir, build_dir = sys.argv[1], sys.argv[2]
    stage = tempfile.mkdtemp(prefix="calibd-install-")
    try:
        env = dict(os.environ, DESTDIR=stage)
        r = subprocess.run(["cmake", "--install", build_dir], env=env, capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"cmake --install: {r.stdout}{r.stderr}")
        got, want = staged_tree(stage), expected_tree(source_dir)
        if got != want:
            fail("installed tree differs from docs/install.md:\n  missing: %s\n  extra: %s" %
                 (sorted(set(want) - set(got)), sorted(set(got) - set(want))))
        print(f"tree: {len(got)} files as documented")

        for page in ("usr/share/man/man8/calibd.8", "usr/share/man/man1/calibctl.1", "usr/share/man/man1/mock_device.1"):
            text = open(os.path.join(stage, page), encoding="utf-8", errors="replace").read()
            if ".SH DESCRIPTION" not in text or "\\-\\-" not in text:
                fail(f"{page}: no DESCRIPTION or no options")

        if shutil.which("systemd-analyze"):
            verify_units(stage)
        else:
            print("systemd-analyze not installed: unit check skipped")

        check_udev_rules(os.path.join(stage, "usr/lib/udev/rules.d/70-calibd.rules"))

        r = subprocess.run(["cmake", "--build", build_dir, "--target", "uninstall"], env=env,
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"uninstall: {r.stdout}{r.stderr}")
        left = staged_tree(stage)
        if left:
            fail(f"uninstall left files: {left}")
        print("uninstall: every installed file removed")
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    print("install_tree_test: 1 passed, 0 failed")


if __name__ == "__main__":
    main()
