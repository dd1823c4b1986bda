#!/usr/bin/env bash
# Builds an older revision of vkshade for a side-by-side benchmark and
# prints the path of its binary (everything else goes to stderr).
#
#   bash benches/old-build.sh OLD_REV OUT_DIR
#
# The revision is checked out with `git worktree` under OUT_DIR/old-src and
# built into OUT_DIR/old-target. Revisions from before crates/shaderc-link
# (issue 21) know only shaderc-sys's own search, which wants one complete
# libshaderc_combined.a; this script merges the system's shaderc, glslang
# and SPIRV-Tools archives (scripts/setup.sh installs them) into one such
# archive for them, so that no revision compiles glslang from source.
set -euo pipefail
cd "$(dirname "$0")/.."
old_rev=$1
out=$2
mkdir -p "$out"
out=$(cd "$out" && pwd)

if [ ! -d "$out/old-src" ]; then
    git worktree add --detach "$out/old-src" "$old_rev" > /dev/null
else
    git -C "$out/old-src" checkout --quiet --detach "$old_rev"
fi

flags=(--release --quiet --bin vkshade)
if [ -d "$out/old-src/crates/shaderc-link" ]; then
    # Links the system libraries itself.
    (cd "$out/old-src" && CARGO_TARGET_DIR="$out/old-target" cargo build "${flags[@]}") >&2
else
    triple=$(gcc -dumpmachine)
    libdir=${SYSTEM_LIB_DIR:-/usr/lib/$triple}
    merged="$out/shaderc"
    if [ ! -f "$merged/libshaderc_combined.a" ]; then
        mkdir -p "$merged"
        {
            echo "CREATE $merged/libshaderc_combined.a"
            for a in shaderc_combined glslang MachineIndependent OSDependent GenericCodeGen \
                     OGLCompiler SPIRV HLSL glslang-default-resource-limits \
                     SPIRV-Tools-opt SPIRV-Tools; do
                [ -f "$libdir/lib$a.a" ] && echo "ADDLIB $libdir/lib$a.a"
            done
            echo "SAVE"
            echo "END"
        } | ar -M >&2
    fi
    # Without build-from-source, a default feature then; with the command
    # line's own feature where the revision has one.
    flags+=(--no-default-features)
    grep -q '^cli = ' "$out/old-src/Cargo.toml" && flags+=(--features cli)
    (cd "$out/old-src" && SHADERC_LIB_DIR="$merged" CARGO_TARGET_DIR="$out/old-target" \
        cargo build "${flags[@]}") >&2
fi
echo "$out/old-target/release/vkshade"
