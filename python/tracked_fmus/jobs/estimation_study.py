"""The estimator in the three-FMU loop over many noise seeds: for each loop
(the paper's turn at 8 m/s, the tramming circle at 1 m/s, the waypoint bench
path at 1 m/s) and each master, the distribution over seeds of the
estimation errors (RMS over [2, T] s) and of the distance to the path
(t >= 5 s): median, 95th percentile and worst. Then the same seeds with the
estimator's initial heading 20 deg off (theta0_std 0.6 rad): the heading
error after 6 s and the distance to the path from 6 s (paper) or 10 s
(tramming). The paper's turn and tramming also run on wandering ground: the
plant's mu_t a random walk at the estimator's own `mu_t_rate_std`
(`scenarios.wandering_ground`, the walk drawn from the run's seed), the
ground the filter's model of mu_t assumes. The consistency of the estimate
over the seeds, Bar-Shalom's
NEES test (`tracked_fmus.consistency`): for the pose [x, y, theta] and for
the terrain state mu_t, the time average over [2, T] s of the NEES averaged
over the seeds, its 99 % interval (the wider of the NEES_BATCHES batch means'
and the seeds' own), the
fraction of times inside the per-time 95 % band chi2(n N)/N, and the
verdict. Markdown tables; docs/results.md's tables come from them.

    tracked-fmus study estimation_study [--fmus dist] [--seeds 50]
"""

from __future__ import annotations

import copy
import pathlib

import numpy as np
from fmpy import read_model_description

from tracked_fmus import consistency as C
from tracked_fmus import scenarios as S

#: (label, scenario, whether its ground wanders)
LOOPS = [("paper turn, 8 m/s", "D_estimated_paper_noisy", False),
         ("tramming circle, 1 m/s", "D_estimated_tramming_noisy", False),
         ("waypoint bench path, 1 m/s", "D_estimated_waypoints_noisy", False),
         ("paper turn, ground wandering", "D_estimated_paper_noisy", True),
         ("tramming circle, ground wandering", "D_estimated_tramming_noisy", True)]
METRICS = [("est_position_rms_m", "position RMS [cm]", 100.0, 2), ("est_heading_rms_deg", "heading RMS [deg]", 1.0, 3),
           ("est_yaw_rate_rms_rad_s", "yaw-rate RMS [rad/s]", 1.0, 4), ("distance_max_m", "distance to the path [cm]", 100.0, 2),
           ("est_health_max", "health max", 1.0, 3)]
FIRST_SEED = 1000
#: Batches of the NEES test's time average: 1 s on the paper's turn, 2.25 s tramming, 11 s on the
#: waypoint path (the pose NEES's autocorrelation falls to 0.25 within 1 s, 2 s and 5 s there).
NEES_BATCHES = 8


#: The loops whose estimator starts 20 deg off the plant's heading, and the time from which its
#: heading error must stay below 1 deg.
ALIGNMENT_LOOPS = [("paper turn, 8 m/s", "D_estimated_paper_heading_unknown"),
                   ("tramming circle, 1 m/s", "D_estimated_tramming_heading_unknown")]
ALIGNED_FROM_S = 6.0


def heading_error_after_deg(data, t_from: float) -> float:
    """Largest |estimated - true heading| for t >= t_from, deg."""
    late = data["time"] >= t_from - 1e-9
    return float(np.degrees(np.abs(S.wrap(data["estimator.theta"] - data["plant.theta"]))[late].max()))


def mu_t_rate_std(fmus: pathlib.Path) -> float:
    """The estimator's default `mu_t_rate_std`, 1/sqrt(s): the random walk of mu_t its filter
    assumes (the start value in its model description)."""
    md = read_model_description(str(pathlib.Path(fmus) / "TrackedVehicleEstimator.fmu"))
    return float(next(v.start for v in md.modelVariables if v.name == "mu_t_rate_std"))


def runs(fmus: pathlib.Path, name: str, seeds: int, master: str, wandering: bool = False):
    """(scenario, data) of each seed of the loop `name` (on wandering ground: the walk drawn from
    the seed)."""
    rate = mu_t_rate_std(fmus) if wandering else 0.0
    for k in range(seeds):
        scenario = copy.deepcopy(S.SCENARIOS[name])
        scenario.sensors["seed"] = FIRST_SEED + k
        if wandering:
            scenario = S.wandering_ground(scenario, rate, FIRST_SEED + k)
        yield scenario, S.simulate(fmus, scenario, master=master)


def study(fmus: pathlib.Path, seeds: int = 50, masters=("ordered", "jacobi"), progress=print):
    rows, alignment = [], []
    for label, name, wandering in LOOPS:
        for master in masters:
            ms, series = [], []
            for sc, d in runs(fmus, name, seeds, master, wandering):
                ms.append(S.metrics(sc, d))
                if "est_position_rms_m" in ms[-1]:
                    series.append(S.nees_series(sc, d))
            rows.append((label, master, ms, nees_reports(series)))
            progress(f"  {label}, {master}: {seeds} seeds done")
    for label, name in ALIGNMENT_LOOPS:
        for master in masters:
            cells = []
            for sc, d in runs(fmus, name, seeds, master):
                m = S.metrics(sc, d)
                failed = "distance_max_m" not in m or m["spin_out"]
                cells.append(None if failed else (heading_error_after_deg(d, ALIGNED_FROM_S), m["distance_max_m"]))
            alignment.append((label, master, S.SCENARIOS[name].t_metrics, cells))
            progress(f"  {label}, heading unknown, {master}: {seeds} seeds done")
    return {"loops": rows, "alignment": alignment}


def nees_reports(series) -> dict:
    """The NEES test's reports over the runs' `S.nees_series`: {"pose": ..., "mu_t": ...} (mu_t None
    when the estimator does not learn it, or with fewer than two runs)."""
    if len(series) < 2:
        return {"pose": None, "mu_t": None}
    pose = C.evaluate(np.array([s["pose"] for s in series]), 3, NEES_BATCHES)
    mu = None if any(s["mu_t"] is None for s in series) else C.evaluate(np.array([s["mu_t"] for s in series]), 1,
                                                                        NEES_BATCHES)
    return {"pose": pose, "mu_t": mu}


def nees_cell(r) -> str:
    if r is None:
        return "-"
    lo, hi = r.interval
    return f"{r.time_mean:.2f} [{lo:.2f}, {hi:.2f}] / {100 * r.fraction_inside:.0f} % ({r.verdict})"


def table(result) -> str:
    return loop_table(result["loops"]) + "\n\n" + alignment_table(result["alignment"])


def alignment_table(rows) -> str:
    lines = ["Initial heading unknown: the estimator's `theta0` 20 deg off the plant's, `theta0_std = 0.6 rad`; "
             "the same noise and seeds.", "",
             f"| loop | master | heading error max, t >= {ALIGNED_FROM_S:g} s [deg] median / p95 / worst | "
             "distance to the path [cm] median / p95 / worst | from [s] | failed |", "|---|---|---|---|---|---|"]
    for label, master, t_from, cells in rows:
        ok = [c for c in cells if c is not None]
        parts = []
        for j, scale, digits in ((0, 1.0, 3), (1, 100.0, 2)):
            a = np.array([c[j] for c in ok]) * scale
            parts.append(f"{np.median(a):.{digits}f} / {np.percentile(a, 95):.{digits}f} / {a.max():.{digits}f}")
        lines.append(f"| {label} | {master} | " + " | ".join(parts) + f" | {t_from:g} | {len(cells) - len(ok)} |")
    return "\n".join(lines)


def loop_table(rows) -> str:
    seeds = len(rows[0][2])
    head = ("| loop | master | " + " | ".join(f"{t} median / p95 / worst" for _, t, _, _ in METRICS)
            + " | NEES pose: time average [99 % CI] / inside band (verdict) | NEES mu_t: the same | failed |")
    lines = [f"Noise: acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s; seeds {FIRST_SEED} to {FIRST_SEED + seeds - 1}. "
             f"NEES: Bar-Shalom's test over the seeds, t in [2, T] s every 10 ms, 99 % interval the wider of {NEES_BATCHES} batch means' and the seeds'; consistent: "
             "3 (pose) or 1 (mu_t) inside the interval and at least 85 % of the times inside the 95 % band.", "",
             head, "|" + "---|" * (len(METRICS) + 5)]
    for label, master, ms, nees in rows:
        ok = [m for m in ms if "est_position_rms_m" in m]
        cells = []
        for key, _, scale, digits in METRICS:
            a = np.array([m[key] for m in ok]) * scale
            cells.append(f"{np.median(a):.{digits}f} / {np.percentile(a, 95):.{digits}f} / {a.max():.{digits}f}")
        lines.append(f"| {label} | {master} | " + " | ".join(cells)
                     + f" | {nees_cell(nees['pose'])} | {nees_cell(nees['mu_t'])} | {len(ms) - len(ok)} |")
    return "\n".join(lines)
