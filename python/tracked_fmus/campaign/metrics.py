"""The figures a campaign keeps of each run, and what "passed" means by default.

A campaign's metric columns are fixed by the scenario (with or without an
estimator in the loop), not by what the runs happened to return, so that
`runs.parquet` has the same columns whether every run succeeded or none did.
Each comes from `scenarios.metrics` under the name given here
(`distance_max_m` is the campaign's `path_max_m`); a run that failed has NaN
for the figures it has none of.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    #: column name in runs.parquet and key in [criteria]
    name: str
    #: key in the dict `scenarios.metrics` returns
    source: str
    #: what it is, for the summary
    label: str
    #: only where an estimator is in the loop
    estimator: bool = False
    #: "max": the largest value is the worst; "absmax": the largest magnitude
    worst: str = "max"


METRICS = [
    Metric("path_max_m", "distance_max_m", "distance of C to the path, max over t >= t_metrics [m]"),
    Metric("path_rms_m", "distance_rms_m", "distance of C to the path, RMS over t >= t_metrics [m]"),
    Metric("course_error_max_deg", "course_error_max_deg", "course error (beta against the path tangent), max [deg]"),
    Metric("course_error_rms_deg", "course_error_rms_deg", "course error, RMS [deg]"),
    Metric("e3_max_deg", "e3_max_deg", "heading error e3 against the time-indexed reference, max [deg]"),
    Metric("speed_within_1pct_from_s", "speed_within_1pct_from_s", "speed within 1 % of v_ref from [s]"),
    Metric("along_track_lag_final_m", "along_track_lag_final_m", "along-track error e1 at the end [m]", worst="absmax"),
    Metric("max_abs_yaw_rate_rad_s", "max_abs_yaw_rate_rad_s", "largest yaw rate over the run [rad/s]"),
    Metric("est_position_rms_m", "est_position_rms_m", "estimated position error, RMS over t >= 2 s [m]",
           estimator=True),
    Metric("est_heading_rms_deg", "est_heading_rms_deg", "estimated heading error, RMS [deg]", estimator=True),
    Metric("est_yaw_rate_rms_rad_s", "est_yaw_rate_rms_rad_s", "estimated yaw-rate error, RMS [rad/s]", estimator=True),
    Metric("est_position_max_m", "est_position_max_m", "estimated position error, max over the run [m]",
           estimator=True),
    Metric("est_heading_max_rad", "est_heading_max_rad", "estimated heading error, max over the run [rad]",
           estimator=True),
    Metric("est_nees_pose", "est_nees_pose", "mean NEES of the pose (3 for a consistent filter)", estimator=True),
]

#: Besides the float metrics: `spin_out` (bool: the run went to its end and
#: spun out) and `failed_at_s` (when the run ended early; NaN unless it failed,
#: and NaN too for a failure the driver cannot date).
FLAGS = ["spin_out", "failed_at_s"]

#: The goals of the issues: every scenario is about tracking a path
#: (< 5 cm), and the estimator's goals where one is in the loop.
PATH_GOAL = {"path_max_m": 0.05}
ESTIMATOR_GOALS = {"est_position_rms_m": 0.02, "est_heading_rms_deg": 0.5, "est_yaw_rate_rms_rad_s": 0.02}


def metrics_for(has_estimator: bool) -> list[Metric]:
    """The metrics of a scenario, in column order."""
    return [m for m in METRICS if has_estimator or not m.estimator]


def default_criteria(has_estimator: bool) -> dict[str, float]:
    """The scenario's goals as `{metric: max allowed}`."""
    return {**PATH_GOAL, **(ESTIMATOR_GOALS if has_estimator else {})}


def extract(figures: dict, has_estimator: bool) -> dict:
    """The campaign's metric values from `scenarios.metrics(...)`: every
    metric of the scenario (NaN where the run has none), `spin_out` and
    `failed_at_s`."""
    out = {}
    for m in metrics_for(has_estimator):
        value = figures.get(m.source)
        out[m.name] = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    out["spin_out"] = bool(figures.get("spin_out", False))
    out["failed_at_s"] = float(figures["failed_at_s"]) if "failed_at_s" in figures else math.nan
    return out


def passed(row: dict, criteria: dict[str, float]) -> bool:
    """A run passes if it did not fail, did not spin out, and every criterion
    metric is finite and at most its limit."""
    if row.get("failure") or row.get("spin_out"):
        return False
    for name, limit in criteria.items():
        value = row.get(name, math.nan)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value <= limit):
            return False
    return True
