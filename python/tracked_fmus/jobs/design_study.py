"""The design choices of the controller and the estimator against their
alternatives, the figures docs/model.md §11 and §14 and docs/fmus.md quote:

- `course_speed` on (default) and off, the paper's turn with perfect state
  feedback: the steady lateral offset at the end (the signed distance of C
  to the circle at 10 s, outwards positive), the plant's slip angle then, and
  the distance to the path for t >= 5 s;
- the heading error's slip-angle weight: `weigh_slip` (w = 1/2, margins 1.5
  and 2.8) against the measured slip angle alone (w = 1, `weigh_slip` off)
  at the 0.4.0 margins (2.5 and 3.5), at margins within 10 % of those, and
  at the margins of the w = 1 cubic's best decay (control/tests/lateral_loop.rs:
  V_t = 0.87 rad/s, V_y = 0.28 s^-2 in the paper's turn, margins 4.5 and 7.4);
  perfect feedback, the distance to the path for t >= 5 s, and when the
  twist limit releases the approach (the last step `twist_limited`) with the
  distance to the path then; the 0.4.0 design and the default also with the
  estimator and noisy sensors over SEEDS noise seeds;
- `learn_mu_t` off (default) and on, perfect feedback, the paper's turn on
  plant `mu_t` of LEARN_GROUNDS (the controller at 0.8): the distance to the
  path for t >= 5 s and t >= 8 s;
- the estimator's `use_encoders` off (default) and on, the paper's turn and
  the tramming circle with noisy sensors over SEEDS noise seeds: the
  estimate's heading and yaw-rate RMS over [2 s, T] and the distance to the path,
  median / p95 / worst.

The perfect-feedback runs are deterministic (one run each). Markdown tables.

    tracked-fmus study design [--fmus dist] [--seeds 20]
"""

from __future__ import annotations

import copy
import itertools
import pathlib

import numpy as np

from tracked_fmus import scenarios as S

SEEDS = 20
FIRST_SEED = 1000
PERFECT = "B_engineered_real_plant"
W_ONE = {"weigh_slip": False}
#: (label, controller overrides) of the perfect-feedback runs
DESIGNS = [("default (w = 1/2, margins 1.5 / 2.8, course_speed on)", {}),
           ("course_speed off", {"course_speed": False}),
           ("w = 1, 0.4.0 margins 2.5 / 3.5", {**W_ONE, "heading_margin": 2.5, "lateral_margin": 3.5}),
           ("w = 1, 0.4.0 margins 2.5 / 3.5, course_speed off",
            {**W_ONE, "heading_margin": 2.5, "lateral_margin": 3.5, "course_speed": False}),
           ("w = 1, margins of the cubic's best decay 4.5 / 7.4", {**W_ONE, "heading_margin": 4.5, "lateral_margin": 7.4})]
#: w = 1 at margins within 10 % of the 0.4.0 design's
NEAR_040 = [{**W_ONE, "heading_margin": 2.5 * f, "lateral_margin": 3.5 * g}
            for f, g in itertools.product((0.9, 1.0, 1.1), repeat=2)]
#: (label, controller overrides) of the noisy estimated paper's turn
NOISY_DESIGNS = [DESIGNS[0], DESIGNS[3]]
LEARN_GROUNDS = [0.66, 0.70, 0.90, 0.96]
ENCODER_LOOPS = [("paper's turn, 8 m/s", "D_estimated_paper_noisy"),
                 ("tramming circle, 1 m/s", "D_estimated_tramming_noisy")]


def steady_offset_m(scenario, data) -> float:
    """Signed distance of C to the reference circle at the end of the run, m (outwards positive)."""
    cx, cy, radius = scenario.circle
    return float(np.hypot(data["plant.x"][-1] - cx, data["plant.y"][-1] - cy) - radius)


def perfect_run(fmus: pathlib.Path, overrides: dict) -> dict:
    scenario = copy.deepcopy(S.SCENARIOS[PERFECT])
    data = S.simulate(fmus, scenario, controller_overrides=overrides, record_more={"controller": ["twist_limited"]})
    m = S.metrics(scenario, data)
    if m.get("spin_out") or "distance_max_m" not in m:
        return {"failed": True}
    cx, cy, radius = scenario.circle
    limited = np.nonzero(data["controller.twist_limited"] > 0.5)[0]
    k = min(limited[-1] + 1, len(data["time"]) - 1) if len(limited) else 0
    return {"failed": False, "distance_max_m": m["distance_max_m"], "offset_m": steady_offset_m(scenario, data),
            "slip_angle_rad": float(np.arctan2(data["plant.v_lat"][-1], data["plant.v"][-1])),
            "released_s": float(data["time"][k]),
            "distance_at_release_m": float(abs(np.hypot(data["plant.x"][k] - cx, data["plant.y"][k] - cy) - radius))}


def learn_run(fmus: pathlib.Path, mu_t: float, learn: bool):
    """(distance for t >= 5 s, for t >= 8 s) in m, None if the run failed or spun out."""
    scenario = copy.deepcopy(S.SCENARIOS[PERFECT])
    data = S.simulate(fmus, scenario, plant_overrides={"mu_t": mu_t}, controller_overrides={"learn_mu_t": learn})
    m = S.metrics(scenario, data)
    if m.get("spin_out") or "distance_max_m" not in m:
        return None
    idx = S.path_points(scenario, data["time"], 8.0)
    return m["distance_max_m"], float(S.path_errors(scenario, data, idx)[0].max())


def noisy_cells(fmus: pathlib.Path, name: str, seeds: int, controller=None, estimator=None):
    """(estimate heading RMS deg, distance to the path m, yaw-rate RMS rad/s) of each seed, None where the run
    failed."""
    cells = []
    for k in range(seeds):
        scenario = copy.deepcopy(S.SCENARIOS[name])
        scenario.sensors["seed"] = FIRST_SEED + k
        m = S.metrics(scenario, S.simulate(fmus, scenario, controller_overrides=controller,
                                           estimator_overrides=estimator))
        cells.append(None if "est_heading_rms_deg" not in m or m["spin_out"]
                     else (m["est_heading_rms_deg"], m["distance_max_m"], m["est_yaw_rate_rms_rad_s"]))
    return cells


def study(fmus: pathlib.Path, seeds: int = SEEDS, progress=print):
    designs = [(label, perfect_run(fmus, o)) for label, o in DESIGNS]
    progress("  perfect feedback: designs done")
    near = [perfect_run(fmus, o) for o in NEAR_040]
    progress("  perfect feedback: w = 1 near the 0.4.0 margins done")
    learn = [(mu_t, learn_run(fmus, mu_t, False), learn_run(fmus, mu_t, True)) for mu_t in LEARN_GROUNDS]
    progress("  perfect feedback: learn_mu_t done")
    noisy = []
    for label, overrides in NOISY_DESIGNS:
        noisy.append((label, noisy_cells(fmus, "D_estimated_paper_noisy", seeds, controller=overrides)))
        progress(f"  {label}, estimator, noisy sensors: {seeds} seeds done")
    encoders = []
    for label, name in ENCODER_LOOPS:
        for use in (False, True):
            cells = noisy_cells(fmus, name, seeds, estimator={"use_encoders": use})
            encoders.append((label, use, S.SCENARIOS[name].t_metrics, cells))
            progress(f"  {label}, use_encoders {use}: {seeds} seeds done")
    return {"designs": designs, "near_040": near, "learn": learn, "noisy": noisy, "encoders": encoders}


def _spread(a, digits) -> str:
    a = np.asarray(a)
    return f"{np.median(a):.{digits}f} / {np.percentile(a, 95):.{digits}f} / {a.max():.{digits}f}"


def table(result) -> str:
    lines = ["Perfect state feedback, the paper's turn (B_engineered_real_plant); deterministic, one run each.", "",
             "| controller | distance to the path, t >= 5 s, max [cm] | offset at 10 s [mm] | slip angle at 10 s [rad] "
             "| twist limit released at [s] | distance then [cm] |", "|---|---|---|---|---|---|"]
    for label, r in result["designs"]:
        cells = (" | ".join(["failed"] * 5) if r["failed"] else
                 f"{100 * r['distance_max_m']:.2f} | {1000 * r['offset_m']:.1f} | {r['slip_angle_rad']:.4f} | "
                 f"{r['released_s']:.2f} | {100 * r['distance_at_release_m']:.1f}")
        lines.append(f"| {label} | {cells} |")
    near = [r for r in result["near_040"] if not r["failed"]]
    d = [100 * r["distance_max_m"] for r in near]
    lines += ["", f"w = 1 at margins within 10 % of 2.5 / 3.5 (each x 0.9, 1, 1.1; {len(result['near_040'])} runs, "
              f"{len(result['near_040']) - len(near)} failed): distance for t >= 5 s {min(d):.2f} to {max(d):.2f} cm.", ""]
    lines += ["Perfect state feedback, the paper's turn on the plant's mu_t as in the row, the controller's 0.8: "
              "distance to the path [cm] for t >= 5 s / t >= 8 s.", "",
              "| plant mu_t | learn_mu_t off | learn_mu_t on |", "|---|---|---|"]
    for mu_t, off, on in result["learn"]:
        cell = ["spun out or failed" if c is None else
                (f"{100 * c[0]:.2f} / {100 * c[1]:.2f}" if c[0] < 1.0 else f"{c[0]:.2f} m / {c[1]:.2f} m")
                for c in (off, on)]
        lines.append(f"| {mu_t:.2f} | {cell[0]} | {cell[1]} |")
    lines.append("")
    seeds = max(len(c) for *_, c in result["encoders"])
    lines += [f"The paper's turn with the estimator, noisy sensors (D_estimated_paper_noisy), noise seeds {FIRST_SEED} to "
              f"{FIRST_SEED + seeds - 1}; distance to the path for t >= 5 s, median / p95 / worst.", "",
              "| controller | distance [cm] | runs above 5 cm | failed |", "|---|---|---|---|"]
    for label, cells in result["noisy"]:
        d = [100 * c[1] for c in cells if c is not None]
        lines.append(f"| {label} | {_spread(d, 2)} | {sum(x > 5.0 for x in d)} | {cells.count(None)} |")
    lines += ["", f"The estimator's `use_encoders`, noisy sensors (acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s), "
              f"noise seeds {FIRST_SEED} to {FIRST_SEED + seeds - 1}; median / p95 / worst.", "",
              "| loop | use_encoders | heading RMS [deg] | yaw-rate RMS [rad/s] | distance to the path [cm] | from [s] "
              "| failed |", "|---|---|---|---|---|---|---|"]
    for label, use, t_from, cells in result["encoders"]:
        ok = [c for c in cells if c is not None]
        lines.append(f"| {label} | {'on' if use else 'off'} | {_spread([c[0] for c in ok], 3)} | "
                     f"{_spread([c[2] for c in ok], 4)} | "
                     f"{_spread([100 * c[1] for c in ok], 2)} | {t_from:g} | {len(cells) - len(ok)} |")
    return "\n".join(lines)
