#!/usr/bin/env bash
# Creates (once) the Python virtual environment .venv with this project's
# package `tracked_fmus` installed in editable mode, with its dependencies
# (fmpy, numpy, matplotlib, dask.distributed, pyarrow, pandas, tqdm, bokeh)
# and the extras `test` (pytest, libcosimpy) and `build` (cargo-zigbuild and
# ziglang for the portable linux64 build, scripts/build.sh), all declared in
# pyproject.toml; reinstalls when pyproject.toml changes. Prints the
# venv's python's path.
set -euo pipefail
cd "$(dirname "$0")/.."
stamp=.venv/.pyproject.sha256
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ] \
    || ! .venv/bin/python -c "import tracked_fmus, fmpy, pytest, libcosimpy, ziglang" 2>/dev/null \
    || [ ! -x .venv/bin/cargo-zigbuild ]; then
    [ -x .venv/bin/python ] || python3 -m venv .venv >&2
    .venv/bin/python -m pip install --quiet --upgrade pip >&2
    .venv/bin/python -m pip install --quiet -e ".[test,build]" >&2
    echo "$want" >"$stamp"
fi
echo "$PWD/.venv/bin/python"
