"""Semantics a user can rely on: copyright and licence, ranges that say what
is accepted (table-driven over every parameter of the three FMUs), the
enumerations, the yaw inertia that follows the mass and the footprint, and
default experiments that show something."""

import math
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import fmu_path
from tracked_fmus.cosim import Fmu, status_of

OK, DISCARD, ERROR = 0, 2, 3
I32_MIN, I32_MAX = -2**31, 2**31 - 1
NAMES = ["TrackedVehiclePlant", "TrackedVehicleController", "TrackedVehicleEstimator"]


@pytest.fixture(scope="module")
def fmus():
    return {name: fmu_path(name) for name in NAMES}


@pytest.fixture(scope="module")
def estimator_fmu():
    return fmu_path("TrackedVehicleEstimator")


def root_of(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


# -- copyright and licence ------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
def test_every_description_carries_copyright_and_license(fmus, name):
    root = root_of(fmus[name])
    assert root.get("copyright") == "Copyright (c) 2026 the tracked-vehicle-fmu contributors"
    assert root.get("license") == "MIT OR Apache-2.0"
    md = read_model_description(str(fmus[name]))
    assert md.copyright == root.get("copyright") and md.license == root.get("license")


# -- ranges ---------------------------------------------------------------------

def finite_outputs(fmu):
    vrs = [v.valueReference for v in fmu.description.modelVariables
           if v.causality in ("output", "calculatedParameter") and v.type == "Real"]
    return all(math.isfinite(x) for x in fmu.slave.getReal(vrs))


def attempt(path, name, value, steps=5):
    """(status, phase, messages) of a run with one parameter set to `value`:
    phase 'set', 'init' or 'step' where it stopped, 'nan' if a call returned
    fmi2OK with a non-finite output, 'ok' if it ran."""
    fmu = Fmu(path, instance_name="range")
    try:
        fmu.slave.setupExperiment(startTime=0.0)
        status = status_of(lambda: fmu.set(**{name: value}))
        if status:
            return status, "set", fmu.errors()
        fmu.slave.enterInitializationMode()
        status = status_of(fmu.slave.exitInitializationMode)
        if status:
            return status, "init", fmu.errors()
        if not finite_outputs(fmu):
            return OK, "nan", []
        for k in range(steps):
            status = status_of(fmu.slave.doStep, k * 1e-3, 1e-3)
            if status:
                return status, "step", fmu.errors()
            if not finite_outputs(fmu):
                return OK, "nan", []
        return OK, "ok", []
    finally:
        fmu.free()


def just_outside(x, direction):
    return float(np.nextafter(x, direction * math.inf))


def bounded_parameters():
    """(FMU, variable name, type, min, max) of every Real and Integer parameter."""
    rows = []
    for fmu in NAMES:
        for v in read_model_description(str(fmu_path(fmu))).modelVariables:
            if v.causality == "parameter" and v.type in ("Real", "Integer"):
                cast = float if v.type == "Real" else int
                lo = None if v.min is None else cast(v.min)
                hi = None if v.max is None else cast(v.max)
                rows.append((fmu, v.name, v.type, lo, hi))
    return rows


PARAMETERS = bounded_parameters()


@pytest.mark.parametrize("fmu, name, type_, lo, hi", PARAMETERS, ids=[f"{p[0][15:]}.{p[1]}" for p in PARAMETERS])
def test_declared_range_is_what_is_accepted(fmus, fmu, name, type_, lo, hi):
    """The declared min and max are accepted (and run: finite outputs); a
    value just outside either is refused with fmi2Error and a message naming
    the parameter; a side left open takes any finite value without a
    non-finite output behind fmi2OK (refused, or the step discarded)."""
    path = fmus[fmu]
    for bound in (lo, hi):
        if bound is None:
            continue
        status, phase, messages = attempt(path, name, bound)
        assert (status, phase) == (OK, "ok"), f"{name} = {bound!r}: {phase} {messages}"
    for bound, direction in ((lo, -1), (hi, +1)):
        if bound is None:
            huge = direction * 1e300 if type_ == "Real" else (I32_MIN if direction < 0 else I32_MAX)
            status, phase, messages = attempt(path, name, huge)
            assert phase != "nan", f"{name} = {huge!r} gives a non-finite output with fmi2OK"
            if status:
                assert status in (DISCARD, ERROR) and messages, f"{name} = {huge!r}: {phase} without a message"
            continue
        if type_ == "Integer":
            if bound in (I32_MIN, I32_MAX):
                continue  # nothing lies beyond
            outside = bound + direction
        else:
            outside = just_outside(bound, direction)
        status, phase, messages = attempt(path, name, outside)
        assert (status, phase) == (ERROR, "set"), f"{name} = {outside!r} accepted ({phase})"
        assert any(f"'{name}' = " in m and "outside its allowed range" in m for m in messages), messages


@pytest.mark.parametrize("fmu, name, value", [
    ("TrackedVehiclePlant", "m", 1e308), ("TrackedVehiclePlant", "h", 1e308), ("TrackedVehiclePlant", "mu_l", 1e308),
    ("TrackedVehiclePlant", "mu_t", 1e308), ("TrackedVehiclePlant", "g", 1e308), ("TrackedVehiclePlant", "l", 5e-324),
    ("TrackedVehiclePlant", "K", 5e-324), ("TrackedVehiclePlant", "omega0", 1e300),
    ("TrackedVehicleController", "k_p", 1e308), ("TrackedVehicleController", "k_theta", 0.0),
    ("TrackedVehicleController", "mu_t", 0.0),
])
def test_the_values_of_the_issue_are_refused_when_set(fmus, fmu, name, value):
    status, phase, messages = attempt(fmus[fmu], name, value)
    assert (status, phase) == (ERROR, "set") and any(f"'{name}'" in m for m in messages), (phase, messages)


def test_a_non_finite_command_fails_the_controller_step(controller_fmu):
    fmu = Fmu(controller_fmu, instance_name="huge")
    fmu.initialize()
    fmu.step(1e-3)
    fmu.set(v=-1e308)
    assert status_of(fmu.slave.doStep, fmu.time, 1e-3) == DISCARD
    assert any("not finite" in m for m in fmu.errors()), fmu.errors()
    fmu.free()


def test_a_non_finite_diagnostic_output_behind_finite_commands_fails_the_call(controller_fmu):
    # Found by the random call sequences (tests/call_sequences.py, seed 141): a lateral velocity of
    # -1e308 fed back in initialization mode with k_y = 1 left the traction-limited commands finite,
    # but F_l_demand infinite behind fmi2OK.
    fmu = Fmu(controller_fmu, instance_name="overflow")
    fmu.setup(k_y=1.0)
    fmu.enter_initialization()
    fmu.set(v_lat=-1e308)
    assert status_of(fmu.slave.exitInitializationMode) == ERROR
    assert any("not finite" in m and "initialization mode" in m for m in fmu.errors()), fmu.errors()
    fmu.slave.freeInstance()
    fmu.slave = None


def test_zero_and_small_inertia(plant_fmu):
    status, phase, _ = attempt(plant_fmu, "I", 0.0)
    assert (status, phase) == (OK, "ok")
    # positive but below 1e-3: refused where it is set, naming I (issue 19 item 5)
    status, phase, messages = attempt(plant_fmu, "I", 1e-6)
    assert (status, phase) == (ERROR, "set") and any("yaw inertia I" in m for m in messages), messages


# -- the yaw inertia ----------------------------------------------------------

def box(m, l=5.0, b=1.1):
    return m * (l * l + b * b) / 12.0


@pytest.mark.parametrize("which", ["plant", "controller"])
def test_inertia_follows_m_l_b_unless_set(plant_fmu, controller_fmu, which):
    path = plant_fmu if which == "plant" else controller_fmu
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    assert float(by_name["I"].start) == 0.0 and "derived from m, l and b" in by_name["I"].description
    assert by_name["I_effective"].causality == "calculatedParameter" and by_name["I_effective"].start is None
    for params, want in [({}, box(3700.0)), ({"m": 4440.0}, box(4440.0)), ({"m": 4440.0, "l": 4.0}, box(4440.0, l=4.0)),
                         ({"m": 4440.0, "I": 9000.0}, 9000.0)]:
        fmu = Fmu(path, instance_name="inertia")
        fmu.setup(**params)
        fmu.enter_initialization()
        assert fmu.get("I_effective") == pytest.approx(want, rel=1e-15), params
        fmu.exit_initialization()
        assert fmu.get("I_effective") == pytest.approx(want, rel=1e-15), params
        fmu.free()
    assert box(3700.0) == pytest.approx(8081.416666666667, rel=1e-15)  # the paper's default run is unchanged


def yaw_rate_after(plant_fmu, **params):
    """Yaw rate after 10 ms of a pure moment (F_l = -F_r = 10 kN, no friction) from rest."""
    fmu = Fmu(plant_fmu, instance_name="moment")
    fmu.initialize(actuation=1, mu_t=0.0, mu_l=0.0, F_l_cmd=1e4, F_r_cmd=-1e4, **params)
    for _ in range(10):
        fmu.step(1e-3)
    omega = fmu.get("omega")
    fmu.free()
    return omega


def test_a_heavier_plant_turns_slower_under_the_same_moment(plant_fmu):
    light = yaw_rate_after(plant_fmu)
    heavy = yaw_rate_after(plant_fmu, m=4440.0)
    assert light == pytest.approx(2e4 * 0.55 * 0.01 / box(3700.0), rel=1e-9)
    assert heavy / light == pytest.approx(3700.0 / 4440.0, rel=1e-9)
    assert yaw_rate_after(plant_fmu, m=4440.0, I=box(3700.0)) == pytest.approx(light, rel=1e-9)


# -- enumerations -------------------------------------------------------------

ENUMERATIONS = [("TrackedVehiclePlant", "actuation", "Actuation", {"sprocket_speed": 0, "force": 1}),
                ("TrackedVehicleController", "trajectory", "Trajectory", {"circle": 0, "waypoints": 1})]


@pytest.mark.parametrize("fmu, name, type_name, items", ENUMERATIONS, ids=[e[1] for e in ENUMERATIONS])
def test_enumerations_are_declared_and_set_with_integers(fmus, fmu, name, type_name, items):
    path = fmus[fmu]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}[name]
    assert v.type == "Enumeration" and v.declaredType.name == type_name
    assert {i.name: int(i.value) for i in v.declaredType.items} == items
    assert int(v.start) == 0
    for item, value in items.items():
        for given in (value, item):  # the integer users had, or the item's name
            f = Fmu(path, instance_name="enum")
            f.setup(**{name: given})
            f.enter_initialization()
            assert f.slave.getInteger([v.valueReference]) == [value]
            f.free()
    f = Fmu(path, instance_name="enum")
    f.slave.setupExperiment(startTime=0.0)
    assert status_of(f.slave.setInteger, [v.valueReference], [2]) == ERROR
    listing = ", ".join(f"{value} ({item})" for item, value in items.items())
    assert any(f"'{name}' = 2 is not an item of its enumeration {type_name}: {listing}" in m for m in f.errors()), f.errors()
    f.free()


def test_simulate_fmu_sets_enumerations(plant_fmu, controller_fmu):
    forces = simulate_fmu(str(plant_fmu), start_values={"actuation": 1, "F_l_cmd": 2e4, "F_r_cmd": 2e4},
                          stop_time=1.0, output=["v"])
    assert forces["v"][-1] > 1.0
    path = simulate_fmu(str(controller_fmu), start_values={"trajectory": 1}, stop_time=0.1, output=["x_ref", "v_ref_t"])
    circle = simulate_fmu(str(controller_fmu), stop_time=0.1, output=["x_ref", "v_ref_t"])
    assert path["v_ref_t"][0] == pytest.approx(0.0, abs=1e-12)  # a waypoint path starts at rest
    assert circle["v_ref_t"][0] == pytest.approx(8.0)


# -- default experiments ------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
def test_default_experiment_uses_the_design_step(fmus, name):
    exp = read_model_description(str(fmus[name])).defaultExperiment
    assert float(exp.stepSize) == 0.001 and float(exp.stopTime) > 0.0


def test_the_plant_alone_turns_in_its_default_experiment(plant_fmu):
    result = simulate_fmu(str(plant_fmu), output=["x", "y", "theta", "v", "omega"])
    assert result["time"][-1] == pytest.approx(10.0)
    # fmpy keeps at most ~1000 output points, so it communicates every 16 ms over 10 s; the
    # plant's result does not depend on the communication step
    assert np.diff(result["time"]).max() <= 0.016 + 1e-9
    # the paper's steady turn: about 8 m/s, clockwise at about 0.8 rad/s
    assert result["v"][-1] == pytest.approx(8.0, rel=0.1)
    assert -1.0 < result["omega"][-1] < -0.6
    assert result["theta"][-1] < -2 * math.pi * 0.9  # more than most of a full circle


def test_the_controller_alone_commands_the_paper_turn(controller_fmu):
    result = simulate_fmu(str(controller_fmu), output=["x_ref", "y_ref", "omega_l_cmd", "omega_r_cmd"])
    assert result["time"][-1] == pytest.approx(10.0)
    assert np.all(np.isfinite(result["omega_l_cmd"])) and np.all(np.isfinite(result["omega_r_cmd"]))
    radius = np.hypot(result["x_ref"], result["y_ref"] + 10.0)  # the reference circle: 10 m about (0, -10)
    assert np.allclose(radius, 10.0, atol=1e-6)


def test_the_estimator_alone_runs_on_zero_sensors(estimator_fmu):
    result = simulate_fmu(str(estimator_fmu), output=["x", "y", "theta", "v", "omega"])
    assert result["time"][-1] == pytest.approx(10.0)
    for name in ["x", "y", "theta", "v", "omega"]:
        assert np.all(np.isfinite(result[name])), name
