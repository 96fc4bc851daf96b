"""What a dask worker does: hold the FMUs, run one closed-loop run, return
its record.

This module is imported on the workers, so it needs only numpy, fmpy, dask
and the project's `scenarios` and `cosim` (no pandas, pyarrow or matplotlib).

The FMU archives travel with the campaign: `FmuArchives`, a worker plugin
registered once per campaign, writes them into each worker's local directory
and unpacks them there once per worker process (`cosim.unpacked` caches the
extraction), so a worker needs no shared file system and no copy of dist/, and
a rebuild of dist/ during a campaign does not change the FMUs its runs use.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import pathlib
import time
import zipfile

from distributed import WorkerPlugin
from fmpy.fmi1 import FMICallException

#: digest of the archives -> folder holding them, in this worker process
_FOLDERS: dict[str, pathlib.Path] = {}


def digest(archives: dict[str, bytes]) -> str:
    """A digest of FMU archives by their content (each member's name and
    bytes), not by the zip's own bytes: two packagings of the same binaries
    are the same FMUs."""
    h = hashlib.sha256()
    for name in sorted(archives):
        h.update(name.encode() + b"\0")
        with zipfile.ZipFile(io.BytesIO(archives[name])) as z:
            for info in sorted(z.infolist(), key=lambda i: i.filename):
                h.update(info.filename.encode() + b"\0" + z.read(info) + b"\0")
    return h.hexdigest()


class FmuArchives(WorkerPlugin):
    """Puts the campaign's FMU archives on every worker (present and future)
    and unpacks them there.

    It also stops the worker's statistical profiler: sampling the task
    thread's stack every 10 ms takes the GIL from a run that is busy in
    Python between its FMU calls, about a tenth of its time (the dashboard's
    profile page then stays empty for these workers)."""

    def __init__(self, archives: dict[str, bytes], key: str):
        self.archives, self.key = archives, key
        self.name = f"campaign-fmus-{key[:16]}"

    def setup(self, worker):
        for name in ("profile", "profile-cycle"):
            callback = getattr(worker, "periodic_callbacks", {}).get(name)
            if callback is not None:
                callback.stop()
        folder = pathlib.Path(worker.local_directory) / self.name
        install(self.archives, self.key, folder)


def install(archives: dict[str, bytes], key: str, folder: pathlib.Path) -> pathlib.Path:
    """Writes the archives into `folder` (once) and unpacks them in this
    process; `run` then finds them by `key`."""
    from tracked_fmus.cosim import unpacked

    folder.mkdir(parents=True, exist_ok=True)
    for name, data in archives.items():
        path = folder / name
        if not path.exists() or path.stat().st_size != len(data):
            tmp = path.with_suffix(f".tmp{os.getpid()}")
            tmp.write_bytes(data)
            tmp.replace(path)
        unpacked(path)
    _FOLDERS[key] = folder
    return folder


def use_folder(key: str, folder: pathlib.Path):
    """Runs in this process take their FMUs from `folder` (in-process runs)."""
    _FOLDERS[key] = pathlib.Path(folder)


def check_loop(fmus: pathlib.Path, scenario, master: str):
    """Builds the scenario's loop with its own parameters and frees it: raises
    (ValueError, with what is missing) where the driver code and the FMUs do
    not fit together, e.g. a recorded output or a parameter the FMUs do not
    have, which would fail every run the same way."""
    from tracked_fmus import scenarios as S

    system, record = S.build(fmus, scenario, master=master)
    try:
        for unit, names in record.items():
            missing = [n for n in names if n not in system.fmus[unit].variables]
            if missing:
                raise ValueError(f"the {unit} FMU has no {', '.join(missing)}")
    finally:
        system.free()


def simulate(fmus: pathlib.Path, scenario, overrides: dict, master: str):
    """`scenarios.simulate`, keeping the FMUs' own messages when a call
    fails: (data or None, failure message or "")."""
    from tracked_fmus import scenarios as S

    system, record = S.build(fmus, scenario, overrides.get("plant"), overrides.get("controller"),
                             overrides.get("estimator"), master)
    try:
        system.initialize()
        data = system.run(scenario.t_end, scenario.h, record, changes=scenario.changes)
        data["failure"] = system.failure
        return data, ""
    except FMICallException as e:  # an FMU refused a call: the run fails, with its messages
        messages = [f"{name}: {m}" for name, fmu in system.fmus.items() for m in fmu.errors()]
        where = getattr(e, "instance", None)
        return None, "; ".join(messages) or (f"{where}: {e}" if where else str(e))
    finally:
        system.free()


def run(task: dict) -> dict:
    """One run of a campaign. `task`: run, seed (the noise seed), scenario
    (a `scenarios.Scenario`), master, overrides ({unit: {name: value}}),
    has_estimator, fmus (digest of the archives). Returns the run's record:
    run, seed, metrics, failure ("" or why the run ended early), and
    wall_s, worker (how it ran; not part of the results). Never raises for a
    failing run: a Python exception in the run is its failure too (only a
    worker without the FMUs raises)."""
    from . import metrics as M
    from tracked_fmus import scenarios as S

    start = time.perf_counter()
    scenario = task["scenario"]
    overrides = {unit: dict(values) for unit, values in task["overrides"].items()}
    overrides["plant"] = {**overrides.get("plant", {}), "seed": task["seed"]}
    folder = _FOLDERS.get(task["fmus"])
    if folder is None:  # not a failure of the run: of this worker's set-up
        raise RuntimeError(f"the campaign's FMUs ({task['fmus'][:16]}) are not on this worker")
    failure, figures = "", {}
    try:
        data, failure = simulate(folder, scenario, overrides, task["master"])
        if data is not None:
            figures = S.metrics(scenario, data)
            failure = figures.get("failure", "") or ""
        else:
            figures = {"failed_at_s": 0.0}
    except FMICallException as e:  # refused while the loop was built (a parameter's value)
        failure, figures = f"{e}", {"failed_at_s": 0.0}
    except Exception as e:  # noqa: BLE001 - a row, never a lost run
        failure = f"{type(e).__name__}: {e}"
        figures = {}
    if failure:  # the figures of a run that ended early are not spin-outs
        figures = {"failed_at_s": math.nan, **figures, "spin_out": False}
    return {"run": task["run"], "seed": task["seed"], "metrics": M.extract(figures, task["has_estimator"]),
            "failure": failure, "wall_s": time.perf_counter() - start, "worker": _worker_name()}


def noop(x=None):
    """A task that does nothing: the benchmark's measure of dask's own cost."""
    return x


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except ValueError:
        return f"local-{os.getpid()}"
