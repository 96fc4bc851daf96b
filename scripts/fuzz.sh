#!/usr/bin/env bash
# A longer run of the random FMI call sequences than the tests make (figures,
# not a pass/fail gate): scripts/fuzz.sh [SEEDS (default 0-999)] [CALLS (default 2000)]
# Co-Simulation of the three FMUs and Model Exchange of the plant, FMI 2.0 (dist/)
# and FMI 3.0 (dist/fmi3/).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh >/dev/null
python=$(scripts/venv.sh)
for fmus in dist dist/fmi3; do
    for interface in "" --me; do
        "$python" tests/call_sequences.py --fmus "$fmus" --seeds "${1:-0-999}" --calls "${2:-2000}" $interface
    done
done
