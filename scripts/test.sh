#!/usr/bin/env bash
# Every test: Rust unit, property and ABI tests, then the fmpy-driven tests
# against the packaged FMUs.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --locked --workspace
scripts/build.sh
python=$(scripts/venv.sh)
"$python" -m pytest -q tests
