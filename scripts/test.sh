#!/usr/bin/env bash
# Every test: Rust unit, property and ABI tests, then the fmpy-driven tests
# against the packaged FMUs, on every core (pytest-xdist; a test file's tests
# stay in one process, so its fixtures are made once).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --profile ci --locked --workspace
scripts/build.sh
python=$(scripts/venv.sh)
"$python" -m pytest -q -n auto --dist loadfile tests
