"""The estimator in the three-FMU loop over many noise seeds: for each loop
(the paper's turn at 8 m/s, the tramming circle at 1 m/s, the waypoint bench
path at 1 m/s) and each master, the distribution over seeds of the
estimation errors (RMS over [2, T] s) and of the distance to the path
(t >= 5 s): median, 95th percentile and worst. Prints a Markdown table and
writes it with --out; the README's table comes from it.

    python tests/estimation_study.py --fmus dist [--out results/estimation_study.md] [--seeds 50]
"""

from __future__ import annotations

import argparse
import copy
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import scenarios as S  # noqa: E402

LOOPS = [("paper turn, 8 m/s", "D_estimated_paper_noisy"), ("tramming circle, 1 m/s", "D_estimated_tramming_noisy"),
         ("waypoint bench path, 1 m/s", "D_estimated_waypoints_noisy")]
METRICS = [("est_position_rms_m", "position RMS [cm]", 100.0, 2), ("est_heading_rms_deg", "heading RMS [deg]", 1.0, 3),
           ("est_yaw_rate_rms_rad_s", "yaw-rate RMS [rad/s]", 1.0, 4), ("distance_max_m", "distance to the path [cm]", 100.0, 2),
           ("est_health_max", "health max", 1.0, 3)]
FIRST_SEED = 1000


def study(fmus: pathlib.Path, seeds: int = 50, masters=("ordered", "jacobi"), progress=print):
    rows = []
    for label, name in LOOPS:
        for master in masters:
            ms = []
            for k in range(seeds):
                scenario = copy.deepcopy(S.SCENARIOS[name])
                scenario.sensors["seed"] = FIRST_SEED + k
                ms.append(S.metrics(scenario, S.simulate(fmus, scenario, master=master)))
            rows.append((label, master, ms))
            progress(f"  {label}, {master}: {seeds} seeds done")
    return rows


def table(rows) -> str:
    seeds = len(rows[0][2])
    head = "| loop | master | " + " | ".join(f"{t} median / p95 / worst" for _, t, _, _ in METRICS) + " | mean NEES (band) | failed |"
    lines = [f"Noise: acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s; seeds {FIRST_SEED} to {FIRST_SEED + seeds - 1}.", "",
             head, "|" + "---|" * (len(METRICS) + 4)]
    for label, master, ms in rows:
        ok = [m for m in ms if "est_position_rms_m" in m]
        cells = []
        for key, _, scale, digits in METRICS:
            a = np.array([m[key] for m in ok]) * scale
            cells.append(f"{np.median(a):.{digits}f} / {np.percentile(a, 95):.{digits}f} / {a.max():.{digits}f}")
        lo, hi = S.chi2_band(3, len(ok))
        nees = np.mean([m["est_nees_pose"] for m in ok])
        lines.append(f"| {label} | {master} | " + " | ".join(cells) + f" | {nees:.2f} ({lo:.2f}-{hi:.2f}) | {len(ms) - len(ok)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--fmus", default="dist", type=pathlib.Path)
    p.add_argument("--out", type=pathlib.Path)
    p.add_argument("--seeds", type=int, default=50)
    args = p.parse_args()
    text = table(study(args.fmus, args.seeds))
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
