"""The loop at communication steps other than 1 ms, the figures
docs/host-step.md quotes: exact sensors (every run deterministic, one per
cell), the paper's turn, the tramming circle and the waypoint bench path,
with perfect state feedback (B_engineered_real_plant, C_tramming_circle,
C_tramming_waypoints) and with the estimator in the loop
(D_estimated_*_exact), at each step of STEPS: the distance of C to the path
for t >= 5 s and for t >= 10 s, and whether the run failed.
tests/test_host_step.py asserts the warnings, the bounded commands and
tramming's path beyond the design step; this job measures the tracking.

    tracked-fmus study host_step [--fmus dist]
"""

from __future__ import annotations

import dataclasses
import pathlib

from tracked_fmus import scenarios as S

STEPS = [1e-3, 2e-3, 4e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1]
LOOPS = [("paper's turn, 8 m/s", "B_engineered_real_plant"), ("tramming circle, 1 m/s", "C_tramming_circle"),
         ("waypoint bench path, 1 m/s", "C_tramming_waypoints"),
         ("paper's turn, estimator in the loop", "D_estimated_paper_exact"),
         ("tramming circle, estimator in the loop", "D_estimated_tramming_exact"),
         ("waypoint bench path, estimator in the loop", "D_estimated_waypoints_exact")]
#: deterministic: the seeds argument of `tracked-fmus study` is ignored
SEEDS = 1


def distances(fmus: pathlib.Path, name: str, h: float):
    """(distance max for t >= 5 s, for t >= 10 s) in m, or None if the run failed."""
    scenario = dataclasses.replace(S.SCENARIOS[name], h=h)
    data = S.simulate(fmus, scenario)
    if data["failure"] is not None:
        return None
    out = []
    for t_from in (5.0, 10.0):
        idx = S.path_points(scenario, data["time"], t_from)
        out.append(float(S.path_errors(scenario, data, idx)[0].max()))
    return tuple(out)


def study(fmus: pathlib.Path, seeds: int = SEEDS, progress=print):
    rows = []
    for label, name in LOOPS:
        rows.append((label, [distances(fmus, name, h) for h in STEPS]))
        progress(f"  {label}: {len(STEPS)} steps done")
    return rows


def _cm(d: float) -> str:
    return f"{100 * d:.2f}" if d < 1.0 else f"{d:.2f} m"


def table(rows) -> str:
    lines = ["Perfect state feedback, or the estimator in the loop where the row says so (its h_design, 2 ms, "
             "lets it warn beyond); exact sensors, the communication step as in the column; distance of C to the "
             "path [cm] for t >= 5 s / t >= 10 s (tracked_fmus.jobs.host_step_study).", "",
             "| loop | " + " | ".join(f"{1000 * h:g} ms" for h in STEPS) + " |", "|---|" + "---|" * len(STEPS)]
    for label, cells in rows:
        lines.append(f"| {label} | " + " | ".join("failed" if c is None else f"{_cm(c[0])} / {_cm(c[1])}"
                                                  for c in cells) + " |")
    return "\n".join(lines)
