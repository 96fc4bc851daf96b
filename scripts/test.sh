#!/usr/bin/env bash
# Every test: Rust unit, property and ABI tests, then the fmpy-driven tests
# against the packaged FMUs, on every core (pytest-xdist; an idle worker takes
# tests from a busy one, so one long file does not hold up the run).
set -euo pipefail
cd "$(dirname "$0")/.."
# The Python environment is made while cargo compiles (its downloads and
# unpacking overlap the build); its log goes to .venv.log if it fails.
scripts/venv.sh >/dev/null 2>.venv.log &
venv=$!
cargo test --profile ci --locked --workspace
if ! wait "$venv"; then
    cat .venv.log >&2
    exit 1
fi
rm -f .venv.log
scripts/build.sh
python=$(scripts/venv.sh)
"$python" -m pytest -q -n auto --dist worksteal tests
