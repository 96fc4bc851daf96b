"""The reference results (`tracked-fmus reference-results`) as a user's regression
suite uses them: the cross-check layout, each FMU reproducing its
`_ref.csv` from its `_in.csv` through `fmpy.simulate_fmu` within the `.opt`
file's RelTol, a tolerance that a 0.1 % heavier vehicle already breaks, the
references composing into the closed loop they were cut from, the plant's
reference being the paper's turn, and the SSP references matching OSP
libcosim."""

import pathlib

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv, read_ref_opt_file

from tracked_fmus.jobs import reference_results as R
from tracked_fmus import scenarios as S
import test_ssp


@pytest.fixture(scope="module")
def references(plant_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference-results")
    version = read_model_description(str(plant_fmu)).version
    agreement = R.write_fmu_references(plant_fmu.parent, out, version)
    R.write_ssp_references(plant_fmu.parent, out)
    root = out / "fmi2" / "cs" / R.platform_folder() / "TrackedVehicleFMUs" / version
    return root, out / "ssp", agreement


def run_like_a_user(folder: pathlib.Path, model: str, **start_values):
    opts = read_ref_opt_file(folder / f"{model}.opt")
    return simulate_fmu(str(folder / f"{model}.fmu"), start_time=opts["StartTime"], stop_time=opts["StopTime"],
                        output_interval=opts["StepSize"], input=read_csv(folder / f"{model}_in.csv"),
                        start_values=start_values), opts


def worst(result, reference):
    return max(float(np.max(np.abs(result[n] - reference[n]))) / R.scale(reference[n])
               for n in reference.dtype.names[1:])


@pytest.mark.parametrize("model", list(R.MODELS.values()))
def test_each_model_folder_holds_the_cross_check_files(references, model):
    root, _, _ = references
    folder = root / model
    for name in (f"{model}.fmu", f"{model}_in.csv", f"{model}_ref.csv", f"{model}.opt", "ReadMe.txt"):
        assert (folder / name).is_file(), name
    opts = read_ref_opt_file(folder / f"{model}.opt")
    assert (opts["StartTime"], opts["StopTime"], opts["StepSize"], opts["RelTol"]) == (0.0, R.T_END, R.STEP, R.REL_TOL)
    ref, inputs = read_csv(folder / f"{model}_ref.csv"), read_csv(folder / f"{model}_in.csv")
    md = read_model_description(str(folder / f"{model}.fmu"))
    assert list(ref.dtype.names[1:]) == [v.name for v in md.modelVariables if v.causality == "output"]
    assert list(inputs.dtype.names[1:]) == [v.name for v in md.modelVariables if v.causality == "input"]
    assert len(ref) == len(inputs) == int(round(R.T_END / R.STEP)) + 1
    assert "fmpy" in (folder / "ReadMe.txt").read_text()


@pytest.mark.parametrize("model", list(R.MODELS.values()))
def test_simulate_fmu_reproduces_each_reference_within_its_tolerance(references, model):
    root, _, _ = references
    result, opts = run_like_a_user(root / model, model)
    ref = read_csv(root / model / f"{model}_ref.csv")
    assert np.array_equal(result["time"], ref["time"])
    # Same binary, same calls: to the last bit (the tolerance is for other platforms).
    assert worst(result, ref) == 0.0
    assert worst(result, ref) <= opts["RelTol"]


def test_the_tolerance_catches_a_vehicle_one_per_mille_heavier(references):
    root, _, _ = references
    model = R.MODELS["plant"]
    result, opts = run_like_a_user(root / model, model, m=3700.0 * 1.001)
    ref = read_csv(root / model / f"{model}_ref.csv")
    assert worst(result, ref) > 10 * opts["RelTol"]


def test_each_unit_alone_gives_what_it_gave_in_the_loop(references):
    _, _, agreement = references
    # Measured: plant 6e-10 (accelerometer readings), controller 5e-11, estimator 1e-15.
    assert set(agreement) == set(R.MODELS.values())
    assert all(v <= R.LOOP_AGREEMENT for v in agreement.values()), agreement


def test_the_plant_reference_is_the_papers_turn(references):
    root, _, _ = references
    model = R.MODELS["plant"]
    ref = read_csv(root / model / f"{model}_ref.csv")
    late = ref["time"] >= 5.0
    speed = np.hypot(ref["v"], ref["v_lat"])[late]
    # The default reference: 8 m/s on the circle of radius 10 m through the origin, clockwise.
    assert np.all(np.abs(speed - 8.0) < 0.1)
    assert np.all(np.abs(ref["omega"][late] + 0.8) < 0.05)
    distance = np.abs(np.hypot(ref["x"], ref["y"] + 10.0) - 10.0)[late]
    assert distance.max() < 0.05


@pytest.mark.parametrize("name", test_ssp.ARCHIVES)
def test_the_ssp_references_are_what_libcosim_computes(plant_fmu, references, name):
    _, ssp, _ = references
    ref = read_csv(ssp / name / "SystemStructure_ref.csv")
    rows = [int(np.argmin(np.abs(ref["time"] - t))) for t in test_ssp.TIMES]
    mine = np.array([[ref["plant.x"][k], ref["plant.y"][k]] for k in rows])
    libcosim = test_ssp.libcosim_positions(plant_fmu.parent / f"{name}.ssp")
    # Measured: 4e-12 m.
    assert np.all(test_ssp.distance(mine, libcosim) < 1e-6)


def test_every_ssp_structure_has_a_reference_of_its_scenario(references):
    _, ssp, _ = references
    for (archive, ssd), scenario in S.SSP_VARIANTS.items():
        ref = read_csv(ssp / archive / f"{ssd.removesuffix('.ssd')}_ref.csv")
        assert ref["time"][-1] == pytest.approx(scenario.t_end)
        assert ref["plant.x"][0] == scenario.plant.get("x0", 0.0)
        assert ("estimator.x" in ref.dtype.names) == (scenario.estimator is not None)
