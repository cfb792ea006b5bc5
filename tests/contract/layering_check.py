#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# The daemon's layering rule, checked: no source file under daemon/ includes a header of a
# layer above its own (docs/architecture.md §layers). A header is recognised by its
# "calib/<module>/..." path or, for the control layer's flat headers, by its file name.
# Usage: layering_check.py SOURCE_DIR   (exit 1 and one line per violation on failure)
import pathlib
import re
import sys

# layer -> the daemon layers it may include (besides itself). Non-daemon libraries
# (calib/proto, calib/drivers, calib/solver, calib/result.hpp) are below every layer.
ALLOWED = {
    "runtime": set(),
    "signal": set(),
    "store": set(),
    "flash": {"runtime", "signal"},
    "session": {"flash", "signal", "runtime"},
    "pool": {"runtime"},
    "control": {"runtime"},
    "service": {"session", "flash", "signal", "runtime", "store", "pool", "control"},
    "main": {"service", "session", "flash", "signal", "runtime", "store", "pool", "control"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.M)


def layer_of(path: pathlib.Path, daemon: pathlib.Path) -> str | None:
    rel = path.relative_to(daemon)
    if rel.parts[0] == "main.cpp":
        return "main"
    return rel.parts[0] if rel.parts[0] in ALLOWED else None


def main() -> int:
    daemon = pathlib.Path(sys.argv[1]) / "daemon"
    sources = [p for p in daemon.rglob("*") if p.suffix in (".hpp", ".cpp", ".in") and layer_of(p, daemon)]
    # Flat (non calib/...) header names -> their layer, e.g. "varlink_server.hpp" -> control.
    by_name = {p.name: layer_of(p, daemon) for p in sources if p.suffix == ".hpp" and "include" not in p.parts}
    violations = []
    checked = 0
    for src in sorted(sources):
        own = layer_of(src, daemon)
        for inc in INCLUDE.findall(src.read_text(encoding="utf-8")):
            checked += 1
            parts = inc.split("/")
            if len(parts) >= 3 and parts[0] == "calib" and parts[1] in ALLOWED:
                target = parts[1]
            else:
                target = by_name.get(parts[-1])
            if target is None or target == own:
                continue
            if target not in ALLOWED[own]:
                violations.append(f"{src.relative_to(daemon.parent)}: layer '{own}' includes '{inc}' of layer '{target}'")
    for v in violations:
        print(v)
    print(f"layering: {len(sources)} files, {checked} includes, {len(violations)} violations")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
