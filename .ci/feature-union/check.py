#!/usr/bin/env python3
"""Checks that the Python module's CI build can reuse `cargo test`'s crates.

In one workspace, with one lock file and one set of profiles, cargo
compiles a crate once for two builds only when the crate gets the same
features in both. This compares, for every crate that both `cargo test`'s
dependency graph and the module's (with its `ci` feature) hold, the
features `cargo tree` resolves. It exits 1 naming the crates that differ:
add their missing features to .ci/feature-union/Cargo.toml.
"""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINE = re.compile(r"(\S+ v\S+)(?: \([^)]*\))*? \[(.*)\]$")


def graph(package, edges, *extra):
    """{"name version": {frozenset(features), ...}} of one build's graph
    (a crate built for the host and for the target may appear twice)."""
    out = subprocess.run(
        ["cargo", "tree", "--locked", "-p", package, "--prefix", "none",
         "-e", edges, "-f", "{p} [{f}]", *extra],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    crates = {}
    for line in out.splitlines():
        match = LINE.match(line.replace(" (*)", "").strip())
        if match:
            crate, features = match.groups()
            found = frozenset(f for f in features.split(",") if f)
            crates.setdefault(crate, set()).add(found)
    return crates


def shown(sets):
    """Feature sets as sorted lists, for the message."""
    return sorted(map(sorted, sets))


def main():
    tests = graph("phongref", "normal,build,dev")
    module = graph("phongref-python", "normal,build", "--features", "ci")
    differ = [c for c in sorted(set(tests) & set(module)) if tests[c] != module[c]]
    for crate in differ:
        print(f"feature-union: {crate}: {shown(tests[crate])} for `cargo test`, "
              f"{shown(module[crate])} for the Python module", file=sys.stderr)
    if differ:
        print("feature-union: the module's build would compile these crates, and "
              "every crate above them, again: add the missing features to "
              ".ci/feature-union/Cargo.toml", file=sys.stderr)
        return 1
    print(f"feature-union: the Python module's build shares all "
          f"{len(set(tests) & set(module))} crates it has in common with `cargo test`")
    return 0


if __name__ == "__main__":
    sys.exit(main())
