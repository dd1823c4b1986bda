#!/usr/bin/env bash
# Installs what vkshade's build and tests need on Debian 12 or Ubuntu,
# idempotently: the Vulkan loader, Mesa's drivers (lavapipe, a CPU Vulkan
# driver, so no GPU is needed), the validation layers, glslang's build
# tools, a font for the bench plot, OpenEXR's Python bindings (the
# interoperability test reads vkshade's files with them) and colour-science
# (the spectral tests check vkshade's colour conversion with it). Uses sudo for
# the packages when not run as root. Rust itself comes from rustup.rs.
set -euo pipefail

packages=(mesa-vulkan-drivers libvulkan1 vulkan-validationlayers vulkan-tools
          cmake ninja-build python3 python3-pip fonts-dejavu-core)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}"
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi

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
