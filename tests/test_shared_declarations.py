"""One declaration per shared name: a variable that appears in more than one
of the three FMUs means the same thing in each.

A parameter the plant, the controller or the estimator share (the vehicle and
terrain parameters, the sensor group, the initial state) is declared once in
the Rust sources (`fmu-common`) and bound to each FMU's own storage; this test
reads the three generated model descriptions and fails on any difference in
what a user sees of it. A signal connected from one FMU to another (the
plant's state into the controller, its sensor readings into the estimator, the
commands back into the plant) is an output in one and an input in the other,
so only its type and unit must agree.

Two differences are declared on purpose and checked as such: the controller
and the estimator accept `mu_t` from 1e-3 on (the law's gain limit and the
lateral aid divide by it) while the plant also takes a frictionless terrain,
`mu_t = 0` (fmu-common's `MU_T_DIVISOR`, the `MU_T` declaration with a
narrower min); and the plant's terrain parameters `mu_t`, `mu_l`, `c`, `phi`,
`K` are tunable (the ground may change during a run, fmu-plant's
`TUNABLE_TERRAIN`) while the controller's and the estimator's models of the
terrain stay fixed."""

import zipfile
import xml.etree.ElementTree as ET

import pytest

NAMES = ["TrackedVehiclePlant", "TrackedVehicleController", "TrackedVehicleEstimator"]
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
#: What must agree between the declarations of a parameter carried by several FMUs.
PARAMETER_FIELDS = ("causality", "variability", "type", "declaredType", "start", "unit", "min", "max", "description")
#: The only declared differences: name -> {field: {FMU: value}} for the FMUs that narrow its range
#: (min) or make it tunable (variability).
TUNABLE = {"variability": {"TrackedVehiclePlant": "tunable"}}
NARROWED = {"mu_t": {"min": {"TrackedVehicleController": "0.001", "TrackedVehicleEstimator": "0.001"}, **TUNABLE},
            **{name: TUNABLE for name in ("mu_l", "c", "phi", "K")}}
#: What must agree between the ends of a connected signal.
SIGNAL_FIELDS = ("type", "unit")


def variables(fmu_file):
    """{name: {field: value}} of the model description in `fmu_file`."""
    with zipfile.ZipFile(fmu_file) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for sv in root.find("ModelVariables"):
        typed = next(child for child in sv if child.tag in TYPES)
        out[sv.get("name")] = {
            "causality": sv.get("causality", "local"),
            "variability": sv.get("variability", "continuous"),
            "type": typed.tag,
            **{key: typed.get(key) for key in ("declaredType", "start", "unit", "min", "max")},
            "description": sv.get("description"),
        }
    return out


@pytest.fixture(scope="module")
def declarations(fmus):
    return {name: variables(fmus / f"{name}.fmu") for name in NAMES}


def shared_names(declarations):
    """{name: [FMU, ...]} of every name declared by more than one FMU."""
    owners = {}
    for fmu, vs in declarations.items():
        for name in vs:
            owners.setdefault(name, []).append(fmu)
    return {name: fmus for name, fmus in owners.items() if len(fmus) > 1}


def differences(declarations, name, owners, fields):
    """What differs in `fields` of `name` between `owners`, but for the narrowings of NARROWED."""
    narrowed = NARROWED.get(name, {})
    fields = [f for f in fields if f not in narrowed]
    return [
        f"{name}.{field}: " + ", ".join(f"{fmu[len('TrackedVehicle'):]}={declarations[fmu][name][field]!r}"
                                         for fmu in owners)
        for field in fields
        if len({declarations[fmu][name][field] for fmu in owners}) > 1
    ]


def test_shared_parameters_are_declared_alike(declarations):
    shared = shared_names(declarations)
    parameters = {name: [f for f in owners if declarations[f][name]["causality"] == "parameter"]
                  for name, owners in shared.items()}
    parameters = {name: owners for name, owners in parameters.items() if len(owners) > 1}
    # the groups the issue names are among them (a rename would silently drop a comparison)
    for name in ["r", "b", "l", "mu_t", "g", "m", "acc1_px", "acc3_py", "gps_px", "gps_py", "acc_noise_std",
                 "gps_noise_std", "gps_period", "enc_noise_std", "acc_point_sample", "theta0", "v0", "omega0"]:
        assert name in parameters, f"{name} is no longer a parameter of several FMUs"
    problems = [d for name, owners in sorted(parameters.items())
                for d in differences(declarations, name, owners, PARAMETER_FIELDS)]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name", sorted(NARROWED))
def test_a_declared_narrowing_is_what_the_descriptions_say(declarations, name):
    owners = shared_names(declarations)[name]
    for field, narrowing in NARROWED[name].items():
        others = {declarations[f][name][field] for f in owners if f not in narrowing}
        assert len(others) == 1, f"{name}.{field}: {others}"
        (other,) = others
        for fmu, value in narrowing.items():
            assert declarations[fmu][name][field] == value, f"{fmu}: {name}.{field}"
            if field == "min":
                assert float(value) > float(other), f"{fmu}: {name}.{field} {value} is not narrower than {other}"
            if field == "variability":
                assert other == "fixed", f"{name}: the other FMUs' models of the terrain are {other}"


def test_a_shared_name_is_a_parameter_everywhere_or_nowhere(declarations):
    mixed = [f"{name}: " + ", ".join(f"{fmu}={declarations[fmu][name]['causality']}" for fmu in owners)
             for name, owners in shared_names(declarations).items()
             if 0 < sum(declarations[f][name]["causality"] == "parameter" for f in owners) < len(owners)]
    assert not mixed, "\n".join(mixed)


def test_connected_signals_agree_in_type_and_unit(declarations):
    problems = [d for name, owners in sorted(shared_names(declarations).items())
                for d in differences(declarations, name, owners, SIGNAL_FIELDS)]
    assert not problems, "\n".join(problems)
