#!/usr/bin/env bash
# Every test: Rust unit, property and ABI tests, then the fmpy-driven tests
# against the packaged FMUs, on every core (pytest-xdist; an idle worker takes
# tests from a busy one, so one long file does not hold up the run).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --profile ci --locked --workspace
scripts/build.sh
python=$(scripts/venv.sh)
"$python" -m pytest -q -n auto --dist worksteal tests
