#!/usr/bin/env bash
# Every test: Rust unit, property and ABI tests, then the fmpy-driven tests
# against the packaged FMUs, on every core (pytest-xdist; an idle worker takes
# tests from a busy one, so one long file does not hold up the run).
set -euo pipefail
cd "$(dirname "$0")/.."
# The Python environment, then the packaged FMUs (scripts/build.sh, which needs
# the environment's cargo-zigbuild), are made while cargo compiles and runs the
# Rust tests: the downloads, the serial stretches of the compilation and the
# single-threaded test binaries leave a core free. Their output goes to
# .test-build.log, shown if either fails.
(scripts/venv.sh >/dev/null && scripts/build.sh) >.test-build.log 2>&1 &
build=$!
if ! cargo test --profile ci --locked --workspace; then
    wait "$build" || true
    exit 1
fi
if ! wait "$build"; then
    cat .test-build.log >&2
    exit 1
fi
rm -f .test-build.log
python=$(scripts/venv.sh)
"$python" -m pytest -q -n auto --dist worksteal tests
