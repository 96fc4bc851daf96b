"""What the estimator must be told alike with the plant, and what `health`
reads when it is not: the README's three-FMU loop (the scenario
D_estimated_paper_noisy, noisy sensors) over SEEDS noise seeds with one
parameter of the estimator left at its default or set off the plant's. For
each case the largest `health` of each run and the estimate's position error
(RMS over [2 s, T], and at the end), median / p95 / worst, and the range of
`health` over the seeds; for a plant whose sensor mounting differs from
the estimator's, also when `health` first exceeds 1. Then the ground the
estimator learns: the plant's `mu_t` one of LEARN_GROUNDS (the estimator's
prior 0.8), the relative error of `mu_t_est` at LEARN_TIMES, the
distance to the path from 8 s and the reference speed the controller
follows at the end (slowed on ground that cannot carry the turn). Last, a
step of the plant's `mu_t` from 0.80 to 0.74 at 8 s (E_ground_change_paper)
with the estimator's change detector (default) and without it
(`mu_t_change_std` = `mu_t_rate_std`, the random walk alone): `mu_t_est` at
8.3 s and the distance to the path from 8 s. The README's
wiring section, docs/fmus.md and the estimator's documentation quote it.

    tracked-fmus study mismatch [--fmus dist] [--seeds 20]
"""

from __future__ import annotations

import copy
import pathlib

import numpy as np

from tracked_fmus import scenarios as S

SEEDS = 20
FIRST_SEED = 1000
LOOP = "D_estimated_paper_noisy"
#: (label, estimator overrides, gps_fix_count wired, plant overrides)
CASES = [("told alike (the README's loop)", {}, True, {}),
         ("noise figures not told (acc_noise_std, gps_noise_std, enc_noise_std at their default 0)",
          {"acc_noise_std": 0.0, "gps_noise_std": 0.0, "enc_noise_std": 0.0}, True, {}),
         ("gps_period not told (0), gps_fix_count connected", {"gps_period": 0.0}, True, {}),
         ("gps_period not told (0), gps_fix_count not connected", {"gps_period": 0.0}, False, {}),
         ("theta0 0.3 rad off the plant's (theta0_std at its default 0.01)", {"theta0": 0.3}, True, {}),
         ("the plant's accelerometer 1 mounted 10 cm off (acc1_px 0.1)", {}, True, {"acc1_px": 0.1}),
         ("the plant's GPS antenna 1 m ahead of C (gps_px 1)", {}, True, {"gps_px": 1.0})]
LEARN_GROUNDS = [0.55, 0.60, 0.64, 0.66, 0.80, 1.0]
LEARN_TIMES = [0.5, 1.0, 6.0]
CHANGE = "E_ground_change_paper"
#: (label, estimator overrides) of the ground-change runs
DETECTORS = [("change detector (default)", {}), ("random walk alone (mu_t_change_std 0.001)", {"mu_t_change_std": 0.001})]


def run(fmus: pathlib.Path, seed: int, overrides: dict, wired: bool, plant: dict):
    """(health max, position error RMS over [2 s, T] m, position error at the end m, first time health > 1 s or
    inf, nis_aid max over t >= 1 s), or None if the run failed."""
    scenario = copy.deepcopy(S.SCENARIOS[LOOP])
    scenario.sensors["seed"] = seed
    data = S.simulate(fmus, scenario, estimator_overrides=overrides, gps_fix_count=wired, plant_overrides=plant)
    if data["failure"] is not None:
        return None
    m = S.estimation_metrics(data)
    end = float(np.hypot(data["estimator.x"][-1] - data["plant.x"][-1], data["estimator.y"][-1] - data["plant.y"][-1]))
    above = np.nonzero(data["estimator.health"] > 1.0)[0]
    first = float(data["time"][above[0]]) if len(above) else float("inf")
    nis_aid = float(data["estimator.nis_aid"][data["time"] >= 1.0 - 1e-9].max())
    return m["est_health_max"], m["est_position_rms_m"], end, first, nis_aid


def ground_change(fmus: pathlib.Path, seed: int, overrides: dict):
    """(mu_t_est at 8.3 s, distance to the path from 8 s m), or None if the run failed."""
    scenario = copy.deepcopy(S.SCENARIOS[CHANGE])
    scenario.sensors["seed"] = seed
    data = S.simulate(fmus, scenario, estimator_overrides=overrides)
    if data["failure"] is not None:
        return None
    k = int(np.searchsorted(data["time"], 8.3 - 1e-9))
    idx = S.path_points(scenario, data["time"], 8.0)
    return float(data["estimator.mu_t_est"][k]), float(S.path_errors(scenario, data, idx)[0].max())


def learnt(fmus: pathlib.Path, seed: int, mu_t: float):
    """[|mu_t_est / mu_t - 1| at each of LEARN_TIMES] + [distance to the path from 8 s m, reference speed at the
    end m/s], or None if the run failed."""
    scenario = copy.deepcopy(S.SCENARIOS[LOOP])
    scenario.sensors["seed"] = seed
    data = S.simulate(fmus, scenario, plant_overrides={"mu_t": mu_t})
    if data["failure"] is not None:
        return None
    k = [int(np.searchsorted(data["time"], t - 1e-9)) for t in LEARN_TIMES]
    idx = S.path_points(scenario, data["time"], 8.0)
    return ([abs(float(data["estimator.mu_t_est"][i]) / mu_t - 1.0) for i in k]
            + [float(S.path_errors(scenario, data, idx)[0].max()), float(data["controller.v_ref_t"][-1])])


def study(fmus: pathlib.Path, seeds: int = SEEDS, progress=print):
    rows = []
    for label, overrides, wired, plant in CASES:
        rows.append((label, [run(fmus, FIRST_SEED + k, overrides, wired, plant) for k in range(seeds)]))
        progress(f"  {label}: {seeds} seeds done")
    learning = []
    for mu_t in LEARN_GROUNDS:
        learning.append((mu_t, [learnt(fmus, FIRST_SEED + k, mu_t) for k in range(seeds)]))
        progress(f"  learning mu_t {mu_t}: {seeds} seeds done")
    change = []
    for label, overrides in DETECTORS:
        change.append((label, [ground_change(fmus, FIRST_SEED + k, overrides) for k in range(seeds)]))
        progress(f"  ground change, {label}: {seeds} seeds done")
    return {"cases": rows, "learning": learning, "change": change}


def _spread(a, digits) -> str:
    a = np.asarray(a)
    return f"{np.median(a):.{digits}f} / {np.percentile(a, 95):.{digits}f} / {a.max():.{digits}f}"


def table(result) -> str:
    rows = result["cases"]
    seeds = max(len(cells) for _, cells in rows)
    lines = [f"The README's three-FMU loop ({LOOP}: acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s), noise "
             f"seeds {FIRST_SEED} to {FIRST_SEED + seeds - 1}, one parameter of the estimator not told the plant's; "
             "median / p95 / worst over the seeds (tracked_fmus.jobs.mismatch_study).", "",
             "| estimator | health max | health max, lowest - highest | first above 1 [s] | position error RMS [cm] | "
             "position error at the end [cm] | nis_aid max, t >= 1 s | failed |", "|---|---|---|---|---|---|---|---|"]
    for label, cells in rows:
        ok = [c for c in cells if c is not None]
        if not ok:
            lines.append(f"| {label} | - | - | - | - | - | - | {len(cells)} |")
            continue
        health = [c[0] for c in ok]
        first = [c[3] for c in ok if np.isfinite(c[3])]
        when = "never" if not first else f"{min(first):.2f} - {max(first):.2f}" + (
            "" if len(first) == len(ok) else f" ({len(first)} runs)")
        lines.append(f"| {label} | {_spread(health, 2)} | {min(health):.2f} - {max(health):.2f} | {when} | "
                     f"{_spread([100 * c[1] for c in ok], 2)} | {_spread([100 * c[2] for c in ok], 2)} | "
                     f"{_spread([c[4] for c in ok], 3)} | {len(cells) - len(ok)} |")
    lines += ["", "The ground learnt, the same loop and seeds: the plant's mu_t as in the row, the estimator's prior and "
              "the controller's mu_t 0.8; |mu_t_est / mu_t - 1| [%], the distance to the path from 8 s [cm] and the "
              "reference speed followed at the end [m/s], median / p95 / worst.", "",
              "| plant mu_t | " + " | ".join(f"mu_t_est error at {t:g} s" for t in LEARN_TIMES)
              + " | distance from 8 s | reference speed at the end, lowest - highest | failed |",
              "|---|" + "---|" * (len(LEARN_TIMES) + 3)]
    n = len(LEARN_TIMES)
    for mu_t, cells in result["learning"]:
        ok = [c for c in cells if c is not None]
        speeds = [c[n + 1] for c in ok]
        lines.append(f"| {mu_t:.2f} | " + " | ".join(_spread([100 * c[j] for c in ok], 2) for j in range(n))
                     + f" | {_spread([100 * c[n] for c in ok], 2)} | {min(speeds):.2f} - {max(speeds):.2f} | "
                     f"{len(cells) - len(ok)} |")
    lines += ["", f"The plant's mu_t steps from 0.80 to 0.74 at 8 s ({CHANGE}), the same seeds; median / p95 / worst.", "",
              "| estimator | mu_t_est at 8.3 s | distance to the path from 8 s [cm] | failed |", "|---|---|---|---|"]
    for label, cells in result["change"]:
        ok = [c for c in cells if c is not None]
        lines.append(f"| {label} | {_spread([c[0] for c in ok], 3)} | {_spread([100 * c[1] for c in ok], 2)} | "
                     f"{len(cells) - len(ok)} |")
    return "\n".join(lines)
