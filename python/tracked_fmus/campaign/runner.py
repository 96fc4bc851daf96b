"""Runs a campaign on dask.distributed: an embedded `LocalCluster` (one
single-threaded worker process per core) by default, or the cluster behind
the address of an existing scheduler.

One run is one dask task (`execute.run`): a run takes about a second, so a
task's cost to dask (a few milliseconds) is small beside it, and the
scheduler balances the runs over the workers as they finish. The client
keeps each record as its run finishes (`storage.PartWriter`), so an
interrupted campaign resumes where it stopped.

On a cluster every worker needs this package installed (`pip install` of
the same version as the client, with its dependencies): the campaign checks
the workers' version before it starts (`check_workers`), and ships the FMU
archives with a worker plugin (`execute.FmuArchives`), to the workers present
and to those that join later.

A scheduler on plain TCP lets anyone who reaches its port run code on every
worker: on anything but a trusted network use a `tls://` scheduler; the
client's certificates are the `security` argument (`client_security` makes
it from certificate files) or those of dask's configuration.
A cluster the client cannot use (no answer, a certificate missing or
refused, workers without this package) is refused with one line
(`ClusterError`, a `SpecError`) before any run starts.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import hashlib
import logging
import os
import pathlib
import signal
import sys
import time
from dataclasses import dataclass, field

from .. import __version__, default_fmus
from . import execute, storage
from .security import ClusterError, check_security, client_security, is_loopback, refusal, scheduler_address, scheme
from .spec import Spec, SpecError, load, parse

#: How long the client tries to reach a scheduler; a refused certificate or
#: a plain client at a TLS scheduler fails at once.
CONNECT_TIMEOUT_S = 30
#: How long it waits for the first worker to join the scheduler.
WORKER_TIMEOUT_S = 120

#: The folder of the FMU archives when none is given: dist/ under the
#: current folder (where scripts/build.sh writes them), or the folder named
#: by the environment variable TRACKED_FMUS_DIST.
DIST = default_fmus()


@dataclass
class Result:
    """What one invocation did."""

    out: pathlib.Path
    spec: Spec
    #: runs of the campaign
    total: int
    #: runs this invocation executed
    executed: int
    #: True if it stopped before every run was done (nothing combined then)
    interrupted: bool = False
    #: runs.parquet as a data frame (None if interrupted)
    frame: object = None
    #: figures of the execution (see `report._execution_text`)
    execution: dict = field(default_factory=dict)
    dashboard: str | None = None


def archives(fmus: pathlib.Path, spec: Spec) -> dict[str, bytes]:
    """The FMU archives the scenario's loop needs, by file name."""
    from .spec import UNITS

    units = ["plant", "controller"] + (["estimator"] if spec.has_estimator else [])
    out = {}
    for unit in units:
        path = pathlib.Path(fmus) / UNITS[unit]
        if not path.exists():
            raise SpecError(f"{unit}: {path.name} is not in {fmus} (build the FMUs first: scripts/build.sh)")
        out[UNITS[unit]] = path.read_bytes()
    return out


def check_workers(client):
    """Refuses (`ClusterError`, a `SpecError`) a cluster whose workers lack
    this package or run another version of it: their runs would fail, or
    differ."""

    def worker_version():
        try:
            import tracked_fmus
        except ImportError:
            return None
        return tracked_fmus.__version__

    versions = client.run(worker_version)
    wrong = {w: v for w, v in versions.items() if v != __version__}
    if wrong:
        w, v = next(iter(wrong.items()))
        found = "does not have tracked_fmus" if v is None else f"has tracked_fmus {v}"
        raise ClusterError(f"{len(wrong)} of {len(versions)} workers cannot run the campaign: worker {w} {found}, "
                           f"the client {__version__}; install this version on every worker "
                           "(pip install <the checkout or its wheel>)")


@contextlib.contextmanager
def connect(workers: int | None = None, scheduler: str | None = None, dashboard: str | None = ":8787",
            log=print, security=None):
    """A dask client: of the scheduler at `scheduler` (an address such as
    tls://host:8786 or tcp://host:8786, or a scheduler file), else of a new
    `LocalCluster` of `workers` single-threaded worker processes (default:
    one per core) on this machine's loopback interface, with its dashboard
    at `dashboard` (None: none). Yields (client, description of the cluster).

    `security`: the client's `distributed.security.Security` for a tls://
    scheduler (`client_security(scheduler, ca, cert, key)` makes one from
    certificate files); None: for a tls:// scheduler, the certificates of
    dask's configuration (`distributed.comm.tls.*`), else dask's defaults.
    Raises `ClusterError` (one line) if the client cannot use the cluster:
    no scheduler answering within `CONNECT_TIMEOUT_S`, a certificate missing
    or refused by either side, a plain client at a TLS scheduler or the
    reverse, no worker joining within `WORKER_TIMEOUT_S`."""
    from distributed import Client, LocalCluster

    if scheduler:
        address = scheduler_address(scheduler)
        if security is None:
            security = client_security(address)
        else:
            check_security(address, security)
        if scheme(address) == "tcp" and not is_loopback(address):
            log(f"  {address} is plain TCP: anyone who reaches it can run code on its workers; outside a trusted "
                "network use a tls:// scheduler (docs/campaigns.md)")
        try:
            client = Client(address, security=security, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, RuntimeError, TypeError, ValueError) as e:
            raise refusal(address, e, security, CONNECT_TIMEOUT_S) from None
        try:
            if not client.scheduler_info()["workers"]:
                log("  waiting for a worker to join the scheduler ...")
            try:
                client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
            except (TimeoutError, asyncio.TimeoutError):
                hint = (" (workers of a tls:// scheduler need certificates signed by its CA: dask worker ADDRESS "
                        "--tls-ca-file ... --tls-cert ... --tls-key ...)") if scheme(address) == "tls" else ""
                raise ClusterError(f"{address}: no worker joined the scheduler within {WORKER_TIMEOUT_S} s"
                                   + hint) from None
            yield client, f"scheduler {client.scheduler.address}"
        finally:
            client.close()
        return
    if security is not None:
        raise ClusterError(LOCAL_SECURITY)
    workers = workers or os.cpu_count() or 1
    # The worker processes ignore Ctrl-C (which a terminal sends to all of
    # them): this process stops the campaign and closes the cluster.
    previous = _ignore_sigint()
    try:
        # (without a dashboard the scheduler still serves its health and
        # metrics pages: on a free port, not on the dashboard's 8787)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=dashboard, silence_logs=logging.ERROR,
                               scheduler_kwargs=None if dashboard else {"dashboard_address": "127.0.0.1:0"})
    finally:
        _restore_sigint(previous)
    with cluster, Client(cluster) as client:
        yield client, f"local cluster, {workers} worker process{'es' if workers > 1 else ''}"


LOCAL_SECURITY = ("security: is for the client of a scheduler (scheduler=...); the local cluster listens on this "
                  "machine's loopback interface only")


def _ignore_sigint():
    """Ignores SIGINT (in the main thread); returns the previous handler."""
    try:
        return signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        return None


def _restore_sigint(previous):
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


def _prepare_workers(client, blobs: dict[str, bytes], key: str):
    """Checks a cluster not started here has this package (`check_workers`), and ships the FMUs."""
    if client.cluster is None:
        check_workers(client)
    client.register_plugin(execute.FmuArchives(blobs, key))


def _slots(client) -> int:
    return sum(w.get("nthreads", 1) for w in client.scheduler_info(n_workers=-1)["workers"].values())


def _tasks(spec: Spec, draws: list[dict], runs: list[int], key: str) -> list[dict]:
    return [{"run": i, "seed": spec.noise_seed(i), "scenario": spec.run_scenario(draws[i], i), "master": spec.master,
             "overrides": spec.overrides(draws[i]), "has_estimator": spec.has_estimator, "fmus": key}
            for i in runs]


def _lost_record(task: dict, error: BaseException) -> dict:
    """The record of a run whose worker died running it (each time dask
    tried): a failure row, not a crash of the campaign."""
    from . import metrics as M

    return {"run": task["run"], "seed": task["seed"], "metrics": M.extract({}, task["has_estimator"]),
            "failure": f"the worker running it died ({type(error).__name__}: {error})", "wall_s": 0.0, "worker": ""}


def relative_label(path) -> str:
    """`path` relative to the current folder if it lies below it, else as given."""
    path = pathlib.Path(path)
    cwd = pathlib.Path.cwd()
    return str(path.resolve().relative_to(cwd)) if path.resolve().is_relative_to(cwd) else str(path)


def run_campaign(spec, out=None, fmus: pathlib.Path = DIST, workers: int | None = None,
                 scheduler: str | None = None, client=None, start_over: bool = False, progress: bool = True,
                 dashboard: str | None = ":8787", stop_after: int | None = None, log=print,
                 security=None) -> Result:
    """Runs the missing runs of a campaign and writes its results.

    `spec`: a path to a TOML file, TOML text, a dict or a `Spec`. `out`: the
    output folder (default results/campaigns/<spec name>). `fmus`: the
    folder of the FMU archives. The runs execute on `client` if given, else
    on the scheduler at `scheduler` (with the client's TLS certificates
    `security`, see `connect`), else on a new local cluster of `workers`
    processes. `start_over`: discard the runs of another (or this)
    campaign in `out` instead of refusing. `stop_after`: stop after that many
    runs of this invocation (as an interruption would). Raises `SpecError`
    for a bad spec, `ClusterError` (a `SpecError`) for a cluster it cannot
    use, and `storage.MismatchError` for a folder of another campaign, all
    before any run starts; KeyboardInterrupt stops cleanly
    (the finished runs are kept) and is raised again."""
    fmus = pathlib.Path(fmus)
    if client is None and scheduler:  # certificates missing or unusable: refused before the folder is touched
        if security is None:
            security = client_security(scheduler)
        else:
            check_security(scheduler_address(scheduler), security)
    elif client is None and security is not None:
        raise ClusterError(LOCAL_SECURITY)
    label = "spec"
    if isinstance(spec, Spec):
        label = spec.source
    elif isinstance(spec, dict):
        spec = parse(spec, fmus)
    elif isinstance(spec, str) and "\n" in spec:
        spec = parse(spec, fmus)
    else:
        path = pathlib.Path(spec)
        label = relative_label(path)
        spec = load(path, fmus)
    if out is None:
        stem = pathlib.Path(label).stem if label != "spec" else spec.scenario
        out = pathlib.Path("results") / "campaigns" / stem
    out = pathlib.Path(out)
    draws = spec.draw_all()  # refuses a bad draw before anything runs
    blobs = archives(fmus, spec)
    try:
        execute.check_loop(fmus, spec.scenario_object(), spec.master)
    except Exception as e:  # noqa: BLE001 - every run would fail so
        raise SpecError(f"scenario: {spec.scenario} cannot be set up with the FMUs in {fmus} "
                        f"({type(e).__name__}: {e}); are they older than this package's scenarios? "
                        "rebuild them: scripts/build.sh") from None
    key = execute.digest(blobs)
    identity = {**spec.identity(), "fmus": key}
    folder = storage.CampaignDir(out)
    # the folder is written only once the cluster has taken the FMUs: a refused cluster leaves it as it was
    records = folder.check(identity, start_over)
    missing = [i for i in range(spec.runs) if i not in records]
    result = Result(out, spec, spec.runs, 0)
    execution = {"total": spec.runs, "executed": 0}
    claim = functools.partial(folder.claim, identity, spec.text, start_over)
    if missing:
        result.interrupted = _execute(spec, draws, missing, key, blobs, folder, records, execution, result,
                                      client, workers, scheduler, security, dashboard, progress, stop_after, log,
                                      claim)
    else:
        claim()
    result.executed, result.execution = execution["executed"], execution
    if result.interrupted:
        return result
    result.frame = finish(spec, folder, records, identity, label, execution)
    return result


def _execute(spec, draws, missing, key, blobs, folder, records, execution, result, client, workers, scheduler,
             security, dashboard, progress, stop_after, log, claim) -> bool:
    """Runs `missing` on dask, calling `claim()` once the workers are ready
    (before the first run); True if it stopped before the end."""
    start = time.perf_counter()
    stopped_by_user, previous = False, None
    try:
        with contextlib.ExitStack() as stack:
            if client is None:
                client, description = stack.enter_context(connect(workers, scheduler, dashboard, log, security))
            else:
                description = "the caller's client"
            _prepare_workers(client, blobs, key)
            claim()
            slots = _slots(client)
            # the link of a scheduler not started here: where it serves a
            # dashboard (`dask scheduler` does unless --no-dashboard)
            link = client.dashboard_link if (client.cluster is None or dashboard) else None
            result.dashboard = link
            log(f"campaign {spec.scenario}: {len(missing)} of {spec.runs} runs to do ({spec.runs - len(missing)} in "
                f"{folder.path}); dask: {description}, {slots} worker slot{'s' if slots != 1 else ''}"
                + (f"; dashboard: {link}" if link else ""))
            execution.update(cluster=description, workers=slots)
            try:
                interrupted = _submit_and_collect(client, spec, draws, missing, key, folder, records, execution,
                                                  progress, stop_after, start)
            except KeyboardInterrupt:
                # a second Ctrl-C must not cut the cluster's shutdown short
                stopped_by_user, interrupted, previous = True, True, _ignore_sigint()
            if interrupted:
                done = sum(1 for i in range(spec.runs) if i in records)
                log(f"campaign interrupted: {done} of {spec.runs} runs are in {folder.path}; "
                    "run the same command again to run the other ones")
    finally:
        _restore_sigint(previous)
    if stopped_by_user:
        raise KeyboardInterrupt
    return interrupted


def _submit_and_collect(client, spec, draws, missing, key, folder, records, execution, progress, stop_after,
                        start) -> bool:
    """One task per missing run; each record written as its run finishes.
    True if it stopped early (`stop_after`)."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    tasks = _tasks(spec, draws, missing, key)
    ident = key[:8] + hashlib.sha256(repr(spec.identity()).encode()).hexdigest()[:8]
    t0 = time.perf_counter()
    execution["startup_s"] = t0 - start
    futures = client.map(execute.run, tasks, key=[f"campaign-{ident}-run-{t['run']}" for t in tasks])
    task_of = {f.key: t for f, t in zip(futures, tasks)}
    done_here, in_task, failed = 0, 0.0, 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=spec.runs, initial=spec.runs - len(missing), unit="run", desc="campaign", file=sys.stderr,
                   dynamic_ncols=True, smoothing=0.05)
    try:
        with folder.writer() as writer:
            for future in as_completed(futures):
                task = task_of.pop(future.key)
                try:
                    record = future.result()
                except KilledWorker as e:
                    record = _lost_record(task, e)
                future.release()
                record["params"] = draws[task["run"]]
                writer.write(record)
                records[task["run"]] = record
                done_here += 1
                in_task += record["wall_s"]
                failed += bool(record["failure"])
                if bar is not None:
                    bar.update(1)
                    if failed:
                        bar.set_postfix(failed=failed, refresh=False)
                if stop_after is not None and done_here >= stop_after and task_of:
                    return True
        return False
    finally:
        wall = time.perf_counter() - t0
        if task_of:
            previous = _ignore_sigint()
            try:
                client.cancel([f for f in futures if f.key in task_of])
            finally:
                _restore_sigint(previous)
        if bar is not None:
            bar.close()
        slots = execution["workers"]
        execution.update(executed=done_here, wall_s=wall, in_task_s=in_task,
                         overhead_s=(wall * slots - in_task) / done_here if done_here else 0.0)


def finish(spec: Spec, folder: storage.CampaignDir, records: dict, identity: dict, label: str, execution: dict):
    """Combines the records into runs.parquet and writes summary.md and the
    plots; returns the table as a data frame."""
    from . import report

    table = storage.table(spec, records, identity)
    folder.write_table(table)
    frame = table.to_pandas()
    written = report.plots(frame, spec, folder.path / "plots")
    text = report.summary(frame, spec, label, execution, written, folder.path)
    (folder.path / "summary.md").write_text(text)
    return frame


def rerun(spec: Spec, run: int, fmus: pathlib.Path = DIST) -> dict:
    """Run `run` of the campaign again, alone, in this process (no dask):
    its record (metrics, failure) with its parameters."""
    if not 0 <= run < spec.runs:
        raise SpecError(f"--rerun: run {run} is not one of the campaign's runs 0 .. {spec.runs - 1}")
    draws = spec.draw(run)
    spec.draw_all(run + 1)[run]  # the range check of the draws
    execute.use_folder("local", fmus)
    record = execute.run(_tasks(spec, {run: draws}, [run], "local")[0])
    record["params"] = draws
    return record
