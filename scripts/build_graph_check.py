#!/usr/bin/env python3
"""The README's two commands build one dependency graph: every package the demo's build
(`cargo run --release`) compiles has the same features in the tests' build
(`cargo test --workspace --release`), so the tests reuse the demo's build instead of
compiling arrow, parquet and every datagrace crate a second time (docs/performance.md,
"Building from a fresh clone"). Exit 1 naming each package whose features differ."""

import re
import subprocess
import sys
from collections import defaultdict

FEATURE = re.compile(r'^(\S+) feature "([^"]+)"')
PACKAGE = re.compile(r"^(\S+) v\d")


def features(*args: str) -> dict[str, set[str]]:
    out = subprocess.run(
        ["cargo", "tree", "--locked", "--prefix", "none", "-e", *args],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    found: dict[str, set[str]] = defaultdict(set)
    for line in out.splitlines():
        if m := FEATURE.match(line):
            found[m[1]].add(m[2])
        elif m := PACKAGE.match(line):
            found[m[1]]
    return found


def main() -> int:
    demo = features("features,no-dev", "-p", "datagrace")
    tests = features("features", "--workspace")
    # The root's own features are the command line's (`default` there, `full` as the
    # Python package asks); what is built from it is the same.
    demo.pop("datagrace")
    differ = {
        name: (demo[name], tests[name])
        for name in demo
        if demo[name] != tests.get(name, demo[name])
    }
    for name, (d, t) in sorted(differ.items()):
        print(
            f"{name}: the tests' build adds {sorted(t - d)}, drops {sorted(d - t)}: "
            "ask for the same features in the root Cargo.toml (see getrandom, once_cell, syn)",
            file=sys.stderr,
        )
    if differ:
        return 1
    print(f"one graph: {len(demo)} packages of the demo's build, each with the tests' features")
    return 0


if __name__ == "__main__":
    sys.exit(main())
