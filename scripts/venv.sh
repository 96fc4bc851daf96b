#!/usr/bin/env bash
# Creates (once) the Python virtual environment .venv with fmpy, numpy,
# matplotlib and pytest, dask.distributed, pyarrow, pandas, tqdm and bokeh
# for the campaigns, and cargo-zigbuild and ziglang for the portable linux64
# build (scripts/build.sh), and prints its python's path.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import fmpy, numpy, matplotlib, pytest, dask, distributed, bokeh, pyarrow, pandas, tqdm, libcosimpy, ziglang" 2>/dev/null \
    || [ ! -x .venv/bin/cargo-zigbuild ]; then
    python3 -m venv .venv >&2
    .venv/bin/python -m pip install --quiet --upgrade pip >&2
    .venv/bin/python -m pip install --quiet -r tests/requirements.txt >&2
fi
echo "$PWD/.venv/bin/python"
