#!/usr/bin/env bash
# The main job: builds the FMUs, runs the scenarios through fmpy and writes
# CSV files and plots into results/, then the reference results of the FMUs
# and SSPs (the FMI cross-check layout) into dist/reference-results/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
python=$(scripts/venv.sh)
"$python" tests/main_job.py --fmus dist --out results "$@"
"$python" tests/reference_results.py --fmus dist --out dist/reference-results
