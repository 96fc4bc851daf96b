#!/usr/bin/env bash
# Builds the FMU libraries in release mode and packages them for this host.
# Usage: scripts/build.sh [OUT_DIR]     (writes OUT_DIR/*.fmu and *.ssp; default dist/)
#
# On Linux x86_64 the shipped linux64 binaries are linked against glibc 2.17
# with cargo-zigbuild, so that they load on every distribution since 2014
# whatever glibc this machine has. cargo-zigbuild and zig (the ziglang wheel)
# are installed into .venv by scripts/venv.sh (pyproject.toml, extra `build`). If
# they cannot be installed the build fails; FMU_NATIVE_BUILD=1 builds with
# the host's own toolchain instead, and the binaries then need a glibc at
# least as new as this machine's.
# On other hosts (macOS, Windows with bash) it is the native build, packaged
# for that host's platform (darwin64, win64); `package-fmus merge` joins the
# FMUs of several hosts into one (see docs/platforms.md).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-dist}
target_dir=${CARGO_TARGET_DIR:-target}
FMU_CRATES=(fmu-plant fmu-controller fmu-estimator)
packages=()
for c in "${FMU_CRATES[@]}"; do packages+=(-p "$c"); done

# The glibc the linux64 binaries are linked against (cargo-zigbuild's
# `<target>.<glibc>` form); the target itself is the host's, so no rustup
# target needs adding.
PORTABLE_TARGET=x86_64-unknown-linux-gnu
PORTABLE_GLIBC=2.17

if [ "$(uname -s)" = Linux ] && [ "$(uname -m)" = x86_64 ] && [ "${FMU_NATIVE_BUILD:-0}" != 1 ]; then
    host=$(rustc -vV | sed -n 's/^host: //p')
    if [ "$host" != "$PORTABLE_TARGET" ]; then
        rustup target add "$PORTABLE_TARGET" >&2
    fi
    if ! python=$(scripts/venv.sh) || [ ! -x .venv/bin/cargo-zigbuild ] || ! "$python" -m ziglang version >/dev/null 2>&1; then
        echo "build.sh: cannot set up cargo-zigbuild and zig in .venv (pyproject.toml, extra 'build') for the" \
            "glibc $PORTABLE_GLIBC build of the linux64 binaries. FMU_NATIVE_BUILD=1 scripts/build.sh builds" \
            "with this machine's glibc instead (the FMUs then need a glibc at least that new)." >&2
        exit 1
    fi
    # cargo-zigbuild runs zig as `python -m ziglang` with the venv's python.
    PATH="$PWD/.venv/bin:$PATH" CARGO_ZIGBUILD_PYTHON_PATH="$python" \
        cargo zigbuild --release --locked --target "$PORTABLE_TARGET.$PORTABLE_GLIBC" "${packages[@]}"
    lib_dir="$target_dir/$PORTABLE_TARGET/release"
else
    cargo build --release --locked "${packages[@]}"
    lib_dir="$target_dir/release"
fi
# The packaging tool runs here and is not shipped: the tests' profile `ci`
# builds it faster (scripts/test.sh's `cargo test` has built it already).
cargo build --profile ci --locked -p packaging
"$target_dir/ci/package-fmus" --lib-dir "$lib_dir" --out "$out" "${FMU_CRATES[@]}"
