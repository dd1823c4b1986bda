#!/usr/bin/env bash
# Installs what vkshade's build and tests need on Debian 12 or Ubuntu,
# idempotently: the Vulkan loader, Mesa's drivers (lavapipe, a CPU Vulkan
# driver, so no GPU is needed), the validation layers, a font for the bench
# plot, OpenEXR's Python bindings (the interoperability test reads
# vkshade's files with them) and colour-science (the spectral tests check
# vkshade's colour conversion with it). For the build: shaderc, glslang and
# SPIRV-Tools as static libraries, which it links (a cold release build
# then takes minutes, not the quarter of an hour that compiling glslang
# takes), and CMake and Ninja for the build from source that is the
# fallback where those libraries are missing. Uses sudo for the packages
# when not run as root. Rust itself comes from rustup.rs.
set -euo pipefail

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
updated=""
install() { # packages... : installs the ones missing; fails as apt-get does
    local missing=()
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    [ ${#missing[@]} -gt 0 ] || return 0
    echo "setup: installing ${missing[*]}"
    if [ -z "$updated" ]; then
        $sudo apt-get update -qq
        updated=1
    fi
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
}

install mesa-vulkan-drivers libvulkan1 vulkan-validationlayers vulkan-tools \
        g++ pkg-config cmake ninja-build git python3 python3-pip fonts-dejavu-core
# Where a release names these differently, the build compiles glslang from
# source instead, by itself: slower, not broken.
install libshaderc-dev glslang-dev spirv-tools \
    || echo "setup: no shaderc/glslang/SPIRV-Tools packages here; the build will compile glslang from source (about 13 minutes on two cores)" >&2

# Debian 12 and Ubuntu 24.04 mark the system Python as externally managed;
# older pips do not know the flag that allows it.
pip_install() {
    python3 -m pip install --quiet --user "$1" 2>/dev/null \
        || python3 -m pip install --quiet --user --break-system-packages "$1" \
        || python3 -m pip install --quiet "$1"
}
if ! python3 -c "import OpenEXR" 2>/dev/null; then
    echo "setup: installing OpenEXR (Python)"
    pip_install OpenEXR
fi
if ! python3 -c "import colour" 2>/dev/null; then
    echo "setup: installing colour-science (Python)"
    pip_install colour-science
fi

if ! command -v cargo >/dev/null; then
    echo "setup: no cargo found: install Rust 1.85 or newer from https://rustup.rs" >&2
    exit 1
fi
