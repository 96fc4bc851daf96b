#!/usr/bin/env bash
# A Monte Carlo campaign of the closed loop on dask (`tracked-fmus campaign`):
#
#   scripts/campaign.sh SPEC [--workers N] [--scheduler ADDRESS] [--out DIR] [--force]
#   scripts/campaign.sh SPEC --rerun RUN       # one run again, alone
#   scripts/campaign.sh bench [SPEC]           # runs/s on 1 and 2 workers, dask's overhead
#
# SPEC is a TOML file (examples: campaigns/). Builds the FMUs into dist/ if
# they are missing; see docs/campaigns.md.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/venv.sh >/dev/null
for fmu in TrackedVehiclePlant TrackedVehicleController TrackedVehicleEstimator; do
    if [ ! -f "dist/$fmu.fmu" ]; then
        scripts/build.sh >&2
        break
    fi
done
if [ "${1:-}" = "bench" ]; then
    shift
    exec .venv/bin/tracked-fmus campaign-bench "$@"
fi
exec .venv/bin/tracked-fmus campaign "$@"
