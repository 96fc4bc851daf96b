"""The robustness and estimation tables of docs/results.md as campaigns (one campaign
per cell, `campaign.tables`): a tiny case of each (2 cells x 2 seeds, 6 s
runs) on a local dask cluster; the table's rows and columns, median <= 95th
percentile <= worst in every cell, and a cell that gives the same figures
when run again (alone, on another number of workers)."""

import math

import pandas as pd
import pytest

from tracked_fmus.jobs import estimation_table as E
from tracked_fmus.jobs import robustness as R
from tracked_fmus.campaign import metrics as M
from tracked_fmus.campaign import runner, tables
from tracked_fmus.campaign.spec import parse

QUIET = dict(log=lambda *a: None)
LEVELS = [(0.005, 0.005), (0.05, 0.05)]


@pytest.fixture(scope="module")
def client():
    with runner.connect(2, dashboard=None) as (c, _):
        yield c


@pytest.fixture(scope="module")
def estimation(fmus, client, tmp_path_factory):
    cells = E.campaign_cells(seeds=2, levels=LEVELS, t_end=6.0)
    return E.study(fmus, tmp_path_factory.mktemp("estimation"), client=client, cells=cells, **QUIET)


@pytest.fixture(scope="module")
def robustness(fmus, client, tmp_path_factory):
    cells = R.campaign_cells(seeds=2, labels=["nominal", "mu_t -20 %"], scenarios=["D_estimated_paper_noisy"],
                             t_end=6.0)
    return R.campaign_study(fmus, tmp_path_factory.mktemp("robustness"), client=client, cells=cells, **QUIET)


def rows(text: str) -> list[list[str]]:
    """The cells of each row of the Markdown table in `text` (no header)."""
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[1:]]


def ordered(cell: str) -> bool:
    median, p95, worst = (float(v) for v in cell.split(" / "))
    return median <= p95 <= worst


def test_the_full_tables_cells_are_valid_specs(fmus):
    est = E.campaign_cells()
    assert len(est) == 9 and len({c.folder for c in est}) == 9
    for cell in est:
        spec = parse(tables.toml_text(cell.spec), fmus)
        assert spec.scenario == "D_estimated_paper_noisy" and spec.runs >= 20 and spec.seed == 1000
        values = spec.draw(0)
        acc, gps = cell.labels
        assert values == {"plant.acc_noise_std": acc, "plant.gps_noise_std": gps,
                          "estimator.acc_noise_std": acc, "estimator.gps_noise_std": gps}
        assert spec.default_criteria
    rob = R.campaign_cells()
    variants = {label: (plant, estimator) for label, plant, estimator in R.campaign_variants()}
    assert set(dict(R.variants())) < set(variants) and len(rob) == 2 * len(variants)
    for cell in rob:
        label, name = cell.labels
        spec = parse(tables.toml_text(cell.spec), fmus)
        assert spec.runs >= 20 and spec.seed == 1000 and name in ("D_estimated_paper_noisy", "D_estimated_tramming_noisy")
        plant, estimator = variants[label]
        assert spec.draw(7) == {**{f"plant.{k}": v for k, v in plant.items()},
                                **{f"estimator.{k}": v for k, v in estimator.items()}}
        assert not spec.has_estimator or spec.criteria["path_max_m"] == R.PATH_GOALS[name]
    assert parse(tables.toml_text(rob[-1].spec), fmus).draw(0)["plant.I"] == R.box_inertia(3700 * 1.2)


def test_estimation_table_rows_and_columns(estimation):
    assert [r.cell.labels for r in estimation] == LEVELS
    for r in estimation:
        assert r.runs == 2 and r.frame["seed"].tolist() == [1000, 1001]
        assert (r.out / "runs.parquet").exists() and (r.out / "summary.md").exists() and (r.out / "spec.toml").exists()
        for metric, *_ in E.COLUMNS:
            median, p95, worst = tables.values(r, metric)
            assert math.isfinite(median) and median <= p95 <= worst
    text = E.table(estimation)
    assert "noise seeds 1000 to 1001" in text
    body = rows(text)
    assert len(body) == 2
    for (acc, gps), row in zip(LEVELS, body):
        assert len(row) == 2 + len(E.COLUMNS) + 1
        assert (float(row[0]), float(row[1])) == (acc, gps)
        assert all(ordered(c) for c in row[2:-1])
        assert row[-1].split(" (")[0] in ("0 / 2", "1 / 2", "2 / 2")
    # more noise, larger estimation errors (median position RMS)
    assert tables.values(estimation[1], "est_position_rms_m")[0] > tables.values(estimation[0], "est_position_rms_m")[0]


def test_robustness_campaign_table_rows_and_columns(robustness):
    text = R.campaign_table(robustness)
    body = rows(text)
    assert [row[0] for row in body] == ["nominal", "mu_t -20 %"]
    for row in body:
        assert len(row) == 3 and ordered(row[1]) and row[2].split(" (")[0] in ("0 / 2", "1 / 2", "2 / 2")
    nominal, less_friction = (tables.values(r, "path_max_m") for r in robustness)
    # v^2/R = 6.4 m/s^2 against mu_t g = 6.28: the paper's turn is lost with 20 % less friction
    assert nominal[2] < 0.1 < less_friction[0]
    assert robustness[1].passed == 0


def test_a_cell_gives_the_same_figures_again(estimation, fmus, tmp_path):
    cell = E.campaign_cells(seeds=2, levels=LEVELS[1:], t_end=6.0)
    again = E.study(fmus, tmp_path, workers=1, cells=cell, **QUIET)[0]
    first = estimation[1]
    columns = [m.name for m in M.metrics_for(True)] + ["seed", "passed", "failure"]
    pd.testing.assert_frame_equal(first.frame[columns], again.frame[columns])
    assert again.stats == first.stats
    assert rows(E.table([again])) == rows(E.table([first]))
