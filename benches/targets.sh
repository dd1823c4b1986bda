#!/usr/bin/env bash
# The measurements behind the README's Performance section and issue 4's
# targets, in one run. Usage: bash benches/targets.sh [OUT_DIR]
# Run it on a quiet machine: every figure is a median of several runs.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/bench}
mkdir -p "$out"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/vkshade-target}"
cargo build --release --quiet
vk="$CARGO_TARGET_DIR/release/vkshade"

echo "== 1, 2: unculled Phong points, 1920x1080 x 256, with the oracle and the rooflines"
"$vk" bench --lights 256 --resolution 1920x1080 --ranged no --culling off --runs 3 --cpu-budget 1e10 --roofline --json "$out/unculled-256.json"

echo "== 3: constant density, culled, 1920x1080"
"$vk" bench --no-cpu --lights 4096,65536,1048576 --resolution 1920x1080 --ranged yes --culling host --runs 3 --json "$out/density.json"

echo "== 4: 65536 ranged lights, culled against --no-culling (480x270: unculled 1080p takes minutes per frame)"
"$vk" bench --no-cpu --lights 65536 --resolution 480x270 --ranged yes --culling host,off --runs 1 --warmup 1 --budget 2e10 --json "$out/culling-65536.json"

echo "== 5: a whole render of a 1,048,576-light light_sets scene at 1920x1080, EXR written"
/usr/bin/time -f "wall %e s, peak RSS %M KiB" "$vk" render benches/scenes/million.json -o "$out/million.exr" --preview "$out/million.png"

echo "== sweep for the plot"
"$vk" bench --runs 3 --json "$out/sweep.json" --plot "$out/sweep.png"
