#!/usr/bin/env bash
# Benchmarks (figures, not assertions): native fmi2DoStep through the C ABI
# (bench-fmu, each FMU alone and in the three-FMU loop), then runs driven
# from Python (`tracked-fmus bench`). Arguments go to `tracked-fmus bench`
# (--quick: a smoke run).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh >/dev/null
cargo build --release --locked -q -p fmu-tests
./target/release/bench-fmu dist
scripts/venv.sh >/dev/null
exec .venv/bin/tracked-fmus bench --fmus dist "$@"
