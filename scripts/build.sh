#!/usr/bin/env bash
# Builds the FMU libraries in release mode and packages them into dist/.
# Usage: scripts/build.sh            (writes dist/*.fmu)
set -euo pipefail
cd "$(dirname "$0")/.."
FMU_CRATES=(fmu-plant fmu-controller fmu-estimator)
packages=()
for c in "${FMU_CRATES[@]}"; do packages+=(-p "$c"); done
cargo build --release --locked "${packages[@]}" -p packaging
./target/release/package-fmus --lib-dir target/release --out dist "${FMU_CRATES[@]}"
