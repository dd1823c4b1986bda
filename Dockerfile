# vkshade in a container: the release binary on Debian 12 with Mesa's Vulkan
# drivers (lavapipe shades on the CPU when the container has no GPU; with
# the NVIDIA or AMD container toolkit, the GPU's driver is added at run time).
#
#   docker build -t vkshade .            (or: podman build -t vkshade .)
#   docker run --rm -v "$PWD:/work" vkshade render scene.json -o frame.exr
#   docker run --rm vkshade               (renders the demo, in the container)

ARG RUST_IMAGE=rust:1-bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

FROM ${RUST_IMAGE} AS build
# shaderc, glslang and SPIRV-Tools as static libraries: the build links
# them into its shader compiler, so only the build stage needs them.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        libshaderc-dev glslang-dev spirv-tools pkg-config \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin vkshade \
 && install -m 755 target/release/vkshade /usr/local/bin/vkshade

FROM ${RUNTIME_IMAGE} AS runtime
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        libvulkan1 mesa-vulkan-drivers fonts-dejavu-core \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /usr/local/bin/vkshade /usr/local/bin/vkshade
WORKDIR /work
ENTRYPOINT ["vkshade"]
