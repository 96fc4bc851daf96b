#!/usr/bin/env bash
# A longer run of the random FMI call sequences than the tests make (figures,
# not a pass/fail gate): scripts/fuzz.sh [SEEDS (default 0-999)] [CALLS (default 2000)]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh >/dev/null
python=$(scripts/venv.sh)
"$python" tests/call_sequences.py --fmus dist --seeds "${1:-0-999}" --calls "${2:-2000}"
