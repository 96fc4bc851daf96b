"""The packaged FMUs as an importer sees them: archive layout, validation,
the generated description, documentation, and fmpy's own simulate_fmu."""

import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import paper
from tracked_fmus import scenarios as S

INTERFACE_PLANT = {
    "input": ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"],
    "parameter": ["actuation", "m", "I", "r", "l", "h", "b", "K", "c", "phi", "mu_l", "mu_t", "g",
                  "x0", "y0", "theta0", "v0", "omega0"],
    "output": ["x", "y", "theta", "v", "v_lat", "omega", "alpha", "beta", "u_icr",
               "sigma_l", "sigma_r", "F_l", "F_r"],
}


def description(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_archive_layout(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as z:
        names = z.namelist()
        assert sorted(names) == sorted([
            "modelDescription.xml",
            "binaries/linux64/TrackedVehiclePlant.so",
            "documentation/index.html",
            "documentation/licenses/LICENSE-MIT",
            "documentation/licenses/LICENSE-APACHE",
            "documentation/licenses/THIRD-PARTY-NOTICES.md",
        ])
        for info in z.infolist():
            assert info.compress_type == zipfile.ZIP_DEFLATED, info.filename
            assert not info.filename.startswith(("./", "/")) and "\\" not in info.filename


def test_fmpy_validate_finds_no_problem(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_description_attributes(plant_fmu):
    root = description(plant_fmu)
    assert root.get("fmiVersion") == "2.0"
    assert root.get("generationTool")
    cs = root.find("CoSimulation")
    assert cs.get("modelIdentifier") == "TrackedVehiclePlant"
    for flag in ["canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate"]:
        assert cs.get(flag) == "true", flag
    assert cs.get("canBeInstantiatedOnlyOncePerProcess") == "false"
    exp = root.find("DefaultExperiment")
    assert (float(exp.get("startTime")), float(exp.get("stopTime")), float(exp.get("stepSize"))) == (0.0, 10.0, 0.001)
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    variables = root.find("ModelVariables").findall("ScalarVariable")
    by_name = {v.get("name"): v for v in variables}
    for causality, names in INTERFACE_PLANT.items():
        for name in names:
            assert by_name[name].get("causality") == causality, name
    for v in variables:
        assert v.get("description"), v.get("name")
        real = v.find("Real")
        if real is not None and real.get("unit"):
            assert real.get("unit") in units
    dimensionless = {"mu_l", "mu_t", "sigma_l", "sigma_r", "rtol", "atol"}
    for v in variables:
        real = v.find("Real")
        if real is not None and v.get("name") not in dimensionless:
            assert real.get("unit"), f"{v.get('name')} has no unit"


def test_model_structure_lists_every_output_and_the_initial_unknowns(plant_fmu):
    root = description(plant_fmu)
    variables = root.find("ModelVariables").findall("ScalarVariable")
    outputs = [i + 1 for i, v in enumerate(variables) if v.get("causality") == "output"]
    structure = root.find("ModelStructure")
    listed = [int(u.get("index")) for u in structure.find("Outputs")]
    assert listed == outputs
    initial = [int(u.get("index")) for u in structure.find("InitialUnknowns")]
    calculated = [i + 1 for i, v in enumerate(variables) if v.get("causality") == "calculatedParameter"]
    assert [variables[i - 1].get("name") for i in calculated] == ["I_effective"]
    # (Model Exchange: the state derivatives, appended locals, tests/test_model_exchange.py)
    derivatives = [int(u.get("index")) for u in structure.find("Derivatives")]
    assert [variables[i - 1].get("name") for i in derivatives] == [f"der_{s}" for s in S.STATE]
    # every output is initial="calculated", and so are the calculated parameter and the derivatives
    assert initial == sorted(initial) == sorted(outputs + calculated + derivatives)


@pytest.mark.parametrize("model, initially", [
    # (FMU, the inputs its outputs depend on in initialization mode)
    ("TrackedVehiclePlant", set()),
    ("TrackedVehicleEstimator", {"gps_x", "gps_y"}),
    ("TrackedVehicleController", {"x", "y", "theta", "v", "v_lat", "omega"}),
])
def test_no_output_answers_an_input_in_step_mode_and_initialization_has_no_loop(plant_fmu, model, initially):
    # Every Outputs and InitialUnknowns entry says what it depends on (the
    # standard reads a missing attribute as "everything"). In step mode no
    # output of any unit depends on an input: every master sees the same
    # run. In initialization mode the estimator places its prior at the GPS
    # fix and the controller shows the law at the state set then; the plant's
    # outputs depend on parameters only, so plant -> estimator -> controller
    # -> plant has no loop there either.
    root = description(plant_fmu.parent / f"{model}.fmu")
    variables = root.find("ModelVariables").findall("ScalarVariable")
    structure = root.find("ModelStructure")
    name = lambda i: variables[i - 1].get("name")  # noqa: E731
    causality = lambda i: variables[i - 1].get("causality")  # noqa: E731
    # what the loops connect: the plant's state and sensors, every output of the others
    # (the plant's slips and tractive forces answer the commands they develop from)
    looped = set(S.STATE + S.SENSORS + S.GPS_FIXES) if model == "TrackedVehiclePlant" else None
    for unknown in structure.find("Outputs"):
        i = int(unknown.get("index"))
        assert unknown.get("dependencies") is not None, name(i)
        if looped is None or name(i) in looped:
            # no input; the plant's also list the continuous states they read (Model Exchange)
            listed = [int(k) for k in unknown.get("dependencies").split()]
            assert not any(causality(k) == "input" for k in listed), name(i)
            assert model == "TrackedVehiclePlant" or listed == [], name(i)
    initial = structure.find("InitialUnknowns")
    calculated = sum(v.get("causality") == "calculatedParameter" for v in variables)
    # (with Model Exchange, the plant's, also the state derivatives: docs/fmus.md)
    derivatives = structure.find("Derivatives")
    n_derivatives = 0 if derivatives is None else len(derivatives)
    assert len(initial) == len(structure.find("Outputs")) + calculated + n_derivatives
    commands = {"omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd", "x", "y", "theta", "v", "v_lat", "omega"}
    for unknown in initial:
        i = int(unknown.get("index"))
        deps = unknown.get("dependencies")
        assert deps is not None, name(i)
        indices = [int(k) for k in deps.split()]
        inputs = {name(k) for k in indices if causality(k) == "input"}
        if looped is not None and name(i) not in looped:
            continue  # the plant's slips and forces answer the commands they develop from
        assert inputs <= initially, name(i)
        if name(i) in commands:
            assert inputs == initially, name(i)
        # the other knowns are the parameters (initial exact)
        assert all(causality(k) in ("input", "parameter") for k in indices)


def test_table_1_defaults(plant_fmu):
    root = description(plant_fmu)
    start = {v.get("name"): v[0].get("start") for v in root.find("ModelVariables")}
    expected = {"m": paper.M, "r": paper.R, "l": paper.L, "h": paper.H, "b": paper.B, "K": paper.K,
                "c": paper.C, "phi": paper.PHI, "mu_l": paper.MU_L, "mu_t": paper.MU_T, "g": paper.G,
                "I": 0.0}  # I = 0: derived from m, l and b, m (l^2 + b^2)/12 = paper.I
    for name, value in expected.items():
        assert float(start[name]) == pytest.approx(value, rel=1e-15), name
    assert paper.M * (paper.L ** 2 + paper.B ** 2) / 12 == pytest.approx(paper.I, rel=1e-15)
    assert "I_effective" not in start or start["I_effective"] is None  # calculated: no start value
    assert start["actuation"] == "0"


def test_documentation_describes_every_variable(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as z:
        html = z.read("documentation/index.html").decode()
    root = description(plant_fmu)
    for v in root.find("ModelVariables"):
        assert f"<code>{v.get('name')}</code>" in html, v.get("name")
    for phrase in ["Sign convention", "Janosi-Hanamoto", "eq. (25)", "SDIRK"]:
        assert phrase in html


def test_simulate_fmu_runs_the_default_experiment(plant_fmu):
    result = simulate_fmu(str(plant_fmu), start_values={"omega_l_cmd": 10.0, "omega_r_cmd": 10.0})
    assert result["time"][-1] == pytest.approx(10.0)
    assert result["x"][-1] > 40.0  # about 5 m/s for most of 10 s
