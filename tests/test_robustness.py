"""The engineered controller on plants that differ from its model by +-20 %
in mu_t, c, phi and m (`tracked-fmus study robustness` writes the full table)."""

import pytest

from tracked_fmus.jobs import robustness as R
from tracked_fmus import scenarios as S

VARIANTS = dict(R.variants())


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
@pytest.mark.parametrize("label", list(VARIANTS))
def test_tramming_circle_holds_the_path_on_a_mismatched_plant(plant_fmu, label, master):
    # Goal: tramming's 2 cm for t >= 5 s on every row, under every master.
    # Measured (docs/results.md): 0.63 - 1.35 cm (worst: mu_t -20 %).
    scenario = S.SCENARIOS["C_tramming_circle"]
    m = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS[label], master=master))
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.02


@pytest.mark.parametrize("label", [v for v in VARIANTS if not v.startswith("mu_t")])
def test_paper_turn_holds_its_goal_on_a_plant_of_other_traction_or_mass(plant_fmu, label):
    # Goal: the paper's turn within 5 cm for t >= 5 s. Measured (docs/results.md): 0.48 - 0.98 cm
    # on the c, phi and m rows (1.28 cm before the controller's deficit observer), 0.59 cm nominal.
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    m = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS[label]))
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.05
    assert m["course_error_max_deg"] < 1.0


def test_paper_turn_on_more_lateral_friction_misses_its_goal_unless_the_controller_learns_it(plant_fmu):
    # The controller that believes mu_t = 0.8 on 0.96 ground (its reference slip angle from its own
    # mu_t) misses the 5 cm goal, as docs/studies.md says (19 cm measured); with learn_mu_t it fits
    # the ground from the fed-back twist and holds it (0.26 cm measured for t >= 5 s).
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    unlearnt = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS["mu_t +20 %"]))
    learnt = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS["mu_t +20 %"],
                                            controller_overrides={"learn_mu_t": True}))
    assert not unlearnt["spin_out"] and not learnt["spin_out"]
    assert unlearnt["distance_max_m"] > 0.05
    assert learnt["distance_max_m"] < 0.05


def test_paper_turn_is_infeasible_with_20_percent_less_lateral_friction(plant_fmu):
    # v^2/R = 6.4 m/s^2 exceeds mu_t g = 0.64 * 9.81 = 6.28 m/s^2: no
    # controller keeps this vehicle on that circle at 8 m/s. It must not spin
    # out, and it cannot hold the circle.
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    m = S.metrics(scenario, S.simulate(plant_fmu.parent, scenario, plant_overrides=VARIANTS["mu_t -20 %"]))
    assert not m["spin_out"]
    assert m["distance_max_m"] > 0.5
