#!/usr/bin/env python3
"""phongref's rasterizer against Mesa llvmpipe on the same frames.

For each mesh: the scene of benches/scenes/framed.py (the mesh framed as
docs/bvh-bench.md frames it, a point and a directional light, one glossy
material, 1024 x 1024), drawn by `phongref raster --mode M --repeat N
--json` and by benches/llvmpipe/llvmpipe.c (OSMesa, fixed-function GL for
flat and gouraud, a per-fragment GLSL Blinn-Phong shader for phong), with
LP_NUM_THREADS and phongref's --threads both set to --threads. The two
take turns --rounds times, so that a change of load falls on both; each
figure is the median over the rounds of each run's median frame time.

    benches/llvmpipe/compare.py MESH.obj [MESH.obj ...] [--modes flat,gouraud,phong]
        [--threads 2] [--rounds 3] [--frames 21] [--float] [--json]

Needs the release binary (cargo build --release; $PHONGREF names another)
and libosmesa6-dev (the program is compiled into out/bin/llvmpipe).
docs/benchmarks.md has the figures and the command that made them.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def build_llvmpipe():
    exe = os.path.join(ROOT, "out", "bin", "llvmpipe")
    src = os.path.join(HERE, "llvmpipe.c")
    if not os.path.exists(exe) or os.path.getmtime(exe) < os.path.getmtime(src):
        os.makedirs(os.path.dirname(exe), exist_ok=True)
        subprocess.run(["cc", "-O2", "-o", exe, src, "-lOSMesa", "-lm"], check=True)
    return exe


def run_json(cmd, env=None):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--modes", default="flat,gouraud,phong")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=21)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--float", action="store_true", help="llvmpipe renders into a float buffer")
    ap.add_argument("--json", action="store_true", help="one JSON object per mesh and mode")
    a = ap.parse_args()

    phongref = os.environ.get("PHONGREF", os.path.join(ROOT, "target", "release", "phongref"))
    llvmpipe = build_llvmpipe()
    env = dict(os.environ, LP_NUM_THREADS=str(a.threads))
    scenes = os.path.join(ROOT, "out", "scenes")
    os.makedirs(scenes, exist_ok=True)
    rows = []
    for mesh in a.meshes:
        name = os.path.splitext(os.path.basename(mesh))[0]
        scene = os.path.join(scenes, f"{name}-framed.toml")
        subprocess.run(
            [os.path.join(ROOT, "benches", "scenes", "framed.py"), mesh, scene, "--size", str(a.size)],
            check=True,
        )
        for mode in a.modes.split(","):
            ours, theirs, tris = [], [], None
            for _ in range(a.rounds):
                exr = os.path.join(ROOT, "out", "llvmpipe", f"{name}-{mode}.exr")
                os.makedirs(os.path.dirname(exr), exist_ok=True)
                p = run_json([phongref, "raster", scene, "--mode", mode, "--repeat", str(a.frames),
                              "--threads", str(a.threads), "--json", "-o", exr])
                ours.append(p["frame_ms"])
                tris = p["triangles"]
                covered = (p["pixels_shaded"], None)
                cmd = [llvmpipe, mesh, mode, "--size", str(a.size), "--frames", str(a.frames)]
                g = run_json(cmd + (["--float"] if a.float else []), env)
                theirs.append(g["median_ms"])
                # Both drew the same frame: nearly the same pixels covered
                # (llvmpipe counts those not black, and its fill rule and
                # f32 arithmetic differ at the silhouette).
                covered = (covered[0], g["lit_pixels"])
            row = {
                "mesh": name,
                "triangles": tris,
                "mode": mode,
                "phongref_ms": statistics.median(ours),
                "llvmpipe_ms": statistics.median(theirs),
                "ratio": statistics.median(ours) / statistics.median(theirs),
                "phongref_pixels": covered[0],
                "llvmpipe_pixels": covered[1],
                "threads": a.threads,
                "rounds": a.rounds,
            }
            rows.append(row)
            if a.json:
                print(json.dumps(row))
            else:
                print(f"{name:<12} {tris:>8} {mode:<8} phongref {row['phongref_ms']:8.2f} ms"
                      f"  llvmpipe {row['llvmpipe_ms']:8.2f} ms  ratio {row['ratio']:.2f}"
                      f"  pixels {covered[0]} / {covered[1]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
