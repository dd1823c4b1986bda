# What .ci/run does, on a hosted Ubuntu runner with lavapipe (Mesa's CPU
# Vulkan driver): the packages, then the README's test command with the
# validation layer on; plus clippy, rustfmt, the library without the
# command line, the docs, the package, the build with glslang compiled from
# source (the system's libraries hidden), and the container image.
name: CI

on:
  push:
    branches: [main]
  pull_request:

env:
  CARGO_TERM_COLOR: always

jobs:
  test:
    runs-on: ubuntu-24.04
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: clippy, rustfmt
      - name: Cache the target folder
        uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            ~/.cargo/git
            target
          key: target-${{ runner.os }}-${{ hashFiles('Cargo.lock') }}
          restore-keys: target-${{ runner.os }}-
      - name: Packages (with Ubuntu's shaderc, glslang and SPIRV-Tools)
        run: |
          bash scripts/setup.sh
          sudo apt-get install -y slurm-wlm munge
      - name: Format
        run: cargo fmt --check
      - name: Clippy
        run: cargo clippy --release --all-targets -- -D warnings
      - name: The library without the command line
        run: cargo build --release --no-default-features
      - name: Tests (lavapipe, validation on)
        # The real-Slurm test needs root: it runs last, under sudo.
        run: VKSHADE_VALIDATION=1 cargo test --release -- --skip batch_arrays_on_a_real_slurm
      - name: Selftest of the runner's lavapipe, as a JUnit report
        run: cargo run --release -- selftest --validation --random 100 --seed ${{ github.run_number }} --junit selftest.xml --keep-failures selftest-failures
      - name: Keep the selftest's report and failures
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: selftest
          path: |
            selftest.xml
            selftest-failures/
          if-no-files-found: ignore
      - name: Docs
        run: RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps
      - name: Package (vkshade and the crate that links glslang, verified together)
        run: cargo package --workspace --locked
      - name: Batch arrays on a real single-node Slurm (root)
        run: sudo -E env "PATH=$PATH" VKSHADE_VALIDATION=1 cargo test --release --test slurm

  source-build:
    # The fallback: SHADERC_LIB_DIR at an empty folder hides the system's
    # libraries, and the build must compile glslang from source by itself.
    runs-on: ubuntu-24.04
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - name: Cache the target folder (glslang takes about 13 minutes to build)
        uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            target-source
          key: source-${{ runner.os }}-${{ hashFiles('Cargo.lock') }}
          restore-keys: source-${{ runner.os }}-
      - name: Packages
        run: bash scripts/setup.sh
      - name: Build from source, then the selftest on lavapipe
        run: bash scripts/source-build.sh target-source

  container:
    runs-on: ubuntu-24.04
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - name: Build the image
        run: docker build -t vkshade .
      - name: Render the demo in it
        run: |
          mkdir -p out
          docker run --rm -v "$PWD/out:/work" vkshade
          test -s out/vkshade-demo.exr && test -s out/vkshade-demo.png
          docker run --rm vkshade devices
          docker run --rm vkshade selftest
