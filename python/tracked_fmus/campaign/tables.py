"""Tables of many small campaigns: one campaign per cell of a table, each
cell a spec built in Python (a scenario, its fixed parameters, a number of
noise seeds), all run through `runner.run_campaign` on one dask client, and
each cell reported by the median, 95th percentile and worst over its seeds
(`report.stats`, the figures of its `summary.md`).

    from tracked_fmus.campaign import tables
    cells = [tables.Cell(("mu_t -20 %",), "mu_t-20",
                         tables.cell_spec("D_estimated_tramming_noisy", runs=20, plant={"mu_t": 0.64}))]
    results = tables.run_cells(cells, out="results/x", fmus="dist", workers=2)
    tables.triple(results[0], "path_max_m", 100, 2)   # "1.21 / 1.80 / 2.05" (cm)

Each cell's campaign keeps its own folder under `out` (`runs.parquet`,
`summary.md`, plots, and the `spec.toml` it was run from, so that any of its
runs can be rerun alone with `scripts/campaign.sh OUT/CELL/spec.toml --rerun
RUN`). A cell's values depend on its spec only: the same cell gives the same
figures on any number of workers, alone or among other cells.

This module adds nothing to the spec format: a cell's spec is the dict a
TOML file would parse to, written out as TOML (`toml_text`) and checked by
`spec.parse` like any other spec.
"""

from __future__ import annotations

import math
import pathlib
import time
from dataclasses import dataclass, field

from . import metrics as M
from . import runner
from .spec import Spec, parse


@dataclass(frozen=True)
class Cell:
    """One cell of a table: its labels (row and column, as the table
    prints them), the folder of its campaign (relative to the table's
    output folder) and its spec (a dict as a TOML spec parses to)."""

    labels: tuple
    folder: str
    spec: dict


@dataclass
class CellResult:
    cell: Cell
    spec: Spec
    #: runs.parquet of the cell's campaign
    frame: object
    #: {metric name: {"n", "median", "p95", "worst", "worst_run"}} (`report.stats`; n = 0: no run has it)
    stats: dict
    out: pathlib.Path
    wall_s: float = 0.0
    execution: dict = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return len(self.frame)

    @property
    def passed(self) -> int:
        return int(self.frame["passed"].sum())

    @property
    def failed(self) -> int:
        return int((self.frame["failure"] != "").sum())

    @property
    def spun_out(self) -> int:
        return int(self.frame["spin_out"].sum())


def cell_spec(scenario: str, runs: int, seed: int = 1000, t_end: float | None = None, master: str | None = None,
              plant: dict | None = None, controller: dict | None = None, estimator: dict | None = None,
              criteria: dict | None = None) -> dict:
    """A spec as a dict: every parameter fixed (the table's cell), run i
    with noise seed `seed + i`; `criteria` None: the scenario's goals."""
    spec = {"scenario": scenario, "runs": int(runs), "seed": int(seed)}
    if t_end is not None:
        spec["t_end"] = float(t_end)
    if master is not None:
        spec["master"] = master
    for name, table in (("plant", plant), ("controller", controller), ("estimator", estimator),
                        ("criteria", criteria)):
        if table:
            spec[name] = dict(table)
    return spec


def _toml_value(key: str, value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{key}: {value} cannot be written as a spec value")
        return repr(value)  # round-trips exactly
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, dict) and len(value) == 1:  # a distribution: { uniform = [a, b] }
        (kind, args), = value.items()
        return f"{{ {kind} = [{', '.join(_toml_value(key, a) for a in args)}] }}"
    raise ValueError(f"{key}: {value!r} cannot be written as a spec value")


def toml_text(spec: dict, comment: str = "") -> str:
    """The TOML text of a spec dict (top-level keys, then one table per
    section), which `spec.parse` reads back to the same values."""
    lines = [f"# {line}" for line in comment.splitlines()]
    tables = {k: v for k, v in spec.items() if isinstance(v, dict)}
    for key, value in spec.items():
        if key not in tables:
            lines.append(f"{key} = {_toml_value(key, value)}")
    for name, table in tables.items():
        lines += ["", f"[{name}]"]
        lines += [f"{k} = {_toml_value(f'{name}.{k}', v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _label(path: pathlib.Path) -> str:
    """How a cell's summary names its spec file: relative to the current
    folder where it lies below it."""
    return runner.relative_label(path)


def run_cells(cells: list[Cell], out, fmus=runner.DIST, workers: int | None = None, scheduler: str | None = None,
              client=None, start_over: bool = True, log=print, security=None) -> list[CellResult]:
    """Runs the campaign of each cell into `out / cell.folder`, one after
    the other on one dask client (`client`, else the scheduler at
    `scheduler` with the client's TLS certificates `security`, see
    `runner.connect`, else a new local cluster of `workers` processes), and
    returns their results in the order of `cells`. `start_over`: run every
    run again (False: keep the runs a folder already holds for the same
    campaign, as `run_campaign` does). Every spec is checked before the
    first run starts (`SpecError`)."""
    out, fmus = pathlib.Path(out), pathlib.Path(fmus)
    folders = [c.folder for c in cells]
    if len(set(folders)) != len(folders):
        raise ValueError("two cells share a campaign folder")
    specs = []
    for cell in cells:
        path = out / cell.folder / "spec.toml"
        text = toml_text(cell.spec, comment=f"cell {' / '.join(map(str, cell.labels))}")
        specs.append(parse(text, fmus, source=_label(path)))
    if client is None:
        with runner.connect(workers, scheduler, dashboard=None, log=log, security=security) as (own, description):
            log(f"  {len(cells)} campaigns, {sum(s.runs for s in specs)} runs; dask: {description}")
            return _run(cells, specs, out, fmus, own, start_over, log)
    return _run(cells, specs, out, fmus, client, start_over, log)


def _run(cells, specs, out, fmus, client, start_over, log) -> list[CellResult]:
    from . import report

    results = []
    for k, (cell, spec) in enumerate(zip(cells, specs)):
        start = time.perf_counter()
        result = runner.run_campaign(spec, out / cell.folder, fmus, client=client, start_over=start_over,
                                     progress=False, dashboard=None, log=lambda *a: None)
        wall = time.perf_counter() - start
        frame = result.frame
        stats = {s["metric"].name: {key: v for key, v in s.items() if key != "metric"}
                 for s in report.stats(frame, spec)}
        cr = CellResult(cell, spec, frame, stats, out / cell.folder, wall, result.execution)
        results.append(cr)
        log(f"  [{k + 1}/{len(cells)}] {' / '.join(map(str, cell.labels))}: {cr.passed} / {cr.runs} passed, "
            f"{wall:.1f} s")
    return results


def values(result: CellResult, metric: str) -> tuple[float, float, float]:
    """(median, 95th percentile, worst) of a metric over the cell's runs
    that have it (NaN if none has)."""
    s = result.stats[metric]
    if not s.get("n"):
        return (math.nan, math.nan, math.nan)
    return (s["median"], s["p95"], s["worst"])


def triple(result: CellResult, metric: str, scale: float = 1.0, digits: int = 2) -> str:
    """"median / p95 / worst" of a metric, times `scale`."""
    def f(v):
        if math.isnan(v):
            return "-"
        return "inf" if math.isinf(v) else f"{v * scale:.{digits}f}"
    return " / ".join(f(v) for v in values(result, metric))


def pass_rate(result: CellResult) -> str:
    """"passed / runs", with the failed and spun-out runs where there are."""
    text = f"{result.passed} / {result.runs}"
    notes = [f"{n} {what}" for n, what in ((result.failed, "failed"), (result.spun_out, "spun out")) if n]
    return text + (f" ({', '.join(notes)})" if notes else "")


def criteria_text(criteria: dict) -> str:
    """The pass criteria in words, units as the metrics' names give them."""
    units = {"path_max_m": ("distance to the path", 100.0, "cm"),
             "est_position_rms_m": ("position error RMS", 100.0, "cm"),
             "est_heading_rms_deg": ("heading error RMS", 1.0, "deg"),
             "est_yaw_rate_rms_rad_s": ("yaw-rate error RMS", 1.0, "rad/s")}
    parts = []
    for name, limit in criteria.items():
        what, scale, unit = units.get(name, (f"`{name}`", 1.0, ""))
        parts.append(f"{what} <= {limit * scale:g}{' ' + unit if unit else ''}")
    return ", ".join(parts)


def goals(has_estimator: bool, path_max_m: float | None = None) -> dict:
    """The campaign's default criteria (the scenario goals,
    `metrics.default_criteria`), with another path goal where the scenario
    has a tighter one."""
    out = M.default_criteria(has_estimator)
    if path_max_m is not None:
        out["path_max_m"] = float(path_max_m)
    return out
