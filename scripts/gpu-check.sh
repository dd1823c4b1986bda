#!/usr/bin/env bash
# The GPU check: everything vkshade can say about a GPU machine, in one
# folder, in under 8 minutes, with no network (docs/performance.md).
#
#   bash scripts/gpu-check.sh [VKSHADE_BINARY] [OUT_DIR]
#   bash scripts/gpu-check.sh --bundle DIR   # here, with a network: make DIR
#
# VKSHADE_BINARY defaults to `vkshade` beside this script, then
# target/release/vkshade; OUT_DIR to gpu-check-<date>. It writes to OUT_DIR:
#
#   devices.txt, devices.json      `vkshade devices` (and which culling auto picks)
#   selftest.xml, selftest.txt     `selftest --random N --junit` (N = 200 on a GPU)
#   examples/NAME.{exr,oracle.exr,json,txt}   each example rendered on the
#                                  device with --check against the oracle's image
#   bench.json, bench.png, bench.txt   a sweep of ranged points, 4k to 1M
#                                  lights, host and device culling, 1080p and 4K
#   bench-grid.json, bench-grid.txt    device culling again, its grid binned
#                                  the other way (--cull-grid host on a GPU)
#   summary.txt                    what passed, and the wall time of each step
#
# The machine may lack the Vulkan loader (libvulkan.so.1): then it is taken
# from the Debian packages in `loader/` beside the binary (`--bundle` puts
# them there), unpacked into OUT_DIR, not into /. The GPU's own driver
# (its ICD) must be installed; NVIDIA's at /usr/local/nvidia is found too.
#
# On a CPU device (lavapipe: a dry run) the same steps run, shrunk to fit
# the same 8 minutes on two cores: 10 random cases, 320x180 and 640x360,
# 4096 and 16384 lights, one run a case (device culling is slow there:
# docs/performance.md). Every file above is written either way. Exits 1 if any
# step failed (the others still run).
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)

if [[ ${1:-} == --bundle ]]; then
    # Everything the check needs beside the binary: the binary, this
    # script, the examples and the loader's packages (amd64, Debian's).
    dir=${2:?usage: gpu-check.sh --bundle DIR}
    root=$(cd "$here/.." && pwd)
    mkdir -p "$dir/loader" "$dir/examples"
    cp "$root/target/release/vkshade" "$dir/" 2>/dev/null ||
        cp "${CARGO_TARGET_DIR:-$root/target}/release/vkshade" "$dir/"
    cp "$here/gpu-check.sh" "$dir/"
    cp "$root"/examples/*.json "$dir/examples/"
    mkdir -p "$dir/examples/blender"
    cp "$root"/examples/blender/{scene.json,gbuffer.exr} "$dir/examples/blender/"
    lists=$(mktemp -d)
    o=(-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists="$lists")
    mkdir -p "$lists/partial"
    apt-get "${o[@]}" update >/dev/null
    (cd "$dir/loader" && apt-get "${o[@]}" download libvulkan1)
    rm -rf "$lists"
    echo "bundled into $dir: run  bash $dir/gpu-check.sh  on the GPU machine"
    exit 0
fi

bin=${1:-}
if [[ -z $bin ]]; then
    for b in "$here/vkshade" "$here/../target/release/vkshade"; do
        [[ -x $b ]] && bin=$b && break
    done
fi
[[ -x ${bin:-} ]] || { echo "gpu-check: no vkshade binary (give its path)" >&2; exit 2; }
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
out=${2:-gpu-check-$(date -u +%Y%m%dT%H%M%SZ)}
mkdir -p "$out"
out=$(cd "$out" && pwd)
started=$SECONDS
: >"$out/summary.txt"
failed=0
say() { echo "$*" | tee -a "$out/summary.txt"; }
step() { # name command...: runs it, logs its wall time and result
    local name=$1 t=$SECONDS
    shift
    if "$@"; then
        say "ok      $name ($((SECONDS - t)) s)"
    else
        say "FAILED  $name ($((SECONDS - t)) s, exit $?)"
        failed=1
    fi
}

# The Vulkan loader: the system's, else the packages carried beside the
# binary (or this script), unpacked here.
# (Captured first: `grep -q` ends the pipe early, which pipefail reports.)
libs=$(/sbin/ldconfig -p 2>/dev/null || true)
if ! grep -q 'libvulkan\.so\.1' <<<"$libs"; then
    debs=$(ls "$(dirname "$bin")"/loader/*.deb "$here"/loader/*.deb 2>/dev/null | sort -u)
    if [[ -n $debs ]]; then
        for d in $debs; do dpkg -x "$d" "$out/loader"; done
        export LD_LIBRARY_PATH="$out/loader/usr/lib/x86_64-linux-gnu${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
        say "loader: unpacked $(echo "$debs" | wc -w) package(s) from loader/"
    else
        say "loader: no libvulkan.so.1 on the machine and no loader/*.deb beside the binary"
    fi
fi
# A driver the loader does not find by itself (NVIDIA's, mounted apart).
nvidia=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [[ -z ${VK_DRIVER_FILES:-} && -f $nvidia ]] && ! "$bin" devices 2>/dev/null | grep -q GPU; then
    export VK_DRIVER_FILES=$nvidia
    say "driver: $nvidia"
fi

step "devices" bash -c '"$0" devices >"$1/devices.txt" 2>&1 && "$0" devices --json >"$1/devices.json"' "$bin" "$out"
cat "$out/devices.txt"
# The default device's type decides how large the steps are.
if grep -q '(default)' "$out/devices.txt" && grep '(default)' "$out/devices.txt" | grep -q '\[CPU\]'; then
    cpu=1
    random=10
    lights=4096,16384
    sizes=320x180,640x360
    runs=(--runs 1 --warmup 0)
    say "a CPU device: a dry run, shrunk (selftest --random $random, lights $lights, $sizes, one run a case)"
else
    cpu=0
    random=200
    lights=4096,16384,65536,262144,1048576
    sizes=1920x1080,3840x2160
    runs=(--runs 3 --warmup 1)
fi

step "selftest --random $random" bash -c \
    '"$0" selftest --random "$1" --junit "$2/selftest.xml" >"$2/selftest.txt" 2>&1' \
    "$bin" "$random" "$out"
tail -n 3 "$out/selftest.txt"

# Every example, on the device, checked against the oracle's image.
# (Beside the binary when bundled; else the checkout's. A cargo target
# folder has an `examples` folder of its own, without scenes.)
examples=$(dirname "$bin")/examples
compgen -G "$examples/*.json" >/dev/null || examples=$here/../examples
mkdir -p "$out/examples"
for scene in "$examples"/*.json "$examples"/blender/scene.json; do
    [[ -f $scene ]] || continue
    scene=$(cd "$(dirname "$scene")" && pwd)/$(basename "$scene")
    name=$(basename "$(dirname "$scene")")
    [[ $name == examples ]] && name=$(basename "$scene" .json)
    e="$out/examples/$name"
    step "example $name (oracle)" bash -c \
        'cd "$(dirname "$1")" && "$0" render "$1" -o "$2.oracle.exr" --backend cpu >/dev/null 2>"$2.oracle.txt"' \
        "$bin" "$scene" "$e"
    step "example $name --check" bash -c \
        'cd "$(dirname "$1")" && "$0" render "$1" -o "$2.exr" --check "$2.oracle.exr" --json >"$2.json" 2>"$2.txt"' \
        "$bin" "$scene" "$e"
done

# The sweep: ranged points at constant density, culled on the host and on
# the device, each case's culling and shading device time apart, its list
# entries and efficiency.
step "bench (lights $lights, $sizes, culling host,device)" bash -c \
    '"$0" bench --lights "$1" --resolution "$2" --kind point --ranged yes --culling host,device \
        "${@:4}" --no-cpu --json "$3/bench.json" --plot "$3/bench.png" >"$3/bench.txt" 2>&1' \
    "$bin" "$lights" "$sizes" "$out" "${runs[@]}"
grep -v '^vkshade: case' "$out/bench.txt" | tail -n 25

# Device culling again, its grid binned the other way from `auto`'s (by
# the host on a GPU, by the device on a CPU device): both measured.
other=$([[ $cpu == 1 ]] && echo device || echo host)
step "bench (device culling, --cull-grid $other)" bash -c \
    '"$0" bench --lights "$1" --resolution "$2" --kind point --ranged yes --culling device \
        --cull-grid "$4" "${@:5}" --no-cpu --json "$3/bench-grid.json" >"$3/bench-grid.txt" 2>&1' \
    "$bin" "$lights" "$sizes" "$out" "$other" "${runs[@]}"
grep -v '^vkshade: case' "$out/bench-grid.txt" | tail -n 12

compgen -G "$out/examples/*.json" >/dev/null || { say "MISSING examples/*"; failed=1; }
for f in devices.txt devices.json selftest.xml selftest.txt bench.json bench.png bench.txt \
    bench-grid.json bench-grid.txt; do
    [[ -s $out/$f ]] || { say "MISSING $f"; failed=1; }
done
say "wall time: $((SECONDS - started)) s; device type: $([[ $cpu == 1 ]] && echo CPU || echo GPU)"
say "written to $out"
exit $failed
