#!/usr/bin/env python3
"""Writes a phongref scene that frames an OBJ mesh as docs/bvh-bench.md's
workloads do: with bmin, bmax the box of the mesh's vertices, c its centre
and r its half diagonal, the eye at c + r (0, 0.3, 2.5) looking at c, up
+y, fov_y 45, near 0.05 r, far 10 r. Lights: a point light at
c + r (1.5, 2.5, 1.5) and a directional light along (-0.3, -1, -0.5)
(or, with --rect N, one rect light of N samples above the mesh); one
glossy material; with --plane, a floor under the mesh.

The scene names the mesh as meshes/<file name>, a symlink next to the
scene that this script makes: the scene text (and so the EXR, which
carries its SHA-256) does not depend on where the mesh lives.

    benches/scenes/framed.py MESH OUT.toml [--size N] [--plane] [--rect N]

The scenes of docs/benchmarks.md: `benches/hashes.sh` and
`benches/llvmpipe/compare.py` run this.
"""

import argparse
import math
import os


def bounds(path):
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                p = [float(x) for x in line.split()[1:4]]
                lo = [min(a, b) for a, b in zip(lo, p)]
                hi = [max(a, b) for a, b in zip(hi, p)]
    return lo, hi


def vec(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--plane", action="store_true")
    ap.add_argument("--rect", type=int, default=0, metavar="SAMPLES")
    a = ap.parse_args()

    lo, hi = bounds(a.mesh)
    c = [(x + y) / 2 for x, y in zip(lo, hi)]
    r = math.dist(lo, hi) / 2
    at = lambda k: [c[i] + r * k[i] for i in range(3)]
    name = os.path.basename(a.mesh)
    folder = os.path.dirname(os.path.abspath(a.out))
    os.makedirs(os.path.join(folder, "meshes"), exist_ok=True)
    link = os.path.join(folder, "meshes", name)
    if os.path.lexists(link):
        os.remove(link)
    os.symlink(os.path.abspath(a.mesh), link)

    s = f"""# {name} framed as docs/bvh-bench.md's workloads (benches/scenes/framed.py)
[camera]
eye = {vec(at([0.0, 0.3, 2.5]))}
look_at = {vec(c)}
up = [0.0, 1.0, 0.0]
fov_y = 45.0
width = {a.size}
height = {a.size}
near = {0.05 * r!r}
far = {10.0 * r!r}

[render]
ambient = [0.1, 0.1, 0.1]
"""
    if a.rect:
        e = r
        s += f"""
[[light]]
kind = "rect"
corner = {vec(at([-0.5, 2.5, -0.5]))}
edge_u = {vec([e, 0.0, 0.0])}
edge_v = {vec([0.0, 0.0, e])}
color = [1.0, 1.0, 1.0]
samples = {a.rect}
"""
    else:
        s += f"""
[[light]]
kind = "point"
position = {vec(at([1.5, 2.5, 1.5]))}
color = [0.8, 0.8, 0.8]

[[light]]
kind = "directional"
direction = [-0.3, -1.0, -0.5]
color = [0.4, 0.4, 0.4]
"""
    s += f"""
[[material]]
name = "m"
ka = [0.2, 0.2, 0.2]
kd = [0.7, 0.6, 0.5]
ks = [0.5, 0.5, 0.5]
shininess = 30.0

[[object]]
mesh = "meshes/{name}"
material = "m"
"""
    if a.plane:
        s += f"""
[[object]]
shape = "plane"
center = {vec([c[0], lo[1], c[2]])}
normal = [0.0, 1.0, 0.0]
size = {vec([8 * r, 8 * r])}
material = "m"
"""
    with open(a.out, "w") as f:
        f.write(s)


if __name__ == "__main__":
    main()
