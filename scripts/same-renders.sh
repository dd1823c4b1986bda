#!/usr/bin/env bash
# Whether two vkshade binaries render the same bits: every example scene,
# with and without AOVs, on the device and on the CPU oracle, with its
# colour preview and heat maps (the PNGs byte for byte), and every fixed
# selftest case (kept with the new binary's hidden `selftest --keep-all`,
# each rendered by both with the flags its case uses). A refactoring that
# must not change any output is checked with it against the build before
# it.
#
#   bash scripts/same-renders.sh OLD_BINARY NEW_BINARY [OUT_DIR]
#
# Prints a line per render and ends with the count of renders that
# differ; exits 1 if any does. A selftest case that only the new binary
# can render (the old one refuses its scene) is listed, not compared. Pixels are compared as bits, channel by
# channel (header attributes such as the version are not compared).
set -euo pipefail
cd "$(dirname "$0")/.."
old=$(realpath "$1")
new=$(realpath "$2")
out=${3:-$(mktemp -d)}
mkdir -p "$out"
out=$(realpath "$out")

same() { # a.exr b.exr -> exit 0 when every channel holds the same bits
    python3 - "$1" "$2" <<'PY'
import sys, OpenEXR
def channels(path):
    f = OpenEXR.InputFile(path)
    names = sorted(f.header()["channels"])
    return {n: f.channel(n) for n in names}
a, b = channels(sys.argv[1]), channels(sys.argv[2])
if a.keys() != b.keys():
    print("  channels differ:", sorted(a), sorted(b))
    sys.exit(1)
bad = [n for n in a if a[n] != b[n]]
if bad:
    print("  bits differ in", ", ".join(bad))
    sys.exit(1)
PY
}

differ=0
total=0
newer=0
render_both() { # name scene flags...
    local name=$1 scene=$2
    shift 2
    "$new" render "$scene" -o "$out/$name-new.exr" --compression none "$@" > /dev/null 2> "$out/$name-new.log"
    # A case only the new binary can render (a selftest case of a feature
    # the old one lacks) is listed, not compared.
    if ! "$old" render "$scene" -o "$out/$name-old.exr" --compression none "$@" > /dev/null 2> "$out/$name-old.log"; then
        echo "new    $name (the old binary refuses it: $(tail -n 1 "$out/$name-old.log"))"
        newer=$((newer + 1))
        return
    fi
    total=$((total + 1))
    if same "$out/$name-old.exr" "$out/$name-new.exr"; then
        echo "same   $name"
    else
        echo "DIFFER $name"
        differ=$((differ + 1))
    fi
}

preview_both() { # name scene flags... : the EXR and its --preview PNG
    local name=$1 scene=$2
    shift 2
    "$old" render "$scene" -o "$out/$name-old.exr" --preview "$out/$name-old.png" "$@" > /dev/null 2> "$out/$name-old.log"
    "$new" render "$scene" -o "$out/$name-new.exr" --preview "$out/$name-new.png" "$@" > /dev/null 2> "$out/$name-new.log"
    total=$((total + 1))
    if same "$out/$name-old.exr" "$out/$name-new.exr" && cmp -s "$out/$name-old.png" "$out/$name-new.png"; then
        echo "same   $name (and its preview)"
    else
        echo "DIFFER $name (or its preview)"
        differ=$((differ + 1))
    fi
}

for scene in examples/*.json examples/blender/scene.json; do
    name=$(basename "$(dirname "$scene")")-$(basename "$scene" .json)
    render_both "$name" "$scene"
    render_both "$name-aovs" "$scene" --aovs
    preview_both "$name-preview" "$scene" --exposure 0.5
    for aov in lightcount albedo luminance; do
        preview_both "$name-heat-$aov" "$scene" --preview-aov "$aov"
    done
done
# The oracle, on the examples it shades in seconds.
for scene in examples/demo.json examples/metamers.json examples/blender/scene.json; do
    name=$(basename "$(dirname "$scene")")-$(basename "$scene" .json)
    render_both "$name-cpu" "$scene" --backend cpu --aovs
done

"$new" selftest --keep-all "$out/cases" > "$out/selftest.txt" || true
while read -r line; do
    # "reproduce: vkshade render CASE.json -o CASE-device.exr FLAGS --check ORACLE"
    set -- $line
    shift 3 # "reproduce:", "vkshade", "render"
    scene=$1
    shift 3 # the scene, "-o", the output
    flags=()
    while [ $# -gt 0 ] && [ "$1" != "--check" ]; do
        flags+=("$1")
        shift
    done
    render_both "case-$(basename "$scene" .json)" "$scene" "${flags[@]}"
done < <(grep "reproduce:" "$out/selftest.txt")

echo "$differ of $total renders differ, $newer only the new binary renders ($out)"
[ "$differ" -eq 0 ]
