"""Regression tests of the Monte Carlo campaigns (tracked_fmus.campaign): a few short
runs of the tramming loop with the estimator on local dask clusters of 1 and
2 workers, and on a scheduler and workers started as on other machines.

They assert the rows and columns of runs.parquet, identical values whatever
the number of workers, a resume after a real interruption (Ctrl-C) that runs
only the missing runs, failing runs kept as rows, and the refusal of each kind
of bad spec, with the key at fault named, before anything runs."""

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import tracked_fmus
from conftest import ROOT
from tracked_fmus.campaign import runner, storage
from tracked_fmus.campaign.spec import SpecError, parse


#: 6 s runs (metrics from 5 s) keep a run at ~0.25 s.
SPEC = """
scenario = "D_estimated_tramming_noisy"
runs = 6
seed = 1000
t_end = 6.0

[plant]
mu_t = { uniform = [0.72, 0.88] }
m = { normal = [3700.0, 185.0] }
lateral_slip = true

[controller]
k_p = { choice = [30.0, 36.0] }

[estimator]
accel_psd = 2e-6
"""

PARAMETERS = ["plant.mu_t", "plant.m", "plant.lateral_slip", "controller.k_p", "estimator.accel_psd"]
METRICS = ["path_max_m", "path_rms_m", "course_error_max_deg", "course_error_rms_deg", "e3_max_deg",
           "speed_within_1pct_from_s", "along_track_lag_final_m", "max_abs_yaw_rate_rad_s",
           "est_position_rms_m", "est_heading_rms_deg", "est_yaw_rate_rms_rad_s", "est_position_max_m",
           "est_heading_max_rad", "est_nees_pose"]
COLUMNS = ["run", "seed", *PARAMETERS, *METRICS, "failed_at_s", "spin_out", "passed", "failure"]


@pytest.fixture(scope="module")
def two_workers():
    """A client of a local cluster of 2 worker processes, shared by the tests."""
    with runner.connect(2, dashboard=None) as (client, _):
        yield client


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "small.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def reference(fmus, two_workers, spec_file, tmp_path_factory):
    """The campaign on 2 workers."""
    out = tmp_path_factory.mktemp("reference")
    return runner.run_campaign(spec_file, out, fmus, client=two_workers, progress=False, log=lambda *a: None)


def same_table(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Two runs.parquet files hold the same values (NaN equal to NaN), the
    same schema and the same campaign metadata."""
    ta, tb = pq.read_table(a), pq.read_table(b)
    return ta.schema.equals(tb.schema, check_metadata=True) and ta.to_pandas().equals(tb.to_pandas())


def default_sigint():
    """In the child before exec: SIGINT back to its default. A shell that starts a job in the
    background without job control ignores SIGINT for it, the ignore is inherited, and a Python
    that starts with SIGINT ignored never raises KeyboardInterrupt, so Ctrl-C would not reach the
    campaign."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def parts_lines(out: pathlib.Path) -> int:
    return sum(len(f.read_text().splitlines()) for f in (out / "parts").glob("*.jsonl"))


def test_one_row_per_run_with_the_columns_of_the_issue(reference):
    frame = pd.read_parquet(reference.out / "runs.parquet")
    assert list(frame.columns) == COLUMNS
    assert len(frame) == 6 and reference.executed == 6
    assert frame["run"].tolist() == list(range(6))
    assert frame["seed"].tolist() == list(range(1000, 1006))
    assert frame["plant.mu_t"].between(0.72, 0.88).all() and frame["plant.mu_t"].nunique() == 6
    assert frame["plant.m"].between(3700 - 5 * 185, 3700 + 5 * 185).all() and frame["plant.m"].nunique() == 6
    assert set(frame["controller.k_p"]) <= {30.0, 36.0}
    assert frame["plant.lateral_slip"].all() and (frame["estimator.accel_psd"] == 2e-6).all()
    # Measured: every run tracks within ~1.5 cm and estimates within 1 cm: all pass.
    assert (frame["failure"] == "").all() and frame["passed"].all() and not frame["spin_out"].any()
    assert frame[METRICS].notna().all().all() and frame["failed_at_s"].isna().all()
    assert (frame["path_max_m"] < 0.05).all() and (frame["est_position_rms_m"] < 0.02).all()
    # the runs really are different: noise and plant differ per run
    assert frame["path_max_m"].nunique() == 6
    workers = {r["worker"] for r in storage.CampaignDir(reference.out).records().values()}
    assert len(workers) == 2, "both workers ran runs"


def test_summary_and_plots(reference):
    text = (reference.out / "summary.md").read_text()
    assert "**Pass rate: 6 / 6 (100.0 %)**" in text
    for metric in ["path_max_m", "est_position_rms_m", "est_heading_rms_deg", "est_yaw_rate_rms_rad_s"]:
        assert f"| `{metric}` |" in text
    # the worst runs table names the runs with their seeds and drawn parameters
    rows = [line for line in text.splitlines() if line.startswith("| ") and line.split("|")[2].strip().isdigit()]
    assert len(rows) == 6
    assert {int(r.split("|")[2]) for r in rows} == set(range(1000, 1006))
    assert "`plant.mu_t`" in text and "`controller.k_p`" in text
    plots = sorted(p.name for p in (reference.out / "plots").glob("*.png"))
    assert plots == ["distributions.png", "vs_controller.k_p.png", "vs_plant.m.png", "vs_plant.mu_t.png"]
    assert all((reference.out / "plots" / p).stat().st_size > 10_000 for p in plots)


def test_one_worker_gives_the_same_values(reference, fmus, spec_file, tmp_path):
    one = runner.run_campaign(spec_file, tmp_path, fmus, workers=1, progress=False, dashboard=None,
                              log=lambda *a: None)
    assert one.execution["workers"] == 1 and one.executed == 6
    assert same_table(reference.out / "runs.parquet", tmp_path / "runs.parquet")


def test_a_run_reruns_alone_to_the_same_figures(reference, fmus, spec_file):
    from tracked_fmus.campaign.spec import load

    row = reference.frame.iloc[4]
    record = runner.rerun(load(spec_file, fmus), 4, fmus)
    assert record["seed"] == row["seed"] == 1004
    assert record["params"]["plant.m"] == row["plant.m"]
    for metric in METRICS:
        assert record["metrics"][metric] == row[metric], metric


def test_draws_depend_on_the_seed_and_run_only(fmus):
    full = parse(SPEC, fmus)
    alone = parse(SPEC.split("[controller]")[0].replace('m = { normal = [3700.0, 185.0] }\n', ""), fmus)
    assert [full.draw(i)["plant.mu_t"] for i in range(6)] == [alone.draw(i)["plant.mu_t"] for i in range(6)]
    other = parse(SPEC.replace("seed = 1000", "seed = 2000"), fmus)
    assert other.draw(0)["plant.mu_t"] != full.draw(0)["plant.mu_t"]


def test_resume_after_an_interruption_runs_only_the_missing_runs(reference, fmus, spec_file, two_workers, tmp_path):
    # The campaign in a process of its own, stopped by Ctrl-C (SIGINT) once
    # two runs are done; 12 runs so that it cannot finish first.
    spec12 = tmp_path / "twelve.toml"
    spec12.write_text(SPEC.replace("runs = 6", "runs = 12"))
    out = tmp_path / "out"
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-m", "tracked_fmus", "campaign", str(spec12), "--workers", "1", "--out", str(out),
                             "--fmus", str(fmus), "--no-progress", "--dashboard", "none"],
                            env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, preexec_fn=default_sigint)
    try:
        deadline = time.monotonic() + 90
        while parts_lines(out) < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGINT)
        output, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, output
    assert "campaign interrupted" in output
    assert not (out / "runs.parquet").exists()
    done = set(storage.CampaignDir(out).records())
    assert 2 <= len(done) < 12
    # a record cut short by the interruption is not a run done
    part = next((out / "parts").glob("*.jsonl"))
    with part.open("a") as f:
        f.write('{"run": 11, "seed": 10')
    assert set(storage.CampaignDir(out).records()) == done
    again = runner.run_campaign(spec12, out, fmus, client=two_workers, progress=False, log=lambda *a: None)
    assert again.executed == 12 - len(done)
    frame = again.frame
    assert frame["run"].tolist() == list(range(12))
    # the first 6 are the reference campaign's runs, value for value
    first = frame.iloc[:6].reset_index(drop=True)
    assert first.equals(reference.frame)
    # nothing left to do; and the 6-run spec reuses the folder's runs 0-5
    assert runner.run_campaign(spec12, out, fmus, client=two_workers, progress=False, log=lambda *a: None).executed == 0
    six = runner.run_campaign(spec_file, out, fmus, client=two_workers, progress=False, log=lambda *a: None)
    assert six.executed == 0 and six.frame.equals(reference.frame)


def test_another_campaign_in_the_folder_is_refused_and_criteria_need_no_rerun(reference, fmus, tmp_path):
    other = SPEC.replace("seed = 1000", "seed = 7")
    before = (reference.out / "runs.parquet").read_bytes()
    with pytest.raises(storage.MismatchError, match=r"differs in: seed.*--force"):
        runner.run_campaign(other, reference.out, fmus, progress=False, log=lambda *a: None)
    moved = SPEC.replace("uniform = [0.72, 0.88]", "uniform = [0.7, 0.9]")
    with pytest.raises(storage.MismatchError, match=r"differs in: plant\.mu_t"):
        runner.run_campaign(moved, reference.out, fmus, progress=False, log=lambda *a: None)
    assert (reference.out / "runs.parquet").read_bytes() == before
    # [criteria] decides `passed` only: a stricter one is applied to the runs
    # in the folder, without running them again
    strict = SPEC + "\n[criteria]\npath_max_m = 0.0\n"
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ["campaign.json", "parts"]:
        src = reference.out / name
        if src.is_dir():
            (copy / name).mkdir()
            for f in src.iterdir():
                (copy / name / f.name).write_bytes(f.read_bytes())
        else:
            (copy / name).write_bytes(src.read_bytes())
    result = runner.run_campaign(strict, copy, fmus, progress=False, log=lambda *a: None)
    assert result.executed == 0 and not result.frame["passed"].any()
    assert "**Pass rate: 0 / 6 (0.0 %)**" in (copy / "summary.md").read_text()


def test_failing_runs_are_rows_with_the_fmus_message(fmus, two_workers, tmp_path):
    # A positive yaw inertia below 1e-3 kg m^2 is inside the declared range [0, 1e9] of I (0 derives
    # it) but refused where it is set (fmi2Error): rows, not crashes, with the FMU's reason.
    text = SPEC.replace("m = { normal = [3700.0, 185.0] }", "m = 3700.0\nI = { choice = [0.0, 1e-9, 1e-6] }").replace(
        "runs = 6", "runs = 9")
    spec = parse(text, fmus)
    inertias = [spec.draw(i)["plant.I"] for i in range(9)]
    assert {0.0, 1e-9, 1e-6} <= set(inertias)
    result = runner.run_campaign(spec, tmp_path, fmus, client=two_workers, progress=False, log=lambda *a: None)
    frame = result.frame
    assert len(frame) == 9 and frame["run"].tolist() == list(range(9))
    for _, row in frame.iterrows():
        if row["plant.I"] == 0.0:
            assert row["failure"] == "" and row["passed"]
            continue
        assert not row["passed"] and row["failed_at_s"] == 0.0
        assert math.isnan(row["path_max_m"]) and math.isnan(row["est_position_rms_m"])
        assert row["failure"].startswith("plant: fmi2SetReal(I = ") and "yaw inertia" in row["failure"], row["failure"]
    assert "failed (the run ended early): " + str(sum(i != 0.0 for i in inertias)) in (
        tmp_path / "summary.md").read_text()


CHANGE = 'scenario = "C_tramming_circle"\nruns = 2\n[[change]]\n'
WANDER = 'scenario = "C_tramming_circle"\nruns = 2\n[[wander]]\n'
BAD = [
    ("scenario", 'scenario = "Z_no_such_scenario"\nruns = 2\n'),
    ("scenario", "runs = 2\n"),
    ("runs", 'scenario = "C_tramming_circle"\nruns = 0\n'),
    ("seed", 'scenario = "C_tramming_circle"\nruns = 2\nseed = -1\n'),
    ("t_end", 'scenario = "C_tramming_circle"\nruns = 2\nt_end = 4.0\n'),
    ("master", 'scenario = "C_tramming_circle"\nruns = 2\nmaster = "gauss-seidel"\n'),
    ("sensors", 'scenario = "C_tramming_circle"\nruns = 2\n[sensors]\nx = 1\n'),
    ("controller.foo", 'scenario = "C_tramming_circle"\nruns = 2\n[controller]\nfoo = 1.0\n'),
    ("plant.mu", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu = 0.8\n'),
    ("plant.x", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nx = 1.0\n'),
    ("plant.omega_l_cmd", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nomega_l_cmd = 1.0\n'),
    ("estimator.gps_valid", 'scenario = "D_estimated_tramming_noisy"\nruns = 2\n[estimator]\ngps_valid = 1.0\n'),
    ("estimator", 'scenario = "C_tramming_circle"\nruns = 2\n[estimator]\nr = 0.5\n'),
    ("plant.seed", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nseed = 3\n'),
    ("plant.phi", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nphi = 2.0\n'),
    ("controller.slip_max",
     'scenario = "C_tramming_circle"\nruns = 2\n[controller]\nslip_max = { uniform = [0.5, 1.5] }\n'),
    ("plant.actuation", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nactuation = 2\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 20\n[plant]\nmu_t = { normal = [0.0, 1.0] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { uniform = [0.9] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { uniform = [0.9, 0.7] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { normal = [0.8, -0.1] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { gauss = [0.8, 0.1] }\n'),
    ("plant.mu_t",
     'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { uniform = [0.7, 0.9], normal = [0.8, 0.1] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { loguniform = [0.0, 0.9] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = { choice = [] }\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = [0.7, 0.9]\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = "0.8"\n'),
    ("plant.mu_t", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nmu_t = nan\n'),
    ("plant.actuation", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nactuation = 0.5\n'),
    ("plant.actuation", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nactuation = { uniform = [0.0, 1.0] }\n'),
    ("plant.lateral_slip", 'scenario = "C_tramming_circle"\nruns = 2\n[plant]\nlateral_slip = 1\n'),
    ("criteria.path_max", 'scenario = "C_tramming_circle"\nruns = 2\n[criteria]\npath_max = 0.05\n'),
    ("criteria.est_position_rms_m",
     'scenario = "C_tramming_circle"\nruns = 2\n[criteria]\nest_position_rms_m = 0.02\n'),
    ("criteria.path_max_m", 'scenario = "C_tramming_circle"\nruns = 2\n[criteria]\npath_max_m = -1.0\n'),
    ("change", 'scenario = "C_tramming_circle"\nruns = 2\nchange = 3\n'),
    ("change1.parameter", CHANGE + 'parameter = "plant.m"\ntime = 1.0\nvalue = 3000.0\n'),
    ("change1.parameter", CHANGE + 'parameter = "controller.mu_l"\ntime = 1.0\nvalue = 0.3\n'),
    ("change1.parameter", CHANGE + 'parameter = "tractor.mu_l"\ntime = 1.0\nvalue = 0.3\n'),
    ("change1.parameter", CHANGE + 'parameter = "plant.mu_x"\ntime = 1.0\nvalue = 0.3\n'),
    ("change1.parameter", CHANGE + 'parameter = "estimator.mu_t"\ntime = 1.0\nvalue = 0.3\n'),
    ("change1.value", CHANGE + 'parameter = "plant.mu_l"\ntime = 1.0\n'),
    ("change1.at", CHANGE + 'parameter = "plant.mu_l"\nat = 1.0\ntime = 1.0\nvalue = 0.3\n'),
    ("change1.time", CHANGE + 'parameter = "plant.mu_l"\ntime = 30.0\nvalue = 0.3\n'),
    ("change1.time", CHANGE + 'parameter = "plant.mu_l"\ntime = { normal = [0.0, 1.0] }\nvalue = 0.3\n'),
    ("change1.plant.mu_l", CHANGE + 'parameter = "plant.mu_l"\ntime = 1.0\nvalue = { uniform = [0.3, 11.0] }\n'),
    ("change2.plant.K", CHANGE + 'parameter = "plant.mu_l"\ntime = 1.0\nvalue = 0.3\n'
     '[[change]]\nparameter = "plant.K"\ntime = 2.0\nvalue = "soft"\n'),
    ("wander", 'scenario = "C_tramming_circle"\nruns = 2\nwander = 3\n'),
    ("wander1.parameter", WANDER + 'parameter = "plant.m"\nrate_std = 1.0\n'),
    ("wander1.parameter", WANDER + 'parameter = "controller.mu_t"\nrate_std = 0.001\n'),
    ("wander1.parameter", WANDER + 'parameter = "mu_t"\nrate_std = 0.001\n'),
    ("wander1.rate_std", WANDER + 'parameter = "plant.mu_t"\n'),
    ("wander1.step", WANDER + 'parameter = "plant.mu_t"\nrate_std = 0.001\nstep = 0.1\n'),
    ("wander1.plant.mu_t.rate_std", WANDER + 'parameter = "plant.mu_t"\nrate_std = -0.001\n'),
    ("wander1.plant.mu_t.rate_std", WANDER.replace("runs = 2", "runs = 20")
     + 'parameter = "plant.mu_t"\nrate_std = { normal = [0.0, 0.001] }\n'),
    ("wander1.period", WANDER + 'parameter = "plant.mu_t"\nrate_std = 0.001\nperiod = 0.0\n'),
    ("wander1.period", WANDER + 'parameter = "plant.mu_t"\nrate_std = 0.001\nperiod = 30.0\n'),
    ("wander1.period", WANDER + 'parameter = "plant.mu_t"\nrate_std = 0.001\nperiod = { uniform = [0.1, 0.2] }\n'),
    # a walk of std 1 over a second leaves phi's range [0, 1.5] within the 20 s run
    ("wander1.plant.phi.rate_std", WANDER + 'parameter = "plant.phi"\nrate_std = 1.0\n'),
]


#: The ground changes during each run: mu_l drawn, at a time drawn.
CHANGING = """
scenario = "C_tramming_circle"
runs = 3
seed = 10
t_end = 6.0

[plant]
mu_t = { uniform = [0.72, 0.88] }

[[change]]
parameter = "plant.mu_l"
time = { uniform = [2.0, 4.0] }
value = { uniform = [0.2, 0.3] }

[[change]]
parameter = "plant.c"
time = 5.0
value = 50000.0
"""


def test_a_change_is_drawn_per_run_and_made_during_it(fmus, two_workers, tmp_path):
    import dataclasses

    from tracked_fmus import scenarios as S

    spec = parse(CHANGING, fmus)
    assert [(c.unit, c.name) for c in spec.changes] == [("plant", "mu_l"), ("plant", "c")]
    keys = ["plant.mu_t", "change1.time", "change1.plant.mu_l", "change2.time", "change2.plant.c"]
    assert [p.key for p in spec.parameters] == keys
    draws = spec.draw_all()
    for values in draws:
        assert 2.0 <= values["change1.time"] <= 4.0 and 0.2 <= values["change1.plant.mu_l"] <= 0.3
        assert (values["change2.time"], values["change2.plant.c"]) == (5.0, 50000.0)
    assert len({d["change1.time"] for d in draws}) == 3
    # drawn like any parameter: from the key's own stream, whatever else the spec holds
    alone = parse(CHANGING.split("[plant]")[0] + CHANGING.split("mu_t = { uniform = [0.72, 0.88] }")[1], fmus)
    assert [d["change1.time"] for d in alone.draw_all()] == [d["change1.time"] for d in draws]
    assert spec.overrides(draws[0]) == {"plant": {"mu_t": draws[0]["plant.mu_t"]}, "controller": {}, "estimator": {}}
    assert spec.scheduled(draws[0]) == [(draws[0]["change1.time"], "plant", "mu_l", draws[0]["change1.plant.mu_l"]),
                                        (5.0, "plant", "c", 50000.0)]
    assert "changes" not in parse(SPEC, fmus).identity()["scenario_definition"], "old campaigns keep their identity"

    frame = runner.run_campaign(spec, tmp_path, fmus, client=two_workers, progress=False, log=lambda *a: None).frame
    assert [c for c in keys if c not in frame.columns] == []
    assert "`change1.plant.mu_l` | uniform [0.2, 0.3]" in (tmp_path / "summary.md").read_text()
    # run 1 again by hand with the drawn values: the same figures, and not those of the ground unchanged
    values = draws[1]
    scenario = dataclasses.replace(S.SCENARIOS["C_tramming_circle"], t_end=6.0, changes=spec.scheduled(values))
    assert frame.iloc[1]["change1.plant.mu_l"] == values["change1.plant.mu_l"]
    assert_the_row_is_the_run(frame.iloc[1], fmus, scenario, {"mu_t": values["plant.mu_t"], "seed": 11},
                              dataclasses.replace(scenario, changes=[]))


def assert_the_row_is_the_run(row, fmus, scenario, overrides, other):
    """The campaign's row holds the metrics of `scenario` run by hand with the plant's `overrides`
    (its seed among them), and those differ from the metrics of the `other` scenario."""
    from tracked_fmus import scenarios as S
    from tracked_fmus.campaign import metrics as M

    figures = [M.extract(S.metrics(run, S.simulate(fmus, run, plant_overrides=overrides)), False)
               for run in (scenario, other)]
    assert row["seed"] == overrides["seed"]
    names = [m.name for m in M.metrics_for(False)]
    assert [row[m] for m in names] == [figures[0][m] for m in names]
    assert figures[0]["along_track_lag_final_m"] != figures[1]["along_track_lag_final_m"]


#: The ground wanders during each run: mu_t from its drawn value and its
#: step at 3.05 s, at a drawn rate; c from the FMU's start value, every 0.5 s.
WANDERING = """
scenario = "C_tramming_circle"
runs = 3
seed = 10
t_end = 6.0

[plant]
mu_t = { uniform = [0.72, 0.88] }

[[change]]
parameter = "plant.mu_t"
time = 3.05
value = 0.7

[[wander]]
parameter = "plant.mu_t"
rate_std = { uniform = [0.01, 0.02] }

[[wander]]
parameter = "plant.c"
rate_std = 2000.0
period = 0.5
"""


def test_a_wander_is_drawn_per_run_and_made_during_it(fmus, two_workers, tmp_path):
    import dataclasses

    from tracked_fmus.campaign.spec import _key_id

    spec = parse(WANDERING, fmus)
    assert [(w.unit, w.name, w.start) for w in spec.wanders] == [("plant", "mu_t", 0.8), ("plant", "c", 70000.0)]
    keys = ["plant.mu_t", "change1.time", "change1.plant.mu_t", "wander1.plant.mu_t.rate_std", "wander1.period",
            "wander2.plant.c.rate_std", "wander2.period"]
    assert [p.key for p in spec.parameters] == keys
    draws = spec.draw_all()
    assert len({d["wander1.plant.mu_t.rate_std"] for d in draws}) == 3
    assert all(d["wander1.period"] == 0.1 and d["wander2.period"] == 0.5 for d in draws)
    walk_times = [0.1 * k for k in range(1, 60)]
    for i, values in enumerate(draws):
        assert 0.01 <= values["wander1.plant.mu_t.rate_std"] <= 0.02
        changes = spec.run_scenario(values, i).changes
        mu_t = [(t, v) for t, unit, name, v in changes if name == "mu_t"]
        # a step every 0.1 s, and the change at 3.05 s; around the drawn mu_t, then around 0.7
        assert [t for t, _ in mu_t] == pytest.approx(sorted(walk_times + [3.05]), abs=1e-12)
        walk = np.cumsum(np.random.default_rng([10, i, _key_id("wander1.walk")]).normal(
            0.0, values["wander1.plant.mu_t.rate_std"] * math.sqrt(0.1), 59))
        base = [values["plant.mu_t"] if t < 3.05 else 0.7 for t in walk_times]
        assert [v for t, v in mu_t if t != 3.05] == pytest.approx(list(np.add(base, walk)), rel=1e-14)
        assert dict(mu_t)[3.05] == pytest.approx(0.7 + walk[29], rel=1e-14), "the walk as it stood at 3.0 s"
        c = [(t, v) for t, unit, name, v in changes if name == "c"]
        assert [t for t, _ in c] == pytest.approx([0.5 * k for k in range(1, 12)], abs=1e-12)
        assert np.std(np.diff([70000.0] + [v for _, v in c])) > 0
    # the walk's steps come from its own stream, whatever else the spec holds
    alone = parse(WANDERING.split("[plant]")[0] + "[[wander]]" + WANDERING.split("[[wander]]")[1], fmus)
    assert [w.name for w in alone.wanders] == ["mu_t"]
    for i, values in enumerate(alone.draw_all()):
        assert values["wander1.plant.mu_t.rate_std"] == draws[i]["wander1.plant.mu_t.rate_std"]
        walked = [v - 0.8 for _, _, _, v in alone.run_scenario(values, i).changes]
        ours = [v - (draws[i]["plant.mu_t"] if t < 3.05 else 0.7)
                for t, _, name, v in spec.run_scenario(draws[i], i).changes if name == "mu_t" and t != 3.05]
        assert walked == pytest.approx(ours, abs=1e-12)
    # a spec without [[wander]] keeps its identity
    assert "wander" not in json.dumps(parse(CHANGING, fmus).identity())

    frame = runner.run_campaign(spec, tmp_path, fmus, client=two_workers, progress=False, log=lambda *a: None).frame
    assert [c for c in keys if c not in frame.columns] == []
    assert "`wander1.plant.mu_t.rate_std` | uniform [0.01, 0.02]" in (tmp_path / "summary.md").read_text()
    # run 2 again by hand with its scenario: the same figures, and not those of ground that does not wander
    scenario = spec.run_scenario(draws[2], 2)
    assert_the_row_is_the_run(frame.iloc[2], fmus, scenario, {"mu_t": draws[2]["plant.mu_t"], "seed": 12},
                              dataclasses.replace(scenario, changes=[(3.05, "plant", "mu_t", 0.7)]))


@pytest.mark.parametrize("key, text", BAD, ids=[f"{k}-{i}" for i, (k, _) in enumerate(BAD)])
def test_a_bad_spec_is_refused_before_any_run_naming_the_key(fmus, tmp_path, key, text):
    out = tmp_path / "out"
    with pytest.raises(SpecError) as refused:
        runner.run_campaign(text, out, fmus, progress=False, log=lambda *a: None)
    message = str(refused.value)
    assert message.startswith(f"{key}:"), message
    assert not out.exists(), "refused before anything was written or run"


def test_a_loop_the_fmus_cannot_make_is_refused_before_any_run(fmus, tmp_path, monkeypatch):
    # FMUs older than the driver code (an output it records that they do
    # not have) would fail every run the same way: refused up front instead.
    from tracked_fmus import scenarios as S

    monkeypatch.setattr(S, "ESTIMATOR_RECORD", S.ESTIMATOR_RECORD + ["no_such_output"])
    with pytest.raises(SpecError, match=r"^scenario: .*the estimator FMU has no no_such_output"):
        runner.run_campaign(SPEC, tmp_path / "out", fmus, progress=False, log=lambda *a: None)
    assert not (tmp_path / "out").exists()


def test_the_command_line_refuses_a_bad_spec_with_status_2(fmus, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('scenario = "C_tramming_circle"\nruns = 2\n[controller]\nfoo = 1.0\n')
    proc = subprocess.run([sys.executable, "-m", "tracked_fmus", "campaign", str(bad), "--out", str(tmp_path / "out"), "--fmus",
                           str(fmus)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert "refused: controller.foo:" in proc.stderr


@pytest.fixture(scope="module")
def external_cluster(tmp_path_factory):
    """`dask scheduler` and `dask worker ADDRESS` started as on other
    machines: from another folder, with the package installed in their
    environment but not on their path otherwise (the campaign ships the
    FMUs)."""
    folder = tmp_path_factory.mktemp("cluster")
    dask = pathlib.Path(sys.executable).parent / "dask"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    scheduler_file = folder / "scheduler.json"
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(scheduler_file)], cwd=folder, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nworkers", "2", "--nthreads", "1",
                                       "--no-dashboard"], cwd=folder, env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, start_new_session=True))
        yield address
    finally:
        for p in reversed(procs):  # each in a session of its own: the worker's nanny and processes too
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=20)


def test_an_existing_cluster_by_its_scheduler_address_gives_the_same_values(reference, fmus, spec_file,
                                                                            external_cluster, tmp_path):
    logged = []
    result = runner.run_campaign(spec_file, tmp_path, fmus, scheduler=external_cluster, progress=False,
                                 log=logged.append)
    assert result.executed == 6 and any("dask: scheduler tcp://127.0.0.1:" in line for line in logged)
    assert same_table(tmp_path / "runs.parquet", reference.out / "runs.parquet")


class _Workers:
    """A stand-in dask client whose workers report the given package versions."""

    def __init__(self, versions):
        self.versions = versions

    def run(self, function):
        return self.versions


@pytest.mark.parametrize("versions, refused", [
    ({"tcp://a:1": tracked_fmus.__version__, "tcp://b:1": tracked_fmus.__version__}, None),
    ({"tcp://a:1": tracked_fmus.__version__, "tcp://b:1": None}, "worker tcp://b:1 does not have tracked_fmus"),
    ({"tcp://a:1": "0.0.1"}, "worker tcp://a:1 has tracked_fmus 0.0.1"),
])
def test_workers_without_this_package_version_are_refused_before_any_run(versions, refused):
    if refused is None:
        runner.check_workers(_Workers(versions))
        return
    with pytest.raises(SpecError, match=refused):
        runner.check_workers(_Workers(versions))


class _RefusedCluster:
    """A stand-in client of a cluster not started here (no `cluster`), whose
    workers lack this package."""

    cluster = None

    def run(self, function):
        return {"tcp://a:1": None}


@pytest.mark.parametrize("start_over", [False, True])
def test_a_refused_cluster_leaves_the_output_folder_as_it_was(reference, fmus, tmp_path, start_over):
    # The folder holds five of the six runs of this campaign (to resume), or
    # the runs of another campaign (another seed) that `--force` discards: a
    # cluster refused while connecting must leave them, and write nothing.
    out = tmp_path / "out"
    for path in reference.out.rglob("*"):
        if path.is_file():
            (out / path.relative_to(reference.out)).parent.mkdir(parents=True, exist_ok=True)
            (out / path.relative_to(reference.out)).write_bytes(path.read_bytes())
    if start_over:
        spec = SPEC.replace("seed = 1000", "seed = 2000")
    else:
        spec = (reference.out / "spec.toml").read_text()
        part = max((out / "parts").glob("*.jsonl"), key=lambda p: p.stat().st_size)
        part.write_text("".join(part.read_text().splitlines(keepends=True)[:-1]))
        assert len(storage.CampaignDir(out).records()) == 5
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(SpecError, match="worker tcp://a:1 does not have tracked_fmus"):
        runner.run_campaign(spec, out, fmus, client=_RefusedCluster(), start_over=start_over, progress=False,
                            log=lambda *a: None)
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    # and a new folder is not created at all
    with pytest.raises(SpecError):
        runner.run_campaign(spec, tmp_path / "new", fmus, client=_RefusedCluster(), progress=False,
                            log=lambda *a: None)
    assert not (tmp_path / "new").exists()


def test_every_shipped_spec_is_valid_and_draws_in_range(fmus):
    from tracked_fmus.campaign.spec import load

    specs = sorted((ROOT / "campaigns").glob("*.toml"))
    assert "paper_wandering.toml" in [p.name for p in specs]
    for path in specs:
        spec = load(path, fmus)
        assert len(spec.draw_all()) == spec.runs, path.name
