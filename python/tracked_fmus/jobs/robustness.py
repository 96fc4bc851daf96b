"""How the engineered controller copes with a plant that differs from its
model: mu_t, c, phi and m of the plant each +-20 % (the controller, and the
estimator where one is in the loop, keep the nominal Table 1 values).

Two tables (`write` puts both into one Markdown file):

- deterministic (`study`, `table`): perfect state feedback, exact sensors,
  one run per cell, which is exact there (nothing in it is random);
- campaigns (`campaign_study`, `campaign_table`): the estimator in the loop
  and noisy sensors (D_estimated_paper_noisy, D_estimated_tramming_noisy),
  one campaign per cell (`tracked_fmus.campaign.tables`) over SEEDS noise
  seeds (run i: seed 1000 + i): median, 95th percentile and worst of the
  distance to the path, and the pass rate against the scenario's goals.

    tracked-fmus study robustness [--fmus dist] [--seeds 20] [--workers 2]
"""

from __future__ import annotations

import pathlib

from tracked_fmus import scenarios as S

NOMINAL = {"mu_t": 0.8, "c": 70000.0, "phi": 0.67, "m": 3700.0}
SCENARIOS = ["B_engineered_real_plant", "C_tramming_circle"]
#: the same loops with the estimator and noisy sensors (the campaign table)
CAMPAIGN_SCENARIOS = {"B_engineered_real_plant": "D_estimated_paper_noisy",
                      "C_tramming_circle": "D_estimated_tramming_noisy"}
TITLES = {"D_estimated_paper_noisy": "B: paper's turn, 8 m/s", "D_estimated_tramming_noisy": "C: tramming circle, 1 m/s"}
#: The scenario's own path goal where it is tighter than the campaign's
#: default (5 cm): tramming holds 2 cm.
PATH_GOALS = {"D_estimated_paper_noisy": 0.05, "D_estimated_tramming_noisy": 0.02}
SEEDS = 20
FIRST_SEED = 1000


def variants():
    yield "nominal", {}
    for name, value in NOMINAL.items():
        for factor in (0.8, 1.2):
            change = {name: value * factor}
            if name == "m":  # a heavier or lighter vehicle of the same shape
                change["I"] = box_inertia(value * factor)
            yield f"{name} {'-' if factor < 1 else '+'}20 %", change


def box_inertia(m, l=5.0, b=1.1):
    return m * (l * l + b * b) / 12.0


def study(fmus: pathlib.Path):
    rows = []
    for label, change in variants():
        row = {"plant": label}
        for name in SCENARIOS:
            scenario = S.SCENARIOS[name]
            m = S.metrics(scenario, S.simulate(fmus, scenario, plant_overrides=change))
            row[name] = m
        rows.append(row)
    return rows


def table(rows) -> str:
    head = "| plant (controller nominal) | " + " | ".join(
        f"{n}: spin-out / distance max [cm] / course error max [deg]" for n in SCENARIOS) + " |"
    lines = [head, "|---|" + "---|" * len(SCENARIOS)]
    for r in rows:
        cells = []
        for n in SCENARIOS:
            m = r[n]
            if "failed_at_s" in m:
                cells.append(f"failed at {m['failed_at_s']:.2f} s")
            else:
                cells.append(f"{'yes' if m['spin_out'] else 'no'} / {100 * m['distance_max_m']:.2f} / {m['course_error_max_deg']:.2f}")
        lines.append(f"| {r['plant']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# -- the campaigns: estimator in the loop, noisy sensors, many seeds ----------


def campaign_variants():
    """(label, plant, estimator) of the campaign table's rows: the variants
    of `variants()` (the controller and the estimator keep their nominal
    models), and after the mu_t rows the same mu_t told to the estimator too
    (the friction of its lateral aid), which tells what the mismatch does to
    the control from what it does to the estimate."""
    for label, change in variants():
        yield label, change, {}
        if label == "mu_t +20 %":
            for factor in (0.8, 1.2):
                mu = NOMINAL["mu_t"] * factor
                yield f"mu_t {'-' if factor < 1 else '+'}20 %, estimator's mu_t too", {"mu_t": mu}, {"mu_t": mu}


def _slug(label: str) -> str:
    label = label.replace(", estimator's mu_t too", "_estimator_too")
    return label.replace(" %", "").replace(" ", "").replace("+", "plus").replace("-", "minus")


def campaign_cells(seeds: int = SEEDS, first_seed: int = FIRST_SEED, labels=None, scenarios=None,
                   t_end: float | None = None):
    """One cell per row of `campaign_variants()` (`labels`: which, default
    all) and noisy scenario (`scenarios`: default both): the plant's (and
    the estimator's) parameters fixed to the row's, the controller nominal,
    `seeds` runs."""
    from tracked_fmus.campaign import tables

    chosen = {label: (plant, estimator) for label, plant, estimator in campaign_variants()}
    labels = list(chosen) if labels is None else list(labels)
    scenarios = list(CAMPAIGN_SCENARIOS.values()) if scenarios is None else list(scenarios)
    cells = []
    for label in labels:
        plant, estimator = chosen[label]
        for name in scenarios:
            spec = tables.cell_spec(name, seeds, first_seed, t_end=t_end,
                                    plant={k: float(v) for k, v in plant.items()},
                                    estimator={k: float(v) for k, v in estimator.items()},
                                    criteria=tables.goals(True, PATH_GOALS.get(name)))
            cells.append(tables.Cell((label, name), f"{name}/{_slug(label)}", spec))
    return cells


def campaign_study(fmus: pathlib.Path, out: pathlib.Path, seeds: int = SEEDS, workers: int | None = None,
                   client=None, cells=None, log=print):
    """The cells' campaigns (into `out`/<scenario>/<variant>/); their
    `campaign.tables.CellResult`s."""
    from tracked_fmus.campaign import tables

    cells = campaign_cells(seeds) if cells is None else cells
    return tables.run_cells(cells, out, fmus, workers=workers, client=client, log=log)


def campaign_table(results) -> str:
    """Rows: plant variants; per scenario: distance to the path max [cm]
    median / p95 / worst, and passed / runs."""
    from tracked_fmus.campaign import tables

    by = {r.cell.labels: r for r in results}
    labels = list(dict.fromkeys(r.cell.labels[0] for r in results))
    names = list(dict.fromkeys(r.cell.labels[1] for r in results))
    first = results[0]
    seeds = f"{first.spec.seed} to {first.spec.seed + first.spec.runs - 1}"
    runs = sorted({r.runs for r in results})
    lines = [f"Estimator in the loop, noisy sensors (acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s); "
             f"one campaign per cell, {'/'.join(map(str, runs))} runs each (noise seeds {seeds}); "
             "distance of C to the path for t >= 5 s, median / 95th percentile / worst over the seeds. "
             "Passed: " + "; ".join(f"{TITLES.get(n, n)}: {tables.criteria_text(by[(labels[0], n)].spec.criteria)}"
                                    for n in names) + " (no failure, no spin-out).", "",
             "| plant (controller and estimator nominal unless said) | "
             + " | ".join(f"{TITLES.get(n, n)}: distance max [cm] median / p95 / worst | passed" for n in names) + " |",
             "|---|" + "---|---|" * len(names)]
    for label in labels:
        cells = []
        for n in names:
            r = by.get((label, n))
            cells += ["-", "-"] if r is None else [tables.triple(r, "path_max_m", 100.0, 2), tables.pass_rate(r)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def text(deterministic_rows, results) -> str:
    """The Markdown of results/robustness.md: both tables."""
    return "\n".join([
        "# Robustness: a plant that differs from the controller's model", "",
        "## Perfect state feedback, exact sensors (deterministic: one run per cell is exact)", "",
        "Spin-out / distance of C to the path max [cm] / course error max [deg], for t >= 5 s.", "",
        table(deterministic_rows), "",
        "## Estimator in the loop, noisy sensors (campaigns)", "",
        campaign_table(results), ""])


def write(fmus: pathlib.Path, out_md: pathlib.Path | None, campaigns: pathlib.Path | None, seeds: int = SEEDS,
          workers: int | None = None, log=print):
    """Both tables into `out_md` (None: not written), the cells' campaigns
    into `campaigns` (None: a temporary folder); returns (text, campaign
    results)."""
    import tempfile

    rows = study(fmus)
    if campaigns is None:
        with tempfile.TemporaryDirectory(prefix="robustness_") as tmp:
            results = campaign_study(fmus, pathlib.Path(tmp), seeds, workers, log=log)
    else:
        results = campaign_study(fmus, campaigns, seeds, workers, log=log)
    md = text(rows, results)
    if out_md is not None:
        out_md.parent.mkdir(parents=True, exist_ok=True)
        out_md.write_text(md)
    return md, results
