"""Command line of a campaign (`tracked-fmus campaign`):

    tracked-fmus campaign SPEC [--workers N] [--out DIR] [--fmus DIR] [--force]
    tracked-fmus campaign SPEC --scheduler tls://HOST:8786 --tls-ca-file CA --tls-cert CERT --tls-key KEY
    tracked-fmus campaign SPEC --rerun RUN      # one run again, alone, in this process

A scheduler on plain TCP (tcp://) runs code from anyone who reaches its
port, on every worker: use one on the loopback interface or a trusted
network only, else a TLS scheduler (docs/campaigns.md). The client's
certificates come from --tls-ca-file, --tls-cert and --tls-key, each one
not given from dask's configuration (distributed.comm.tls.ca-file,
distributed.comm.tls.client.cert, distributed.comm.tls.client.key).

Exit status: 0 done, 2 refused (bad spec, a folder of another campaign, a
cluster it cannot use: no scheduler answering, a certificate missing or
refused, workers without this package), 130 interrupted (rerun the same
command to resume).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from . import runner
from .spec import SpecError, load
from .storage import MismatchError


def main(argv=None, prog="python -m tracked_fmus.campaign") -> int:
    p = argparse.ArgumentParser(prog=prog, description="Monte Carlo campaign of the closed loop on dask.",
                                epilog=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", type=pathlib.Path, help="the campaign's TOML file")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--scheduler", help="address of an existing dask scheduler (tls://host:8786, or tcp://host:8786 "
                                       "on a trusted network) or a scheduler file; the runs then execute on its "
                                       "workers")
    p.add_argument("--tls-ca-file", metavar="PEM", help="certificate of the CA that signed the TLS scheduler's "
                                                        "certificate and this client's (default: dask's "
                                                        "distributed.comm.tls.ca-file)")
    p.add_argument("--tls-cert", metavar="PEM", help="this client's certificate, signed by that CA (default: "
                                                     "distributed.comm.tls.client.cert)")
    p.add_argument("--tls-key", metavar="PEM", help="this client's private key, unencrypted (default: "
                                                    "distributed.comm.tls.client.key; or in the --tls-cert file)")
    p.add_argument("--out", type=pathlib.Path, help="output folder (default: results/campaigns/<spec name>)")
    p.add_argument("--fmus", type=pathlib.Path, default=runner.DIST, help="folder of the FMU archives (default: dist)")
    p.add_argument("--force", action="store_true",
                   help="discard the runs already in the output folder and start over")
    p.add_argument("--dashboard", default=":8787",
                   help="address of the local cluster's dashboard (default :8787; 'none': no dashboard)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--rerun", type=int, metavar="RUN", help="run RUN again alone in this process, print its figures")
    args = p.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        p.error("--workers: at least 1")
    if args.workers is not None and args.scheduler:
        p.error("--workers is for the local cluster: the scheduler's cluster has the workers it has")
    tls = [args.tls_ca_file, args.tls_cert, args.tls_key]
    if any(tls) and not args.scheduler:
        p.error("--tls-ca-file, --tls-cert and --tls-key are for a TLS scheduler (--scheduler tls://HOST:PORT)")
    try:
        if args.rerun is not None:
            spec = load(args.spec, args.fmus)
            record = runner.rerun(spec, args.rerun, args.fmus)
            print(json.dumps({k: record[k] for k in ("run", "seed", "params", "failure", "metrics")}, indent=1))
            return 0
        security = runner.client_security(args.scheduler, *tls) if args.scheduler else None
        result = runner.run_campaign(args.spec, args.out, args.fmus, workers=args.workers, scheduler=args.scheduler,
                                     start_over=args.force, progress=not args.no_progress,
                                     dashboard=None if args.dashboard == "none" else args.dashboard,
                                     security=security)
    except (SpecError, MismatchError) as e:
        print(f"campaign: refused: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    frame = result.frame
    passed = int(frame["passed"].sum())
    print(f"campaign {result.spec.scenario}: {passed} / {len(frame)} passed; ran {result.executed} now; "
          f"{result.out}/summary.md, runs.parquet, plots/")
    e = result.execution
    if e.get("executed"):
        print(f"  {e['executed']} runs in {e['wall_s']:.1f} s on {e['workers']} worker slots: "
              f"{e['executed'] / e['wall_s']:.2f} runs/s, {e['in_task_s'] / e['executed']:.3f} s per run in its task, "
              f"{1e3 * e['overhead_s']:.1f} ms per run of dask and idle time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
