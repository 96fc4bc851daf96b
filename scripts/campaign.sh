#!/usr/bin/env bash
# A Monte Carlo campaign of the closed loop on dask (`tracked-fmus campaign`):
#
#   scripts/campaign.sh SPEC [--workers N] [--scheduler ADDRESS] [--out DIR] [--force]
#   scripts/campaign.sh SPEC --scheduler tls://HOST:8786 --tls-ca-file CA --tls-cert CERT --tls-key KEY
#   scripts/campaign.sh SPEC --rerun RUN       # one run again, alone
#   scripts/campaign.sh bench [SPEC]           # runs/s on 1 and 2 workers, dask's overhead
#
# SPEC is a TOML file (examples: campaigns/). Builds the FMUs into dist/ if
# they are missing; see docs/campaigns.md. A scheduler on plain TCP
# (tcp://) lets anyone who reaches its port run code on every worker: use
# one only on the loopback interface or a trusted network, else a TLS
# scheduler with certificates (docs/campaigns.md, "On a cluster").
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
