#!/usr/bin/env python3
"""SHA-256 of EXR files, independent of the order of their header
attributes: the exr crate writes the attributes of a header from a hash
map, in an order that changes from run to run, so the bytes of two writes
of the same image differ. This hashes the magic and version, then every
attribute (name, type, value) sorted by name, then everything after the
header (offset tables and pixel chunks, whose positions do not depend on
the order). Equal hashes: the same pixels and the same attributes.

    benches/exrhash.py FILE.exr [...]    # prints "HASH  FILE" lines
"""

import hashlib
import struct
import sys


def cstring(b, at):
    end = b.index(b"\0", at)
    return b[at:end], end + 1


def canonical_sha256(path):
    b = open(path, "rb").read()
    if b[:4] != b"\x76\x2f\x31\x01":
        raise SystemExit(f"{path}: not an OpenEXR file")
    at, attrs = 8, []
    while b[at] != 0:
        name, at = cstring(b, at)
        kind, at = cstring(b, at)
        (size,) = struct.unpack_from("<i", b, at)
        at += 4
        attrs.append((name, kind, b[at:at + size]))
        at += size
    h = hashlib.sha256(b[:8])
    for name, kind, value in sorted(attrs):
        h.update(name + b"\0" + kind + b"\0" + struct.pack("<i", len(value)) + value)
    h.update(b[at:])
    return h.hexdigest()


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(f"{canonical_sha256(p)}  {p}")
