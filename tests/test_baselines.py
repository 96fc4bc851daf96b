"""The FMUs against the stored regression baselines (tests/baselines/, one
JSON file per scenario: metrics and trajectory every 0.25 s, written by
`tracked-fmus baselines --write` from the FMUs of the version each file
names). The runs are deterministic, under either master, so the tolerance is none: a build that
computes what the baselines' build computed gives the same doubles, and any
other number is a change of behaviour, to be made on purpose (rewrite the
baselines and say why in the CHANGELOG).

Each baseline names the version that wrote it: those written by the 0.6.0
FMUs (the ideal loops, perfect feedback and exact sensors on the paper's
turn) still hold, and this test passing is what "bit-identical to 0.6.0"
means there; the others were rewritten by 0.7.0-dev for the controller's
`slip_preview` (the waypoint path) and its deficit observer (CHANGELOG).

The comparison is also shown to catch small changes: a plant 1 % heavier, a
controller gain 2 % off and an estimator noise figure changed each fail it."""

import pytest

from conftest import ROOT
from tracked_fmus import scenarios as S
from tracked_fmus.jobs import baselines as B

BASELINES = ROOT / "tests" / "baselines"


def test_every_scenario_has_a_baseline_of_a_named_version():
    assert sorted(p.stem for p in BASELINES.glob("*.json")) == sorted(S.SCENARIOS)
    for name in S.SCENARIOS:
        stored = B.load(BASELINES, name)
        assert stored["scenario"] == name and stored["fmu_version"]
        if stored["failure"] is None:  # (a run that fails, as scenario A's on the sliding plant, stops there)
            assert stored["trajectory"]["time"][-1] == pytest.approx(min(S.SCENARIOS[name].t_end, B.LONGEST_S))


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
@pytest.mark.parametrize("name", list(S.SCENARIOS))
def test_the_fmus_compute_what_the_baseline_holds_under_either_master(fmus, name, master):
    # (written with the ordered master: no unit has direct feedthrough, so Jacobi gives the same loop)
    differences = B.compare(B.load(BASELINES, name), B.record(fmus, name, master=master))
    assert differences == [], "\n".join(differences[:20])


@pytest.mark.parametrize("change", [
    {"plant_overrides": {"m": 3700.0 * 1.01}},            # a plant 1 % heavier
    {"controller_overrides": {"k_p": None}},              # a controller gain 2 % off (filled in below)
    {"estimator_overrides": {"acc_noise_std": 0.021}},    # the estimator told another noise figure
], ids=["plant 1 % heavier", "controller k_p 2 % off", "estimator acc noise 0.021"])
def test_a_small_change_of_the_loop_fails_the_baseline(fmus, change):
    name = "D_estimated_paper_noisy"
    if "controller_overrides" in change:
        from tracked_fmus.cosim import Fmu

        controller = Fmu(fmus / "TrackedVehicleController.fmu", instance_name="k_p")
        try:
            k_p = controller.variables["k_p"].start
        finally:
            controller.free()
        change = {"controller_overrides": {"k_p": 1.02 * float(k_p)}}
    differences = B.compare(B.load(BASELINES, name), B.record(fmus, name, **change))
    assert differences, f"{change} left every stored number as it was"
    assert any(line.startswith("plant.x:") for line in differences), differences
