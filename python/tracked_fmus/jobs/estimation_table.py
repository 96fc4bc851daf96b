"""Estimation errors against sensor noise levels, in the closed loop
plant -> estimator -> controller -> plant of the paper's scenario
(D_estimated_paper_noisy: engineered controller, GPS at 10 Hz, encoders
0.01 rad/s, ordered master): one campaign per (acc, GPS) noise cell
(`tracked_fmus.campaign.tables`), the noise figures set in the plant and
in the estimator alike, over SEEDS noise seeds (run i: seed 1000 + i):
median, 95th percentile and worst of each error, and the pass rate against
the scenario's goals. Prints a Markdown table (and writes it with --out).

    tracked-fmus study estimation [--fmus dist] [--seeds 50] [--workers 2]
"""

from __future__ import annotations

import pathlib


ACC_LEVELS = [0.005, 0.02, 0.05]   # m/s^2
GPS_LEVELS = [0.005, 0.02, 0.05]   # m
SCENARIO = "D_estimated_paper_noisy"
SEEDS = 50
FIRST_SEED = 1000
#: (metric, header, scale, digits)
COLUMNS = [("est_position_rms_m", "position RMS [cm]", 100.0, 2),
           ("est_heading_rms_deg", "heading RMS [deg]", 1.0, 3),
           ("est_yaw_rate_rms_rad_s", "yaw rate RMS [rad/s]", 1.0, 4),
           ("path_max_m", "distance to circle max, t >= 5 s [cm]", 100.0, 2)]


def campaign_cells(seeds: int = SEEDS, first_seed: int = FIRST_SEED, levels=None, t_end: float | None = None,
          name: str = SCENARIO):
    """One cell per (acc_noise_std, gps_noise_std) of `levels` (default: every
    pair of ACC_LEVELS x GPS_LEVELS), `seeds` runs each."""
    from tracked_fmus.campaign import tables

    levels = [(a, g) for a in ACC_LEVELS for g in GPS_LEVELS] if levels is None else list(levels)
    out = []
    for acc, gps in levels:
        noise = {"acc_noise_std": float(acc), "gps_noise_std": float(gps)}
        spec = tables.cell_spec(name, seeds, first_seed, t_end=t_end, plant=noise, estimator=noise)
        out.append(tables.Cell((acc, gps), f"acc{acc:g}_gps{gps:g}", spec))
    return out


def study(fmus: pathlib.Path, out: pathlib.Path | None = None, seeds: int = SEEDS, workers: int | None = None,
          client=None, cells=None, log=print):
    """The cells' campaigns (into `out`/acc<a>_gps<g>/, default: a temporary
    folder); their `campaign.tables.CellResult`s."""
    import tempfile

    from tracked_fmus.campaign import tables

    chosen = campaign_cells(seeds) if cells is None else cells
    if out is None:
        with tempfile.TemporaryDirectory(prefix="estimation_table_") as tmp:
            return tables.run_cells(chosen, pathlib.Path(tmp), fmus, workers=workers, client=client, log=log)
    return tables.run_cells(chosen, out, fmus, workers=workers, client=client, log=log)


def table(results) -> str:
    from tracked_fmus.campaign import tables

    first = results[0]
    runs = sorted({r.runs for r in results})
    lines = [f"One campaign per cell, {'/'.join(map(str, runs))} runs each (noise seeds {first.spec.seed} to "
             f"{first.spec.seed + first.spec.runs - 1}); median / 95th percentile / worst over the seeds; "
             "RMS over [2, 10] s. Passed: " + tables.criteria_text(first.spec.criteria)
             + " (no failure, no spin-out).", "",
             "| acc noise [m/s^2] | GPS noise [m] | " + " | ".join(f"{h} median / p95 / worst" for _, h, _, _ in COLUMNS)
             + " | passed |",
             "|---|---|" + "---|" * (len(COLUMNS) + 1)]
    for r in results:
        acc, gps = r.cell.labels
        lines.append(f"| {acc:g} | {gps:g} | " + " | ".join(tables.triple(r, m, s, d) for m, _, s, d in COLUMNS)
                     + f" | {tables.pass_rate(r)} |")
    return "\n".join(lines)
