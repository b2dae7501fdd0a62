#!/usr/bin/env python3
"""The rig boundary (docs/hardware.md): the flight software and the executive reach the rig only
through the Hardware interface, the calibration and the shared vocabulary, never the simulator.

`scripts/boundary-check.py platform/src` prints every `crate::sim` / `super::...::sim` path in
a module under fsw/ or executive/ (tests and benches aside: tests.rs files, `#[cfg(test)]`
modules at a file's end) and exits 1 if there is one. Comments do not count.
"""
import os, re, sys

root = sys.argv[1] if len(sys.argv) > 1 else "platform/src"
guarded = ("fsw", "executive")
bad = []
for top in guarded:
    for dp, _, fs in os.walk(os.path.join(root, top)):
        for f in fs:
            if not f.endswith(".rs") or f == "tests.rs" or os.path.basename(dp) == "tests":
                continue
            path = os.path.join(dp, f)
            text = open(path, encoding="utf-8").read()
            # Test modules at the end of a file are tests.
            cut = re.search(r"^#\[cfg\(test\)\]\s*\nmod tests", text, re.M)
            if cut:
                text = text[: cut.start()]
            for n, line in enumerate(text.split("\n"), 1):
                code = re.sub(r"//.*", "", line)
                if re.search(r"\bcrate::sim\b|\bplatform::sim\b|\bsuper::(super::)*sim\b", code):
                    bad.append(f"{path}:{n}: {line.strip()}")
for b in bad:
    print(b)
if bad:
    print(f"boundary-check: {len(bad)} import(s) of the simulator in the flight software or the executive", file=sys.stderr)
    sys.exit(1)
print(f"boundary-check: {', '.join(guarded)} do not import the simulator")
