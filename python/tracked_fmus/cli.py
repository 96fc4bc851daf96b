"""The console command `tracked-fmus`: the jobs of the project, each a
subcommand with its own `--help`.

    tracked-fmus main                    the scenarios, their plots, a campaign, the reference results
    tracked-fmus study [STUDY ...]       the many-seed studies behind docs/results.md
    tracked-fmus baselines [SCENARIO ...]  compare the FMUs against the stored regression baselines
    tracked-fmus bench                   time spent in the FMUs and in Python, per step
    tracked-fmus reference-results       reference results in the FMI cross-check layout
    tracked-fmus run SCENARIO            one scenario: its CSV, plots and metrics
    tracked-fmus scenarios               the scenarios, one line each
    tracked-fmus campaign SPEC           a Monte Carlo campaign on dask
    tracked-fmus campaign-bench [SPEC]   a campaign's throughput on 1 and 2 local workers

Every subcommand takes `--fmus DIR`, the folder of the three FMU archives
(default: $TRACKED_FMUS_DIST, else dist/ in the current folder, where
scripts/build.sh writes them).
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import sys

from tracked_fmus import __version__, default_fmus


def _fmus_argument(p):
    p.add_argument("--fmus", type=pathlib.Path, default=default_fmus(),
                   help="folder of the FMU archives (default: $TRACKED_FMUS_DIST, else dist/)")


def _run(args) -> int:
    import json
    import math

    from tracked_fmus.jobs import main

    args.out.mkdir(parents=True, exist_ok=True)
    metrics = main.closed_loop(args.scenario)(args.fmus, args.out, master=args.master)
    clean = {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in metrics.items()}
    print(json.dumps(clean, indent=1, default=str))
    print(f"-> {args.out}/{args.scenario}.csv, {args.scenario}.png")
    return 0


def _scenarios(args) -> int:
    from tracked_fmus import scenarios as S

    for name, sc in S.SCENARIOS.items():
        print(f"{name:34s} {sc.title}")
    return 0


def _campaign(rest) -> int:
    from tracked_fmus.campaign import __main__ as campaign

    return campaign.main(rest, prog="tracked-fmus campaign")


def _campaign_bench(rest) -> int:
    from tracked_fmus.campaign import bench

    bench.main(rest)
    return 0


#: Subcommands that are a module of `tracked_fmus.jobs`: (name, module, help). Each module has
#: `add_arguments(parser)` and `run(args)`, and its docstring is the subcommand's description.
JOBS = [
    ("main", "main", "the main job: scenarios, plots, a campaign, the reference results"),
    ("study", "study", "the many-seed studies behind docs/results.md"),
    ("baselines", "baselines", "compare the FMUs against the stored regression baselines (or --write them)"),
    ("bench", "bench", "time in the FMUs and in Python per step (figures, not assertions)"),
    ("reference-results", "reference_results", "reference results in the FMI cross-check layout"),
]

#: Subcommands with a command line of their own: everything after the name
#: goes to it (its own --help included).
PASSED_ON = {"campaign": _campaign, "campaign-bench": _campaign_bench}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tracked-fmus", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"tracked-fmus {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    from tracked_fmus import scenarios as S
    from tracked_fmus.jobs import one_of

    for name, module, help_ in JOBS:
        job = importlib.import_module(f"tracked_fmus.jobs.{module}")
        q = sub.add_parser(name, help=help_, description=job.__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        _fmus_argument(q)
        job.add_arguments(q)
        q.set_defaults(func=job.run)

    q = sub.add_parser("run", help="one scenario: its CSV, plots and metrics",
                       description="Runs one scenario through fmpy; writes its CSV and plots, prints its metrics.")
    q.add_argument("scenario", metavar="SCENARIO", type=one_of(list(S.SCENARIOS), "scenario"),
                   help="a scenario's name (`tracked-fmus scenarios` lists them)")
    _fmus_argument(q)
    q.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results"), help="output folder (default results)")
    q.add_argument("--master", choices=["ordered", "jacobi"], default="ordered",
                   help="ordered (Gauss-Seidel) or Jacobi stepping (default ordered)")
    q.set_defaults(func=_run)

    q = sub.add_parser("scenarios", help="the scenarios, one line each")
    q.set_defaults(func=_scenarios)

    # (listed here for the help; main() hands their arguments on before parsing)
    sub.add_parser("campaign", help="a Monte Carlo campaign on dask (SPEC: a TOML file)", add_help=False)
    sub.add_parser("campaign-bench", help="a campaign's throughput on 1 and 2 local workers", add_help=False)

    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in PASSED_ON:
        return PASSED_ON[argv[0]](argv[1:])
    args = parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
