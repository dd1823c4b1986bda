#!/usr/bin/env bash
# Side by side: builds an older revision of vkshade into its own target
# folder, then renders the same scenes with both binaries in one run,
# alternating, and prints each case's times and the ratio old / new.
#
#   bash benches/compare.sh [OLD_REV] [OUT_DIR]
#
# OLD_REV defaults to f9e67c5 (before the kernel work of issue 9). The old
# revision is checked out with `git worktree` under OUT_DIR and built by
# benches/old-build.sh against the system's glslang, in minutes. Each case is rendered
# ROUNDS times (default 5) by each binary in turn (CASES, a regular
# expression, picks cases by name), so that both see the
# same machine; the figures are the median and the fastest run. The
# machine is shared and noisy (10-30% between runs of one binary), so read
# ratios, not absolute times.
set -euo pipefail
cd "$(dirname "$0")/.."
old_rev=${1:-f9e67c5}
out=${2:-target/compare}
rounds=${ROUNDS:-5}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/vkshade-target}"
mkdir -p "$out"
out=$(cd "$out" && pwd)

echo "== building this tree"
cargo build --release --quiet
new="$CARGO_TARGET_DIR/release/vkshade"

echo "== building $old_rev"
old=$(bash benches/old-build.sh "$old_rev" "$out")

# name | scene | extra flags | what the ratio is of (device or wall)
cases=(
    "unculled Phong points, 1920x1080 x 256|benches/scenes/points-256.json||device"
    "unculled Phong spots, 1920x1080 x 256|benches/scenes/spots-256.json||device"
    "unculled Blinn-Phong points, 1920x1080 x 256|benches/scenes/blinn-256.json||device"
    "65,536 ranged points, 1920x1080, culled|benches/scenes/ranged-65536.json||device"
    "no lights, 1920x1080|benches/scenes/no-lights.json||device"
    "the demo, 1280x720, 372 lights|examples/demo.json||device"
    "1,048,576 ranged lights, whole render with preview|benches/scenes/million.json|--preview $out/million.png|wall"
)

run() { # binary scene flags... -> "device_ms wall_ms evaluations cull_ms"
    local bin=$1 scene=$2
    shift 2
    "$bin" render "$scene" -o "$out/frame.exr" --json "$@" | python3 -c '
import json, sys
s = json.load(sys.stdin)
f = s.get("stats") or {}
print(s["device_time_ms"], s["wall_time_ms"], f.get("light_evaluations", 0), f.get("cull_time_ns", 0) / 1e6)'
}

stats() { # numbers on stdin -> "median min", with $1 decimals (default 1)
    python3 -c "
import sys, statistics as st
v = [float(x) for x in sys.stdin.read().split()]
print(f'{st.median(v):.${1:-1}f} {min(v):.${1:-1}f}')"
}

printf '%-58s %9s %9s %9s %9s %8s\n' "case (what is timed)" "old med" "old min" "new med" "new min" "old/new"
rates=()
for case in "${cases[@]}"; do
    IFS='|' read -r name scene flags what <<< "$case"
    [[ "$name" =~ ${CASES:-.} ]] || continue
    old_t=() new_t=() new_rate=() new_rate_cull=()
    # One untimed round first: each binary's pipelines compiled once into
    # Mesa's shader cache, as in any later run.
    # shellcheck disable=SC2086
    run "$old" "$scene" $flags > /dev/null
    # shellcheck disable=SC2086
    run "$new" "$scene" $flags > /dev/null
    for _ in $(seq "$rounds"); do
        # shellcheck disable=SC2086
        read -r d w e c <<< "$(run "$old" "$scene" $flags)"
        old_t+=("$([ "$what" = wall ] && echo "$w" || echo "$d")")
        # shellcheck disable=SC2086
        read -r d w e c <<< "$(run "$new" "$scene" $flags)"
        new_t+=("$([ "$what" = wall ] && echo "$w" || echo "$d")")
        new_rate+=("$(python3 -c "print($e / $d / 1e6 if $e > 0 else 0)")")
        new_rate_cull+=("$(python3 -c "print($e / ($d + $c) / 1e6 if $e > 0 else 0)")")
    done
    read -r om omin <<< "$(printf '%s\n' "${old_t[@]}" | stats)"
    read -r nm nmin <<< "$(printf '%s\n' "${new_t[@]}" | stats)"
    ratio=$(python3 -c "print(f'{$om / $nm:.2f}x')")
    printf '%-58s %9s %9s %9s %9s %8s\n' "$name ($what)" "$om" "$omin" "$nm" "$nmin" "$ratio"
    if [ "$(printf '%s\n' "${new_rate[@]}" | head -1)" != "0" ]; then
        read -r r _ <<< "$(printf '%s\n' "${new_rate[@]}" | stats 3)"
        read -r rc _ <<< "$(printf '%s\n' "${new_rate_cull[@]}" | stats 3)"
        rates+=("$(printf '%-58s %9s %13s' "$name" "$r" "$rc")")
    fi
done
echo
echo "== the new build's light evaluations per second (median), in 1e9"
printf '%-58s %9s %13s\n' "case" "device" "device+cull"
printf '%s\n' "${rates[@]}"
