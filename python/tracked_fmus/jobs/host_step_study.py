"""The loop at communication steps other than 1 ms, the figures
docs/host-step.md quotes: exact sensors (every run deterministic, one per
cell), the paper's turn, the tramming circle and the waypoint bench path,
with perfect state feedback (B_engineered_real_plant, C_tramming_circle,
C_tramming_waypoints) and with the estimator in the loop
(D_estimated_*_exact), at each step of STEPS: the distance of C to the path
for t >= 5 s and for t >= 10 s, and whether the run failed. Then the
estimator in the loop with noisy sensors (D_estimated_*_noisy), the paper's
turn, the tramming circle and the waypoint bench path at each step of
NOISY_STEPS, over `seeds` seeds (1 ... seeds, the ordered master; the
three-unit loop is bit-identical under the Jacobi one, which
tests/test_host_step.py checks on 8 seeds): the median, 95th percentile and
worst distance from t = 5 s (paper) or 10 s (tramming, waypoints).
tests/test_host_step.py asserts the warnings, the bounded commands, the
goals on 8 seeds under both masters; this job measures the tracking.

    tracked-fmus study host_step [--fmus dist]
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from tracked_fmus import scenarios as S

STEPS = [1e-3, 2e-3, 4e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1]
LOOPS = [("paper's turn, 8 m/s", "B_engineered_real_plant"), ("tramming circle, 1 m/s", "C_tramming_circle"),
         ("waypoint bench path, 1 m/s", "C_tramming_waypoints"),
         ("paper's turn, estimator in the loop", "D_estimated_paper_exact"),
         ("tramming circle, estimator in the loop", "D_estimated_tramming_exact"),
         ("waypoint bench path, estimator in the loop", "D_estimated_waypoints_exact")]
#: seeds of the noisy rows (the exact rows are deterministic: one run per cell)
SEEDS = 32
#: (label, scenario, distance from t, s): the estimator in the loop with noisy sensors
NOISY = [("paper's turn, noisy sensors", "D_estimated_paper_noisy", 5.0),
         ("tramming circle, noisy sensors", "D_estimated_tramming_noisy", 10.0),
         ("waypoint bench path, noisy sensors", "D_estimated_waypoints_noisy", 10.0)]
NOISY_STEPS = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2]


def distances(fmus: pathlib.Path, name: str, h: float):
    """(distance max for t >= 5 s, for t >= 10 s) in m, or None if the run failed."""
    scenario = dataclasses.replace(S.SCENARIOS[name], h=h)
    data = S.simulate(fmus, scenario)
    if data["failure"] is not None:
        return None
    return tuple(S.distance_from(scenario, data, t_from) for t_from in (5.0, 10.0))


def noisy_distance(fmus: pathlib.Path, name: str, h: float, seed: int, t_from: float):
    """Distance max of C to the path for t >= t_from, m (inf if the run failed)."""
    base = S.SCENARIOS[name]
    scenario = dataclasses.replace(base, h=h, sensors={**base.sensors, "seed": seed})
    data = S.simulate(fmus, scenario)
    return math.inf if data["failure"] is not None else S.distance_from(scenario, data, t_from)


def study(fmus: pathlib.Path, seeds: int = SEEDS, progress=print):
    """(exact rows: [(label, [cells by step])], noisy rows: [(label, [distances over the seeds, by step])])."""
    rows = []
    for label, name in LOOPS:
        rows.append((label, [distances(fmus, name, h) for h in STEPS]))
        progress(f"  {label}: {len(STEPS)} steps done")
    noisy = []
    for label, name, t_from in NOISY:
        noisy.append((label, [[noisy_distance(fmus, name, h, seed, t_from) for seed in range(1, seeds + 1)]
                              for h in NOISY_STEPS]))
        progress(f"  {label}: {len(NOISY_STEPS)} steps x {seeds} seeds done")
    return rows, noisy


def _cm(d: float) -> str:
    return f"{100 * d:.2f}" if d < 1.0 else f"{d:.2f} m"


def _spread(values) -> str:
    """median / 95th percentile / worst, in cm (or m), of distances over the seeds."""
    v = np.asarray(values)
    failed = int(np.sum(~np.isfinite(v)))
    cell = " / ".join(_cm(float(x)) for x in (np.median(v), np.percentile(v, 95), v.max()))
    return cell + (f" ({failed} failed)" if failed else "")


def table(result) -> str:
    rows, noisy = result
    lines = ["Perfect state feedback, or the estimator in the loop where the row says so (beyond its h_design, "
             "2 ms, its estimate stands for the step's start, state_age, which the controller carries over); "
             "exact sensors, the communication step as in the column; distance of C to the "
             "path [cm] for t >= 5 s / t >= 10 s (tracked_fmus.jobs.host_step_study).", "",
             "| loop | " + " | ".join(f"{1000 * h:g} ms" for h in STEPS) + " |", "|---|" + "---|" * len(STEPS)]
    for label, cells in rows:
        lines.append(f"| {label} | " + " | ".join("failed" if c is None else f"{_cm(c[0])} / {_cm(c[1])}"
                                                  for c in cells) + " |")
    n = len(noisy[0][1][0]) if noisy else 0
    lines += ["", f"The estimator in the loop, noisy sensors (accelerometers 0.02 m/s^2 per 1 ms sample, a step's "
              f"mean averaging its samples; GPS 0.02 m at 10 Hz; encoders 0.01 rad/s), {n} seeds: distance of C to "
              "the path [cm] from t = 5 s (paper's turn) or 10 s (tramming, waypoints), median / 95th percentile / "
              "worst.", "",
              "| loop | " + " | ".join(f"{1000 * h:g} ms" for h in NOISY_STEPS) + " |",
              "|---|" + "---|" * len(NOISY_STEPS)]
    for label, cells in noisy:
        lines.append(f"| {label} | " + " | ".join(_spread(c) for c in cells) + " |")
    return "\n".join(lines)
