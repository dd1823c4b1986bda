#!/usr/bin/env bash
# The host side of many-light frames (issue 23), side by side with an older
# revision in one run: host culling at 1M and 65,536 ranged points, light
# generation, the whole render of the 1M-light frame from a ZIP EXR
# G-buffer, what the lights cost against a light-free render at 1M and at
# 4,096 lights of the same density, and the device time of every default
# `bench` case.
#
#   bash benches/host.sh [OLD_REV] [OUT_DIR]
#
# OLD_REV defaults to 7276123 (before issue 23); benches/old-build.sh
# builds it against the system's glslang. Each render is run ROUNDS times
# (default 5) by each binary in turn, after one untimed round; figures are
# medians. The machine is shared and noisy: read the ratios.
set -euo pipefail
cd "$(dirname "$0")/.."
old_rev=${1:-7276123}
out=${2:-target/host-bench}
rounds=${ROUNDS:-5}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/vkshade-target}"
mkdir -p "$out"
out=$(cd "$out" && pwd)

echo "== building this tree and $old_rev" >&2
cargo build --release --quiet --bin vkshade
new="$CARGO_TARGET_DIR/release/vkshade"
old=$(bash benches/old-build.sh "$old_rev" "$out")

echo "== the frame: benches/scenes/million.json's G-buffer as a ZIP EXR" >&2
[ -f "$out/gbuffer.exr" ] || "$new" gbuffer benches/scenes/million.json -o "$out/gbuffer.exr" > /dev/null
python3 - "$out" <<'EOF'
import json, sys
out = sys.argv[1]
base = json.load(open("benches/scenes/million.json"))
base["gbuffer"] = {"exr": f"{out}/gbuffer.exr"}
def scene(name, count, scale):
    s = json.loads(json.dumps(base))
    if count == 0:
        del s["light_sets"]
    else:
        ls = s["light_sets"][0]
        ls["count"] = count
        # The same lights per covered pixel: as many within reach of a
        # point when count * range^3 stays the same.
        ls["range"] = [r * scale for r in ls["range"]]
    json.dump(s, open(f"{out}/{name}.json", "w"), indent=1)
scene("million", 1 << 20, 1.0)
scene("lights-4096", 4096, 256 ** (1 / 3))
scene("no-lights", 0, 1.0)
EOF

python3 - "$old" "$new" "$out" "$rounds" <<'EOF'
import json, statistics, subprocess, sys
old, new, out, rounds = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])

def render(binary, scene):
    r = subprocess.run([binary, "render", scene, "-o", f"{out}/frame.exr", "--json"],
                       check=True, capture_output=True, text=True)
    s = json.loads(r.stdout)
    st = s.get("stats") or {}
    covered = st.get("effective_evaluations", 0) / max(s["lights"], 1)
    return {
        "wall": s["wall_time_ms"],
        "device": s["device_time_ms"],
        "scene": s["phases_ms"]["scene"],
        "gbuffer": s["phases_ms"]["gbuffer"],
        "setup": s["phases_ms"]["setup"],
        "shade": s["phases_ms"]["shade"],
        "write": s["phases_ms"]["write"],
        "cull": st.get("cull_time_ns", 0) / 1e6,
        "pack": st.get("pack_time_ns", 0) / 1e6,
        "per_pixel": st.get("light_evaluations", 0) / covered if covered else 0,
    }

def measured(scene):
    """Median of each figure, per binary, rendered in turn."""
    runs = {old: [], new: []}
    for b in runs:
        render(b, scene)  # pipelines into Mesa's shader cache
    for _ in range(rounds):
        for b in runs:
            runs[b].append(render(b, scene))
    return {b: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for b, rs in runs.items()}

scenes = {
    "1M": f"{out}/million.json",
    "65k": "benches/scenes/ranged-65536.json",
    "4096": f"{out}/lights-4096.json",
    "none": f"{out}/no-lights.json",
}
m = {name: measured(path) for name, path in scenes.items()}

def row(what, o, n):
    ratio = f"{o / n:.2f}x" if n > 0 else "-"
    print(f"| {what} | {o:.1f} | {n:.1f} | {ratio} |")

print("\n| case | old ms | new ms | old/new |\n| --- | --- | --- | --- |")
row("host culling, 1M ranged points at 1080p", m["1M"][old]["cull"], m["1M"][new]["cull"])
row("host culling, 65,536 ranged points at 1080p", m["65k"][old]["cull"], m["65k"][new]["cull"])
row("generating 1M lights (phase `scene`)", m["1M"][old]["scene"], m["1M"][new]["scene"])
row("whole render of the 1M-light frame, ZIP EXR out", m["1M"][old]["wall"], m["1M"][new]["wall"])
row("light-free render of the same frame", m["none"][old]["wall"], m["none"][new]["wall"])
row("4,096 lights of the same density", m["4096"][old]["wall"], m["4096"][new]["wall"])
for b, name in [(old, "old"), (new, "new")]:
    big = m["1M"][b]["wall"] - m["none"][b]["wall"]
    small = m["4096"][b]["wall"] - m["none"][b]["wall"]
    print(f"\nwhat the lights cost ({name}): 1M {big:.1f} ms, 4,096 {small:.1f} ms: {big / small:.2f}x"
          f" (lights listed per covered pixel: {m['1M'][b]['per_pixel']:.1f} and {m['4096'][b]['per_pixel']:.1f})")
print("\nthe 1M-light frame's phases (ms, medians):")
for b, name in [(old, "old"), (new, "new")]:
    p = m["1M"][b]
    print(f"  {name}: " + ", ".join(f"{k} {p[k]:.1f}" for k in
          ["scene", "gbuffer", "setup", "shade", "write", "device", "cull", "pack", "wall"]))
json.dump({"old": old, "new": new, "medians": {k: {"old": v[old], "new": v[new]} for k, v in m.items()}},
          open(f"{out}/host.json", "w"), indent=1)
EOF

echo "== every default bench case, device time, old and new in turn" >&2
# BENCH_ROUNDS rounds (default 2), each binary's whole bench in turn in
# each, so that the machine's drift over the minutes of one bench falls
# on both binaries alike.
bench_rounds=${BENCH_ROUNDS:-2}
for r in $(seq "$bench_rounds"); do
    for b in old new; do
        bin=$([ $b = old ] && echo "$old" || echo "$new")
        "$bin" bench --no-cpu --runs "${BENCH_RUNS:-5}" --json "$out/bench-$b-$r.json" > /dev/null
    done
done
python3 - "$out" "$bench_rounds" <<'EOF'
import json, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def cases(name):
    """Per case, over every round: the fastest run, and the spread from
    it to the slowest run of any round."""
    merged = {}
    for r in range(1, rounds + 1):
        for c in json.load(open(f"{out}/bench-{name}-{r}.json"))["cases"]:
            k = (c["lights"], c["kind"], c["width"], c["height"], c["ranged"], c["culled"])
            lo, hi = c["device_min_ms"], c["device_min_ms"] + c["device_spread_ms"]
            if k in merged:
                lo, hi = min(lo, merged[k][0]), max(hi, merged[k][1])
            merged[k] = (lo, hi)
    return {k: {"device_min_ms": lo, "device_spread_ms": hi - lo} for k, (lo, hi) in merged.items()}
old, new = cases("old"), cases("new")
print(f"\n| bench case | old device ms (fastest, spread; {rounds} rounds) | new device ms (fastest, spread) | old/new, fastest runs | beyond noise |"
      "\n| --- | --- | --- | --- | --- |")
slower = 0
for k in sorted(old.keys() & new.keys()):
    o, n = old[k], new[k]
    lights, kind, w, h, ranged, culled = k
    name = f"{lights} {kind} {w}x{h}{' ranged' if ranged else ''}{' culled' if culled else ''}"
    # Slower beyond noise: the new fastest run slower than the old one by
    # more than both binaries' spreads together.
    gap = n["device_min_ms"] - o["device_min_ms"]
    noise = o["device_spread_ms"] + n["device_spread_ms"]
    verdict = "slower" if gap > noise else ("faster" if -gap > noise else "within")
    slower += verdict == "slower"
    print(f"| {name} | {o['device_min_ms']:.2f} ({o['device_spread_ms']:.2f}) "
          f"| {n['device_min_ms']:.2f} ({n['device_spread_ms']:.2f}) "
          f"| {o['device_min_ms'] / n['device_min_ms']:.2f}x | {verdict} |")
print(f"\ncases slower beyond noise: {slower} of {len(old.keys() & new.keys())}")
EOF
echo "wrote $out/host.json and $out/bench-{old,new}-N.json" >&2
