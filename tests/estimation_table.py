"""Estimation errors against sensor noise levels, in the closed loop
plant -> estimator -> controller -> plant of the paper's scenario
(engineered controller, GPS at 10 Hz, encoders 0.01 rad/s). Prints a
Markdown table (and writes it with --out).

    python tests/estimation_table.py --fmus dist [--out results/estimation.md]
"""

from __future__ import annotations

import copy
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import scenarios as S  # noqa: E402

ACC_LEVELS = [0.005, 0.02, 0.05]   # m/s^2
GPS_LEVELS = [0.005, 0.02, 0.05]   # m


def study(fmus: pathlib.Path, name="D_estimated_paper_noisy"):
    rows = []
    for acc in ACC_LEVELS:
        for gps in GPS_LEVELS:
            scenario = copy.deepcopy(S.SCENARIOS[name])
            scenario.sensors.update(acc_noise_std=acc, gps_noise_std=gps)
            m = S.metrics(scenario, S.simulate(fmus, scenario))
            rows.append((acc, gps, m))
    return rows


def table(rows) -> str:
    lines = ["| acc noise [m/s^2] | GPS noise [m] | position RMS [cm] | heading RMS [deg] | yaw rate RMS [rad/s] | distance to circle max, t >= 5 s [cm] |",
             "|---|---|---|---|---|---|"]
    for acc, gps, m in rows:
        lines.append(f"| {acc} | {gps} | {100 * m['est_position_rms_2_10_m']:.2f} | {m['est_heading_rms_2_10_deg']:.3f} | "
                     f"{m['est_yaw_rate_rms_2_10_rad_s']:.4f} | {100 * m['distance_max_m']:.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    S.study_main(__doc__, study, table)
