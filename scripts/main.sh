#!/usr/bin/env bash
# The main job: builds the FMUs, then `tracked-fmus main` runs the scenarios
# through fmpy and writes CSV files and plots into results/, a small campaign,
# and the reference results of the FMUs and SSPs (the FMI cross-check
# layout) into dist/reference-results/. Arguments go to `tracked-fmus main`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
scripts/venv.sh >/dev/null
exec .venv/bin/tracked-fmus main --fmus dist --out results "$@"
