#!/usr/bin/env python3
"""Issue 16's goal 1: phongref's whole render against Embree's traversal
alone for the same rays, in one run.

For each thread count and scene, `phongref render SCENE --json` gives
render_s and the render's own primary and shadow ray counts; `phongref
bvh-bench MESH --backend embree --json` (a build with `--features
embree`) gives Embree 3's primary and shadow rates on the same mesh, at
the same thread count. Embree's time for the render's rays is
primary_rays / primary_rate + shadow_rays / shadow_rate; the ratio is
render_s over it (goal: at most 1). Renders and bvh-bench runs take
turns for --rounds rounds, so that a change of load falls on both; each
figure is the median over the rounds.

    benches/embree_ratio.py MESH.obj SCENE.toml [SCENE.toml ...] [--threads 1,2] [--rounds 3] [--reps 3]

$PHONGREF names the binary (default target/release/phongref, which must
be built with --features embree). docs/benchmarks.md has the figures and
the command that made them.
"""

import argparse
import json
import os
import statistics
import subprocess
import tempfile


def run_json(cmd):
    o = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(o.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    binary = os.environ.get("PHONGREF", "target/release/phongref")
    out = os.path.join(tempfile.gettempdir(), f"embree-ratio-{os.getpid()}.exr")
    for t in [int(x) for x in a.threads.split(",")]:
        renders = {s: [] for s in a.scenes}
        rates = []
        rays = {}
        for _ in range(a.rounds):
            b = run_json([binary, "bvh-bench", a.mesh, "--backend", "embree", "--threads", str(t),
                          "--reps", str(a.reps), "--json"])
            b = b[0] if isinstance(b, list) else b
            rates.append((b["primary_mrays"], b["shadow_mrays"]))
            for s in a.scenes:
                r = run_json([binary, "render", s, "--threads", str(t), "--json", "-o", out])
                renders[s].append(r["render_s"])
                rays[s] = (r["primary_rays"], r["shadow_rays"])
        primary = statistics.median(p for p, _ in rates)
        shadow = statistics.median(q for _, q in rates)
        for s in a.scenes:
            render_s = statistics.median(renders[s])
            p, q = rays[s]
            embree_s = p / (primary * 1e6) + q / (shadow * 1e6)
            ratio = render_s / embree_s
            if a.json:
                print(json.dumps({"scene": s, "threads": t, "render_s": render_s,
                                  "primary_rays": p, "shadow_rays": q,
                                  "embree_primary_mrays": primary, "embree_shadow_mrays": shadow,
                                  "embree_s": embree_s, "ratio": ratio}))
            else:
                print(f"{os.path.basename(s):<16} {t} thread{'s' if t > 1 else ' '}  "
                      f"render_s {render_s:.4f}  Embree {embree_s:.4f} s "
                      f"({p:,} primary at {primary:.2f} + {q:,} shadow at {shadow:.2f} Mrays/s)  "
                      f"ratio {ratio:.2f}")


if __name__ == "__main__":
    main()
