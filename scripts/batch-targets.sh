#!/usr/bin/env bash
# Measures the batch targets of the README on the default device:
#   1. 100 frames at 1280x720 with 256 ranged lights each, as one batch and
#      as 100 separate `vkshade render` runs, and the batch's wall time
#      against its slowest stage summed over the frames;
#   2. resident memory after 100 and after 1,000 frames of one batch.
# Usage: scripts/batch-targets.sh [VKSHADE] [WORKDIR]
#   FRAMES_LONG=1000 (0 skips the long batch); FLAGS="--compression rle"
#   adds flags to every render and batch.
set -euo pipefail
bin="${1:-${CARGO_TARGET_DIR:-target}/release/vkshade}"
work="${2:-$(mktemp -d)}"
long="${FRAMES_LONG:-1000}"
flags="${FLAGS:-}"
mkdir -p "$work"
cd "$work"
for k in $(seq 0 99); do
    cat > "s$k.json" <<SCENE
{"camera": {"position": [0, 2.6, 7.8]}, "ambient": [0.02, 0.02, 0.02],
 "materials": [{"diffuse": [0.8, 0.2, 0.2], "exponent": 64, "ks": 0.5}, {"exponent": 200}],
 "light_sets": [{"kind": "point", "count": 256, "seed": $k,
   "bounds": {"min": [-5, 0.2, -5], "max": [5, 2.5, 5]}, "range": [0.5, 2.0], "luminance": [0.2, 0.6]}],
 "gbuffer": {"procedural": {"preset": "demo", "width": 1280, "height": 720}}}
SCENE
done
python3 - "$long" <<'PY'
import json, sys
n = int(sys.argv[1])
json.dump([{"scene": f"s{k}.json", "output": f"batch/f{k:03d}.exr"} for k in range(100)], open("m100.json", "w"))
json.dump([{"scene": f"s{k % 100}.json", "output": f"long/f{k:04d}.exr"} for k in range(n)], open("mlong.json", "w"))
PY

# CPU seconds (user + system) as well as wall time: on a machine where the
# device is the CPU (lavapipe), the batch cannot beat the CPU work it does.
rm -f separate.times
cpu_of() { awk '{ printf "%.2f", $1 + $2 }' "$1"; }
start=$(date +%s.%N)
for k in $(seq 0 99); do
    /usr/bin/time -a -o separate.times -f "%U %S" "$bin" render "s$k.json" -o "single$k.exr" $flags > /dev/null
done
separate=$(echo "$(date +%s.%N) - $start" | bc)
separate_cpu=$(awk '{ u += $1; s += $2 } END { printf "%.2f", u + s }' separate.times)

/usr/bin/time -o batch.times -f "%U %S" "$bin" batch m100.json --json $flags 2> /dev/null > batch100.jsonl
batch_cpu=$(cpu_of batch.times)
python3 - "$separate" "$separate_cpu" "$batch_cpu" "$(nproc)" <<'PY'
import json, sys
separate = float(sys.argv[1])
separate_cpu, batch_cpu, cores = float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
s = json.loads(open("batch100.jsonl").read().splitlines()[-1])["summary"]
slowest = max(s["load_s"], s["shade_s"], s["write_s"])
print(f"100 separate renders: {separate:.1f} s")
print(f"one batch: {s['wall_time_s']:.1f} s ({separate / s['wall_time_s']:.2f}x faster)")
print(f"stage sums: load {s['load_s']:.1f} s, shade {s['shade_s']:.1f} s "
      f"(device {s['device_time_s']:.1f} s), write {s['write_s']:.1f} s; "
      f"wall / slowest stage = {s['wall_time_s'] / slowest:.2f}")
print(f"peak resident {s['peak_rss_bytes'] / 2**20:.0f} MiB, peak device memory {s['peak_device_bytes'] / 2**20:.0f} MiB")
print(f"CPU time: separate renders {separate_cpu:.1f} s, batch {batch_cpu:.1f} s; "
      f"the batch's floor on {cores} cores is {batch_cpu / cores:.1f} s "
      f"(wall / floor = {s['wall_time_s'] / (batch_cpu / cores):.2f})")
PY

[ "$long" -ge 100 ] || exit 0
"$bin" batch mlong.json --json $flags 2> /dev/null > batchlong.jsonl
python3 - "$long" <<'PY'
import json, sys
n = int(sys.argv[1])
lines = [json.loads(l) for l in open("batchlong.jsonl")]
frames = [l for l in lines if "frame" in l]
s = lines[-1]["summary"]
# A single frame's figure depends on what else is in flight at that moment
# (the last frames, with the pipeline draining, hold less), so compare the
# median and the largest over the first and the last hundred frames.
def window(a, b):
    rss = sorted(f["rss_bytes"] / 2**20 for f in frames[a:b])
    return rss[len(rss) // 2], rss[-1]
m0, x0 = window(0, 100)
m1, x1 = window(n - 100, n)
print(f"resident over frames 1-100: median {m0:.0f} MiB, largest {x0:.0f} MiB; "
      f"over frames {n - 99}-{n}: median {m1:.0f} MiB ({(m1 / m0 - 1) * 100:+.1f}%), "
      f"largest {x1:.0f} MiB ({(x1 / x0 - 1) * 100:+.1f}%); peak {s['peak_rss_bytes'] / 2**20:.0f} MiB")
print(f"{s['rendered']} rendered in {s['wall_time_s']:.0f} s, {s['failed']} failed, "
      f"live Vulkan objects at exit {s['live_objects_at_exit']}")
PY
