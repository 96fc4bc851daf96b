#!/usr/bin/env bash
# Benchmarks (figures, not assertions): native fmi2DoStep through the C ABI,
# and a 10 s run driven from fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh >/dev/null
cargo build --release --locked -q -p fmu-tests
./target/release/bench-fmu dist
python=$(scripts/venv.sh)
"$python" tests/bench_fmpy.py dist
