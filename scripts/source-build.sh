#!/usr/bin/env bash
# The build's other path: glslang compiled from source, as on a machine
# without Debian's or Ubuntu's shaderc packages (another distribution,
# macOS, `cargo install` of the published crate). SHADERC_LIB_DIR pointed at
# an empty folder hides the system's libraries from shaderc-sys and from
# crates/shaderc-link alike, so the build must fall back by itself, with
# no feature asked for. Then the binary must say so, and pass the
# selftest's fixed cases on the default device.
#
#   bash scripts/source-build.sh [TARGET_DIR]
#
# TARGET_DIR (default /var/tmp/vkshade-target-source) is kept: glslang
# takes about 13 minutes to compile on two cores, once per folder.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:-/var/tmp/vkshade-target-source}
hidden=$(mktemp -d)
trap 'rmdir "$hidden"' EXIT

echo "source-build: system libraries hidden (SHADERC_LIB_DIR=$hidden), target $target"
SHADERC_LIB_DIR="$hidden" CARGO_TARGET_DIR="$target" cargo build --release --locked
bin="$target/release/vkshade"
"$bin" --version
if ! "$bin" --version | grep -q '^glslang: source'; then
    echo "source-build: the build did not fall back to glslang from source" >&2
    exit 1
fi
"$bin" selftest --validation
