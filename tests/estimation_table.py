"""Estimation errors against sensor noise levels, in the closed loop
plant -> estimator -> controller -> plant of the paper's scenario
(engineered controller, GPS at 10 Hz, encoders 0.01 rad/s, ordered master),
each cell over SEEDS noise seeds: median and 95th percentile. Prints a
Markdown table (and writes it with --out).

    python tests/estimation_table.py --fmus dist [--out results/estimation.md]
"""

from __future__ import annotations

import copy
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import scenarios as S  # noqa: E402

ACC_LEVELS = [0.005, 0.02, 0.05]   # m/s^2
GPS_LEVELS = [0.005, 0.02, 0.05]   # m


SEEDS = range(1000, 1010)


def study(fmus: pathlib.Path, name="D_estimated_paper_noisy"):
    rows = []
    for acc in ACC_LEVELS:
        for gps in GPS_LEVELS:
            ms = []
            for seed in SEEDS:
                scenario = copy.deepcopy(S.SCENARIOS[name])
                scenario.sensors.update(acc_noise_std=acc, gps_noise_std=gps, seed=seed)
                ms.append(S.metrics(scenario, S.simulate(fmus, scenario)))
            rows.append((acc, gps, ms))
    return rows


def table(rows) -> str:
    lines = [f"Median / 95th percentile over seeds {SEEDS.start} to {SEEDS.stop - 1}; RMS over [2, 10] s.", "",
             "| acc noise [m/s^2] | GPS noise [m] | position RMS [cm] | heading RMS [deg] | yaw rate RMS [rad/s] | distance to circle max, t >= 5 s [cm] |",
             "|---|---|---|---|---|---|"]
    for acc, gps, ms in rows:
        def cell(key, scale, digits):
            a = np.array([m[key] for m in ms]) * scale
            return f"{np.median(a):.{digits}f} / {np.percentile(a, 95):.{digits}f}"
        lines.append(f"| {acc} | {gps} | {cell('est_position_rms_m', 100, 2)} | {cell('est_heading_rms_deg', 1, 3)} | "
                     f"{cell('est_yaw_rate_rms_rad_s', 1, 4)} | {cell('distance_max_m', 100, 2)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    S.study_main(__doc__, study, table)
