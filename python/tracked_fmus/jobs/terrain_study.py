"""Ground the loop was not told about, over many seeds: the three-FMU loop
with noisy sensors, the estimator and the controller at the default ground
(mu_t 0.8), the plant's lateral friction mu_t one of CELLS. One campaign per
cell (`tracked_fmus.campaign.tables`) of the paper's turn
(E_unknown_ground_paper, distance from t = 8 s; from mu_t 0.66, PAPER_CELLS),
the tramming circle (E_unknown_ground_tramming, from t = 10 s) and the
waypoint path (E_unknown_ground_waypoints, from t = 10 s), SEEDS noise seeds
each (run i: seed 1000 + i), then one campaign of DRAWN_RUNS runs of the
paper's turn that draws the ground and the load: mu_t uniform in [0.66, 1.0],
c, phi and K each +-20 %, m +-5 % (and the same runs with the controller's
deficit observer off). Median, 95th percentile and worst of the
distance to the path and of the estimate's errors, and the pass rate against
the goals: the paper's turn 5 cm on mu_t >= 0.72 and 10 cm below, tramming
and the waypoint path 2 cm; the estimate's position RMS 2 cm and heading RMS
0.5 deg over [2 s, T] (the campaigns' estimate metrics; the goal's [5 s, T]
is the easier window).

    tracked-fmus study terrain [--fmus dist] [--seeds 50] [--workers 2]
"""

from __future__ import annotations

import pathlib


CELLS = [0.60, 0.66, 0.72, 0.80, 0.88, 0.96, 1.0]
#: The paper's turn needs mu_t >= 0.652 (v^2 / (R g)): below, its goal is another one (slowed,
#: not lost: the mismatch study), so its cells start at 0.66.
PAPER_CELLS = CELLS[1:]
SCENARIOS = {"E_unknown_ground_paper": "paper's turn, 8 m/s (from t = 8 s)",
             "E_unknown_ground_tramming": "tramming circle, 1 m/s (from t = 10 s)",
             "E_unknown_ground_waypoints": "waypoint path, 1 m/s (from t = 10 s)"}
SEEDS = 50
FIRST_SEED = 1000
DRAWN_RUNS = 200
#: The drawn ground and load (the campaign spec's distributions): Table 1's c, phi, K +-20 %, m +-5 %.
DRAWN = {"mu_t": {"uniform": [0.66, 1.0]}, "c": {"uniform": [56000.0, 84000.0]},
         "phi": {"uniform": [0.536, 0.804]}, "K": {"uniform": [0.008, 0.012]},
         "m": {"uniform": [3515.0, 3885.0]}}


def path_goal(scenario: str, mu_t: float) -> float:
    """The issue's path goal, m: the paper's turn 5 cm on mu_t >= 0.72 and
    10 cm below (the turn needs mu_t >= 0.652), tramming and the waypoint path 2 cm."""
    if scenario in ("E_unknown_ground_tramming", "E_unknown_ground_waypoints"):
        return 0.02
    return 0.05 if mu_t >= 0.72 else 0.10


def cells(seeds: int = SEEDS, first_seed: int = FIRST_SEED):
    from tracked_fmus.campaign import tables

    out = []
    for name in SCENARIOS:
        for mu_t in PAPER_CELLS if name == "E_unknown_ground_paper" else CELLS:
            spec = tables.cell_spec(name, seeds, first_seed, plant={"mu_t": float(mu_t)},
                                    criteria=tables.goals(True, path_goal(name, mu_t)))
            out.append(tables.Cell((mu_t, name), f"{name}/mu_t_{mu_t:.2f}", spec))
    return out


def drawn_cell(runs: int = DRAWN_RUNS, first_seed: int = FIRST_SEED, observe_deficit: bool = True):
    """The campaign that draws the ground and the load (criteria: the 10 cm
    goal of the least friction; each run is judged by its own mu_t's goal in
    `drawn_passes`); `observe_deficit=False`: the same runs with the
    controller's deficit observer off, what it is for."""
    from tracked_fmus.campaign import tables

    controller = None if observe_deficit else {"observe_deficit": False}
    spec = tables.cell_spec("E_unknown_ground_paper", runs, first_seed, plant=DRAWN, controller=controller,
                            criteria=tables.goals(True, 0.10))
    label = "drawn" if observe_deficit else "drawn_no_deficit_observer"
    return tables.Cell((label, "E_unknown_ground_paper"), f"E_unknown_ground_paper/{label}", spec)


def drawn_passes(result) -> tuple[int, int]:
    """(passed, runs) of the drawn campaign, each run against its own mu_t's goal."""
    frame = result.frame
    ok = 0
    for _, row in frame.iterrows():
        goal = path_goal("E_unknown_ground_paper", float(row["plant.mu_t"]))
        ok += bool(row["passed"]) and float(row["path_max_m"]) < goal
    return ok, len(frame)


def study(fmus: pathlib.Path, out: pathlib.Path, seeds: int = SEEDS, workers: int | None = None,
          drawn_runs: int = DRAWN_RUNS, log=print):
    from tracked_fmus.campaign import tables

    drawn = [drawn_cell(drawn_runs), drawn_cell(drawn_runs, observe_deficit=False)]
    return tables.run_cells(cells(seeds) + drawn, out, fmus, workers=workers, log=log)


def table(results) -> str:
    from tracked_fmus.campaign import tables

    by = {r.cell.labels: r for r in results}
    first = results[0]
    seeds = f"{first.spec.seed} to {first.spec.seed + first.spec.runs - 1}"
    lines = ["Three-FMU loop, noisy sensors (acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s), "
             "estimator and controller at the default mu_t 0.8, the plant's mu_t as in the row; one campaign "
             f"per cell, {first.spec.runs} runs (noise seeds {seeds}); median / 95th percentile / worst over the "
             "seeds. Passed: distance (paper's turn 5 cm on mu_t >= 0.72, 10 cm below; tramming and the waypoint "
             "path 2 cm), the "
             "estimate's position RMS 2 cm and heading RMS 0.5 deg over [2 s, T], no failure, no spin-out "
             "(tracked_fmus.jobs.terrain_study).", "",
             "| plant mu_t | " + " | ".join(f"{title}: distance max [cm] | est. position RMS [cm] | passed"
                                          for title in SCENARIOS.values()) + " |",
             "|---|" + "---|---|---|" * len(SCENARIOS)]
    for mu_t in CELLS:
        row = []
        for name in SCENARIOS:
            r = by.get((mu_t, name))
            if r is None:
                row += ["-", "-", "-"]
                continue
            row += [tables.triple(r, "path_max_m", 100.0, 2), tables.triple(r, "est_position_rms_m", 100.0, 2),
                    tables.pass_rate(r)]
        lines.append(f"| {mu_t:.2f} | " + " | ".join(row) + " |")
    drawn = by.get(("drawn", "E_unknown_ground_paper"))
    if drawn is not None:
        ok, n = drawn_passes(drawn)
        lines += ["", f"Drawn ground and load, the paper's turn, {n} runs (mu_t uniform in [0.66, 1.0], c, phi, K "
                  f"+-20 %, m +-5 %, the estimator and the controller at Table 1): distance from t = 8 s "
                  f"{tables.triple(drawn, 'path_max_m', 100.0, 2)} cm, estimate position RMS "
                  f"{tables.triple(drawn, 'est_position_rms_m', 100.0, 2)} cm, heading RMS "
                  f"{tables.triple(drawn, 'est_heading_rms_deg', 1.0, 3)} deg; passed {ok} / {n}, each run "
                  "against its own mu_t's goal."]
    off = by.get(("drawn_no_deficit_observer", "E_unknown_ground_paper"))
    if off is not None:
        ok, n = drawn_passes(off)
        lines += ["", f"The same {n} runs with the controller's `observe_deficit` off (eq. 42's acceleration, the "
                  f"traction and the mass the model's): distance from t = 8 s "
                  f"{tables.triple(off, 'path_max_m', 100.0, 2)} cm; passed {ok} / {n}."]
    return "\n".join(lines)


def write(fmus: pathlib.Path, out_md: pathlib.Path | None, campaigns: pathlib.Path | None, seeds: int = SEEDS,
          workers: int | None = None, log=print):
    """The table into `out_md` (None: not written), the campaigns into
    `campaigns` (None: a temporary folder); returns (text, results)."""
    import tempfile

    if campaigns is None:
        with tempfile.TemporaryDirectory(prefix="terrain_") as tmp:
            results = study(fmus, pathlib.Path(tmp), seeds, workers, log=log)
    else:
        results = study(fmus, campaigns, seeds, workers, log=log)
    md = "# Ground the loop was not told about\n\n" + table(results) + "\n"
    if out_md is not None:
        out_md.parent.mkdir(parents=True, exist_ok=True)
        out_md.write_text(md)
    return md, results
