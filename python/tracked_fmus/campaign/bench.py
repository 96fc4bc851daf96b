"""Throughput of a campaign on 1 and 2 local dask workers, and what dask
itself costs per run (figures, not assertions):

- the same runs in this process without dask (the baseline),
- the campaign on a local cluster of 1 and of 2 worker processes: runs per
  second (from the first task submitted to the last result, without the
  cluster's start), and the workers' time per run outside the runs,
- a no-op task: its round trip (submit, then wait for the result, one at a
  time) and its cost in a batch (2000 tasks mapped at once).

    tracked-fmus campaign-bench [SPEC] [--runs N]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
import time

from . import execute
from .. import campaign_spec
from .runner import DIST, connect, run_campaign
from .spec import load

DEFAULT_SPEC = campaign_spec("bench")


def baseline(spec, fmus: pathlib.Path) -> float:
    """Seconds for every run of `spec` one after the other in this process."""
    from .runner import _tasks

    draws = spec.draw_all()
    execute.use_folder("local", fmus)
    start = time.perf_counter()
    for task in _tasks(spec, draws, list(range(spec.runs)), "local"):
        execute.run(task)
    return time.perf_counter() - start


def noop_costs(workers: int = 2, round_trips: int = 200, batch: int = 2000) -> tuple[float, float]:
    """(seconds per no-op round trip, seconds per no-op task in a batch)."""
    with connect(workers, dashboard=None, log=lambda *a: None) as (client, _):
        client.submit(execute.noop, -1, pure=False).result()
        start = time.perf_counter()
        for i in range(round_trips):
            client.submit(execute.noop, i, pure=False).result()
        trip = (time.perf_counter() - start) / round_trips
        start = time.perf_counter()
        client.gather(client.map(execute.noop, range(batch), pure=False))
        per_task = (time.perf_counter() - start) / batch
    return trip, per_task


def _cpu() -> tuple[float, float] | None:
    """(busy, total) jiffies of the whole machine so far (Linux), or None."""
    try:
        fields = [float(x) for x in pathlib.Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    except (OSError, ValueError):
        return None
    return sum(fields) - fields[3] - fields[4], sum(fields)


def _busy_cores(before, after) -> str:
    """Cores the whole machine kept busy between two `_cpu()` readings."""
    if before is None or after is None or after[1] <= before[1]:
        return "?"
    return f"{(after[0] - before[0]) / (after[1] - before[1]) * (os.cpu_count() or 1):.2f}"


def main(argv=None):
    p = argparse.ArgumentParser(prog="tracked-fmus campaign-bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", nargs="?", type=pathlib.Path, default=DEFAULT_SPEC)
    p.add_argument("--runs", type=int, help="override the spec's number of runs")
    p.add_argument("--repeat", type=int, default=1, help="measure each configuration this many times (interleaved)")
    p.add_argument("--fmus", type=pathlib.Path, default=DIST, help="folder of the FMU archives (default: dist)")
    p.add_argument("--no-baseline", action="store_true", help="skip the in-process baseline")
    args = p.parse_args(argv)
    spec = load(args.spec, args.fmus)
    if args.runs:
        spec.runs = args.runs
    print(f"{spec.runs} runs of {spec.scenario} ({args.spec.name}); {os.cpu_count()} cores; "
          f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows, rates, frames = [], {1: [], 2: []}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            if not args.no_baseline:
                before = _cpu()
                wall = baseline(spec, args.fmus)
                rows.append(("in this process, no dask", 1, wall, spec.runs / wall, wall / spec.runs, 0.0, "",
                             _busy_cores(before, _cpu())))
            for workers in (1, 2):
                before = _cpu()
                r = run_campaign(spec, pathlib.Path(tmp) / f"w{workers}", args.fmus, workers=workers,
                                 start_over=True, progress=False, dashboard=None, log=lambda *a: None)
                busy = _busy_cores(before, _cpu())
                e = r.execution
                frames.setdefault(workers, r.frame)
                rates[workers].append(e["executed"] / e["wall_s"])
                rows.append((f"local cluster, {workers} worker{'s' if workers > 1 else ''}", workers, e["wall_s"],
                             e["executed"] / e["wall_s"], e["in_task_s"] / e["executed"], e["overhead_s"],
                             f"{e['startup_s']:.1f} s", busy))
    same = frames[1].equals(frames[2])
    trip, per_task = noop_costs()
    print()
    print("| how | workers | wall [s] | runs/s | s per run in its task | workers' time per run outside it [ms] | "
          "cluster start + FMUs on the workers | cores busy (all processes) |")
    print("|---|---|---|---|---|---|---|---|")
    for how, w, wall, rate, in_task, overhead, startup, busy in rows:
        print(f"| {how} | {w} | {wall:.1f} | {rate:.3f} | {in_task:.3f} | {1e3 * overhead:.1f} | {startup} | {busy} |")
    print()
    best = {w: max(r) for w, r in rates.items()}
    print(f"2 workers / 1 worker: {best[2] / best[1]:.2f}x the throughput (best of {args.repeat}: "
          f"{best[1]:.3f} and {best[2]:.3f} runs/s); runs.parquet identical for 1 and 2 workers: {same}")
    print(f"no-op task on 2 workers: round trip {1e3 * trip:.2f} ms, {1e3 * per_task:.2f} ms per task in a batch of "
          "2000")
    if not args.no_baseline:
        base = min(r[2] for r in rows if r[0].startswith("in this")) / spec.runs
        one = min(r[2] for r in rows if r[1] == 1 and r[0].startswith("local")) / spec.runs
        print(f"1 worker against no dask: {1e3 * (one - base):.1f} ms more per run (best walls)")
    print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
