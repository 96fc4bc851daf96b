"""The engineered controller on plants that differ from its model by +-20 %
in mu_t, c, phi and m (`tracked-fmus study robustness` writes the full table)."""

import pytest

from tracked_fmus.jobs import robustness as R
from tracked_fmus import scenarios as S

VARIANTS = dict(R.variants())


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
@pytest.mark.parametrize("label", list(VARIANTS))
def test_tramming_circle_holds_the_path_on_a_mismatched_plant(plant_fmu, label, master):
    # Goal: < 5 cm for t >= 5 s under every master. Measured: 1.0 - 1.2 cm
    # (worst: mu_t -20 %; 6.2 cm with the former approach angle of 1 rad).
    scenario = S.SCENARIOS["C_tramming_circle"]
    m = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS[label], master=master))
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.05


@pytest.mark.parametrize("label", [v for v in VARIANTS if v != "mu_t -20 %"])
def test_paper_turn_holds_on_a_mismatched_plant(plant_fmu, label):
    # Measured: 1.7 - 12 cm for t >= 5 s (worst: mu_t +20 %, the model's
    # friction then underestimates the plant's).
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    m = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS[label]))
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.2
    assert m["course_error_max_deg"] < 1.0


def test_paper_turn_is_infeasible_with_20_percent_less_lateral_friction(plant_fmu):
    # v^2/R = 6.4 m/s^2 exceeds mu_t g = 0.64 * 9.81 = 6.28 m/s^2: no
    # controller keeps this vehicle on that circle at 8 m/s. It must not spin
    # out, and it cannot hold the circle.
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    m = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS["mu_t -20 %"]))
    assert not m["spin_out"]
    assert m["distance_max_m"] > 0.5
