#!/usr/bin/env python3
"""Two phongref builds against each other on one scene, in one run: the
runs alternate (A, B, A, B, ...) so that a change of load on a shared
machine falls on both, and each figure is the median over the rounds.

    benches/ab.py A_BIN B_BIN SCENE raster MODE [--rounds 5] [--threads 2] [--frames 15]
    benches/ab.py A_BIN B_BIN SCENE render [--rounds 5] [--threads 1]
    benches/ab.py A_BIN B_BIN SCENE (raster MODE | render) --callgrind

`raster` compares the median frame time (`raster --repeat FRAMES
--json`'s frame_ms), `render` the render time (`render --json`'s
render_s). With --callgrind it counts instructions instead, once each
(valgrind; one thread; `raster`: per frame, the difference of 7 frames
and 2 over 5, `render`: the whole process): reproducible however busy
the machine.
docs/benchmarks.md gives the figures this printed and the commands.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import tempfile


def command(binary, a, out):
    if a.what == "raster":
        return [binary, "raster", a.scene, "--mode", a.mode, "--repeat", str(a.frames),
                "--threads", str(a.threads), "--json", "-o", out]
    return [binary, "render", a.scene, "--threads", str(a.threads), "--json", "-o", out]


def timed(binary, a, out):
    o = subprocess.run(command(binary, a, out), capture_output=True, text=True, check=True)
    j = json.loads(o.stdout)
    return j["frame_ms"] if a.what == "raster" else j["render_s"]


def collected(binary, a, frames, out):
    a1 = argparse.Namespace(**{**vars(a), "threads": 1, "frames": frames})
    vg = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null"]
    o = subprocess.run(vg + command(binary, a1, out), capture_output=True, text=True, check=True)
    return int(re.search(r"Collected : (\d+)", o.stderr).group(1))


def instructions(binary, a, out):
    if a.what == "render":
        return collected(binary, a, 1, out)
    # A frame's own: the difference of 7 frames and 2, over 5 (loading the
    # scene and writing the image cancel out; the frames run on rayon's
    # threads, which valgrind's per-function toggles would not follow).
    return (collected(binary, a, 7, out) - collected(binary, a, 2, out)) // 5


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("scene")
    ap.add_argument("what", choices=["raster", "render"])
    ap.add_argument("mode", nargs="?", default="gouraud")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--callgrind", action="store_true")
    a = ap.parse_args()
    if a.threads is None:
        a.threads = 2 if a.what == "raster" else 1
    out = os.path.join(tempfile.gettempdir(), f"ab-{os.getpid()}.exr")
    what = f"{a.scene} {a.what}" + (f" {a.mode}" if a.what == "raster" else "")
    if a.callgrind:
        ia, ib = instructions(a.a, a, out), instructions(a.b, a, out)
        print(f"{what}: instructions A {ia:,} B {ib:,} B/A {ib / ia:.3f}")
        return
    ta, tb = [], []
    for _ in range(a.rounds):
        ta.append(timed(a.a, a, out))
        tb.append(timed(a.b, a, out))
    ma, mb = statistics.median(ta), statistics.median(tb)
    unit = "ms" if a.what == "raster" else "s"
    print(f"{what}, {a.threads} threads, median of {a.rounds}: A {ma:.4g} {unit} B {mb:.4g} {unit} B/A {mb / ma:.3f}")


if __name__ == "__main__":
    main()
