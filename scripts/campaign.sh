#!/usr/bin/env bash
# A Monte Carlo campaign of the closed loop on dask (see tests/campaign):
#
#   scripts/campaign.sh SPEC [--workers N] [--scheduler ADDRESS] [--out DIR] [--force]
#   scripts/campaign.sh SPEC --rerun RUN       # one run again, alone
#   scripts/campaign.sh bench [SPEC]           # runs/s on 1 and 2 workers, dask's overhead
#
# SPEC is a TOML file (examples: tests/campaigns/). Without --scheduler the
# runs execute on a local cluster of one worker process per core; with it, on
# the workers of that dask scheduler. Results: DIR/runs.parquet, summary.md,
# plots/ (default DIR: results/campaigns/<spec name>). Rerunning an
# interrupted campaign into the same DIR runs only the missing runs.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
python=$("$root/scripts/venv.sh")
for fmu in TrackedVehiclePlant TrackedVehicleController TrackedVehicleEstimator; do
    if [ ! -f "$root/dist/$fmu.fmu" ]; then
        "$root/scripts/build.sh" >&2
        break
    fi
done
export PYTHONPATH="$root/tests${PYTHONPATH:+:$PYTHONPATH}"
if [ "${1:-}" = "bench" ]; then
    shift
    exec "$python" -m campaign.bench "$@"
fi
exec "$python" -m campaign "$@"
