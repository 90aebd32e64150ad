#!/bin/sh
# The SHA-256 (benches/exrhash.py: independent of the header attributes'
# order, which the exr crate varies from run to run) of the EXR of every
# reference scene (reference/*.toml) and of the
# two dragon scenes of docs/benchmarks.md (benches/scenes/framed.py: the
# mesh framed as bvh-bench frames it, on a floor, 1024 x 1024 under a
# point and a directional light; and 512 x 512 under a 16-sample rect
# light), rendered by the release binary, and the rasterizer's images of
# the same scenes in its three modes. A change that must not change
# any answer keeps every line of this output.
#
#   benches/hashes.sh [DRAGON.obj] > out/hashes.txt
#
# The mesh comes from the argument or $PHONGREF_DRAGON; without one the
# dragon scenes are skipped (with a line saying so). $PHONGREF names the
# binary (default target/release/phongref).
set -eu
bin=${PHONGREF:-target/release/phongref}
mesh=${1:-${PHONGREF_DRAGON:-}}
out=out/hashes
mkdir -p "$out" out/scenes
for scene in reference/*.toml; do
    name=$(basename "$scene" .toml)
    "$bin" render "$scene" -o "$out/$name.exr" >/dev/null
    # The rasterizer's images too: its speed work must keep them as well.
    for mode in flat gouraud phong; do
        "$bin" raster "$scene" --mode $mode -o "$out/$name-raster-$mode.exr" >/dev/null
    done
done
if [ -n "$mesh" ]; then
    here=$(dirname "$0")
    "$here/scenes/framed.py" "$mesh" out/scenes/dragon.toml --plane
    "$here/scenes/framed.py" "$mesh" out/scenes/dragon_rect.toml --plane --size 512 --rect 16
    for scene in dragon dragon_rect; do
        "$bin" render "out/scenes/$scene.toml" -o "$out/$scene.exr" >/dev/null
    done
    for mode in flat gouraud phong; do
        "$bin" raster out/scenes/dragon.toml --mode $mode -o "$out/dragon-raster-$mode.exr" >/dev/null
    done
else
    echo "# no dragon mesh given (argument or PHONGREF_DRAGON): dragon scenes skipped"
fi
cd "$out" && "../../$(dirname "$0")/exrhash.py" ./*.exr
