"""A campaign's report: `summary.md` (pass rate; median, 95th percentile and
worst of every metric; the worst runs with their seeds and parameters) and
the plots (the distribution of each metric, each metric against each drawn
parameter), from the table of `runs.parquet`."""

from __future__ import annotations

import hashlib
import math
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from . import metrics as M  # noqa: E402
from .spec import Spec  # noqa: E402

WORST_RUNS = 10


def _num(value, digits=4) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if math.isnan(value):
            return "-"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.{digits}g}"
    return str(value)


def _metric_values(frame: pd.DataFrame, metric: M.Metric) -> pd.Series:
    values = frame[metric.name].astype(float)
    return values.abs() if metric.worst == "absmax" else values


def badness(frame: pd.DataFrame, spec: Spec) -> pd.Series:
    """How far each run is from passing: failed runs first (inf), then the
    largest ratio of a criterion metric to its limit."""
    ratios = []
    for name, limit in spec.criteria.items():
        values = frame[name].astype(float)
        ratios.append(values / limit if limit > 0 else values.where(values <= 0, math.inf))
    score = pd.concat(ratios, axis=1).max(axis=1, skipna=False) if ratios else pd.Series(0.0, index=frame.index)
    score = score.fillna(math.inf)
    return score.where(frame["failure"] == "", math.inf)


def percentile(values: np.ndarray, q: float) -> float:
    """The q-th percentile (linear interpolation) of values that may hold
    +inf (a run that never settled): inf where the interpolation reaches one."""
    a = np.sort(np.asarray(values, dtype=float))
    if np.isfinite(a).all():
        return float(np.percentile(a, q))
    pos = q / 100.0 * (len(a) - 1)
    lo, hi = int(math.floor(pos)), int(math.ceil(pos))
    if hi == lo or a[hi] == a[lo]:
        return float(a[lo])
    return float(a[lo] + (a[hi] - a[lo]) * (pos - lo)) if np.isfinite(a[hi]) else math.inf


def stats(frame: pd.DataFrame, spec: Spec) -> list[dict]:
    """Per metric: median, 95th percentile, worst and the worst run, over the
    runs that have the metric."""
    out = []
    for metric in M.metrics_for(spec.has_estimator):
        values = _metric_values(frame, metric)
        ok = values.dropna()  # inf (e.g. never settled) counts, NaN (no figure) does not
        if ok.empty:
            out.append({"metric": metric, "n": 0})
            continue
        worst_index = ok.idxmax()
        out.append({"metric": metric, "n": len(ok), "median": percentile(ok, 50), "p95": percentile(ok, 95),
                    "worst": float(ok.max()), "worst_run": int(frame.loc[worst_index, "run"])})
    return out


def summary(frame: pd.DataFrame, spec: Spec, spec_label: str, execution: dict | None = None,
            plots: list[pathlib.Path] = (), out: pathlib.Path | None = None) -> str:
    """The Markdown text of summary.md."""
    from tracked_fmus import scenarios as S

    scenario = S.SCENARIOS[spec.scenario]
    n = len(frame)
    passed = int(frame["passed"].sum())
    failed = int((frame["failure"] != "").sum())
    spun = int(frame["spin_out"].sum())
    t_end = spec.t_end if spec.t_end is not None else scenario.t_end
    lines = [f"# Campaign: {spec.scenario}, {n} runs", "",
             f"{scenario.title}. Runs of {t_end:g} s at {scenario.h * 1e3:g} ms, {spec.master} master; "
             f"run i has noise seed {spec.seed} + i (seeds {spec.seed} to {spec.seed + n - 1}). "
             f"Spec: `{spec_label}`.", ""]
    if spec.parameters:
        lines += ["| parameter | value |", "|---|---|"]
        lines += [f"| `{p.key}` | {p.dist} |" for p in spec.parameters]
        lines.append("")
    crit = ", ".join(f"`{k}` <= {_num(v)}" for k, v in spec.criteria.items())
    lines += [f"Passed: no failure, no spin-out, {crit or 'nothing else'} "
              f"({'the scenario goals' if spec.default_criteria else 'the criteria of the spec'}).", "",
              "## Result", "",
              f"**Pass rate: {passed} / {n} ({100.0 * passed / n:.1f} %)**; failed (the run ended early): {failed}; "
              f"spun out: {spun}.", "",
              "## Metrics", "",
              "Over the runs that have the metric (a run that ended early has none of them, or only its yaw "
              "rate); worst = largest (largest magnitude for the along-track error).", "",
              "| metric | what | runs | median | 95th percentile | worst | worst run | criterion |",
              "|---|---|---|---|---|---|---|---|"]
    for s in stats(frame, spec):
        m = s["metric"]
        limit = spec.criteria.get(m.name)
        c = f"<= {_num(limit)}" if limit is not None else ""
        if s["n"] == 0:
            lines.append(f"| `{m.name}` | {m.label} | 0 | - | - | - | - | {c} |")
        else:
            lines.append(f"| `{m.name}` | {m.label} | {s['n']} | {_num(s['median'])} | {_num(s['p95'])} "
                         f"| {_num(s['worst'])} "
                         f"| {s['worst_run']} | {c} |")
    lines.append("")
    order = badness(frame, spec).sort_values(ascending=False, kind="stable")
    worst = frame.loc[order.index[:WORST_RUNS]]
    shown = list(spec.criteria) + [p.key for p in spec.parameters if p.drawn]
    lines += ["## Worst runs", "",
              f"The {len(worst)} runs farthest from passing (failures first, then by the largest ratio of a "
              "criterion metric to its limit), with everything needed to rerun one alone: "
              f"`scripts/campaign.sh {spec_label} --rerun RUN` runs it in this process and prints its figures "
              "(or `scenarios.simulate` with the fixed parameters above, these values and "
              "`plant_overrides={..., \"seed\": SEED}`).", "",
              "| run | seed | passed | " + " | ".join(f"`{k}`" for k in shown) + " | failure |",
              "|---" * (len(shown) + 4) + "|"]
    for _, row in worst.iterrows():
        failure = row["failure"].replace("|", "/").replace("\n", " ")
        failure = failure if len(failure) <= 160 else failure[:157] + "..."
        lines.append(f"| {int(row['run'])} | {int(row['seed'])} | {_num(row['passed'])} | "
                     + " | ".join(_num(row[k], 6) for k in shown) + f" | {failure} |")
    if execution:
        lines += ["", "## Execution", "", _execution_text(execution)]
    if plots:
        base = out or pathlib.Path(".")
        lines += ["", "## Plots", ""]
        lines += [f"- [{p.name}]({p.relative_to(base) if p.is_relative_to(base) else p})" for p in plots]
    return "\n".join(lines) + "\n"


def _execution_text(e: dict) -> str:
    if not e.get("executed"):
        return f"Every run was in the folder already ({e.get('total', 0)} runs); nothing ran."
    text = (f"This invocation ran {e['executed']} of {e['total']} runs on {e['workers']} dask worker slots "
            f"({e['cluster']}) in {e['wall_s']:.1f} s: {e['executed'] / e['wall_s']:.2f} runs/s; "
            f"a run takes {e['in_task_s'] / e['executed']:.3f} s inside its task (mean), "
            f"and the rest of the workers' time, {1e3 * e['overhead_s']:.1f} ms per run, is dask "
            "(scheduling, transfer) and the workers' idle time at the start and the end.")
    if e.get("startup_s") is not None:
        text += f" Starting the cluster and putting the FMUs on the workers took {e['startup_s']:.1f} s."
    return text


def _codes(values: pd.Series):
    """Values to plot on an axis: numbers as they are, others as codes."""
    if values.dtype == bool:
        return values.astype(int).to_numpy(), [0, 1], ["false", "true"]
    if pd.api.types.is_numeric_dtype(values):
        return values.to_numpy(dtype=float), None, None
    labels = sorted(values.astype(str).unique())
    return values.astype(str).map({v: i for i, v in enumerate(labels)}).to_numpy(), list(range(len(labels))), labels


def _grid(n: int):
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, ax = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    # a fixed layout: tight_layout would cost as much as drawing the figure
    fig.subplots_adjust(left=0.06, right=0.95, bottom=0.55 / (3.2 * rows), top=1 - 0.9 / (3.2 * rows),
                        wspace=0.45, hspace=0.5)
    for a in ax.flat[n:]:
        a.set_visible(False)
    return fig, list(ax.flat[:n])


def _stamp(frame: pd.DataFrame, spec: Spec) -> str:
    """What the plots are drawn from: the table's values and the criteria."""
    h = hashlib.sha256(pd.util.hash_pandas_object(frame, index=False).to_numpy().tobytes())
    h.update(repr((list(frame.columns), sorted(spec.criteria.items()), spec.scenario,
                   [str(p.dist) for p in spec.parameters])).encode())
    return h.hexdigest()


def plots(frame: pd.DataFrame, spec: Spec, folder: pathlib.Path) -> list[pathlib.Path]:
    """distributions.png (histogram and empirical CDF of each metric, the
    criterion as a red line) and vs_<unit>.<name>.png for each drawn
    parameter (each metric against it; failed runs as red marks on the
    axis). Returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    metrics = [m for m in M.metrics_for(spec.has_estimator) if np.isfinite(frame[m.name].astype(float)).any()]
    expected = ([folder / "distributions.png"] if metrics else []) + (
        [folder / f"vs_{p.key}.png" for p in spec.parameters if p.drawn] if metrics else [])
    stamp, stamp_file = _stamp(frame, spec), folder / ".drawn_from"
    if stamp_file.exists() and stamp_file.read_text() == stamp and all(p.exists() for p in expected):
        return expected  # nothing changed since they were drawn
    for old in folder.glob("*.png"):
        old.unlink()
    stamp_file.unlink(missing_ok=True)
    written = []
    if metrics:
        fig, axes = _grid(len(metrics))
        for a, m in zip(axes, metrics):
            v = np.sort(frame[m.name].astype(float).to_numpy())
            v = v[np.isfinite(v)]
            a.hist(v, bins=min(30, max(5, len(v) // 4)), color="tab:blue", alpha=0.6)
            a.set(title=m.name, ylabel="runs")
            b = a.twinx()
            b.plot(v, np.arange(1, len(v) + 1) / len(v), color="black", lw=1)
            b.set(ylim=(0, 1.02), ylabel="CDF")
            if m.name in spec.criteria:
                a.axvline(spec.criteria[m.name], color="red", ls="--", lw=1)
        fig.suptitle(f"{spec.scenario}: distribution of each metric over {len(frame)} runs "
                     f"(red: criterion)")
        path = folder / "distributions.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    failed = frame["failure"] != ""
    for p in [p for p in spec.parameters if p.drawn]:
        if not metrics:
            break
        x, ticks, labels = _codes(frame[p.key])
        fig, axes = _grid(len(metrics))
        for a, m in zip(axes, metrics):
            y = frame[m.name].astype(float).to_numpy()
            ok = frame["passed"].to_numpy()
            a.scatter(x[ok], y[ok], s=8, color="tab:blue", label="passed")
            a.scatter(x[~ok & ~failed.to_numpy()], y[~ok & ~failed.to_numpy()], s=10, color="tab:orange",
                      label="not passed")
            if failed.any():
                a.plot(x[failed.to_numpy()], np.zeros(int(failed.sum())), "x", color="red",
                       transform=a.get_xaxis_transform(), label="failed")
            if m.name in spec.criteria:
                a.axhline(spec.criteria[m.name], color="red", ls="--", lw=1)
            a.set(xlabel=p.key, title=m.name)
            if ticks is not None:
                a.set_xticks(ticks, labels)
        axes[0].legend(fontsize=7)
        fig.suptitle(f"{spec.scenario}: each metric against {p.key} ({p.dist})")
        path = folder / f"vs_{p.key}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    stamp_file.write_text(stamp)
    return written
