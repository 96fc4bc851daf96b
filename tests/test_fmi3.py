"""The FMI 3.0 Co-Simulation archives (dist/fmi3/<Model>.fmu): valid for fmpy, the same
interface as the 2.0 archives, the same numbers in the loop, and bad input refused with a
logged reason, never a crash."""

import ctypes
import dataclasses
import math
import re
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy import fmi3, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import DIST, fmu_path
from tracked_fmus import scenarios as S
from tracked_fmus.cosim import Fmu, status_of

MODELS = ("TrackedVehiclePlant", "TrackedVehicleController", "TrackedVehicleEstimator")
ERROR, DISCARD = 3, 2
#: FMI 3.0 type of each FMI 2.0 type of the same variable.
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration"}


def fmi3_path(name: str):
    path = DIST / "fmi3" / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build.sh first (scripts/test.sh does)")
    return path


@pytest.fixture(scope="module")
def fmus3():
    for name in MODELS:
        fmi3_path(name)
    return DIST / "fmi3"


@pytest.mark.parametrize("name", MODELS)
def test_each_archives_documentation_names_its_own_version_and_types(name):
    pages = {}
    for version, path in (("2.0", fmu_path(name)), ("3.0", fmi3_path(name))):
        with zipfile.ZipFile(path) as z:
            pages[version] = z.read("documentation/index.html").decode()
    interfaces = "Co-Simulation and Model Exchange" if name == "TrackedVehiclePlant" else "Co-Simulation,"
    assert f"FMI 2.0 {interfaces}" in pages["2.0"] and "GUID" in pages["2.0"]
    assert f"FMI 3.0 {interfaces}" in pages["3.0"] and "instantiation token" in pages["3.0"]
    # the variable table's type column, in each version's names
    for version, present, absent in (("2.0", ("Real",), ("Float64", "Int32")), ("3.0", ("Float64",), ("Real", "Integer"))):
        cells = set(re.findall(r"</td><td>([A-Za-z0-9]*)</td><td>", pages[version]))
        assert set(present) <= cells and not set(absent) & cells, (version, sorted(cells))
    # the rest is the same page
    strip = lambda page: re.sub(r"<td>(Float64|Real|Int32|Integer)</td>", "<td>T</td>", page.split("Default experiment")[1])  # noqa: E731
    assert strip(pages["2.0"]) == strip(pages["3.0"])


@pytest.mark.parametrize("name", MODELS)
def test_the_archive_is_valid_and_has_the_interface_of_the_2_0_archive(name):
    path = fmi3_path(name)
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert f"binaries/x86_64-linux/{name}.so" in names, names
    assert "modelDescription.xml" in names and "documentation/index.html" in names
    md3, md2 = read_model_description(str(path)), read_model_description(str(fmu_path(name)))
    assert md3.fmiVersion == "3.0" and md3.guid == md2.guid, "the instantiation token is the 2.0 GUID"
    v3 = {v.name: v for v in md3.modelVariables}
    (time,) = [v for v in md3.modelVariables if v.causality == "independent"]
    assert (time.name, time.type, time.unit) == ("time", "Float64", "s")
    assert time.valueReference == len(md2.modelVariables), "time: one past the last value reference"
    assert set(v3) == {v.name for v in md2.modelVariables} | {"time"}
    for v in md2.modelVariables:
        w = v3[v.name]
        assert (w.valueReference, w.causality, w.variability, w.initial) == (
            v.valueReference, v.causality, v.variability, v.initial), v.name
        assert w.type == TYPES[v.type], v.name
        assert (w.unit, w.min, w.max, w.start) == (v.unit, v.min, v.max, v.start), v.name
        if v.type == "Enumeration":
            assert [(i.name, i.value) for i in w.declaredType.items] == [(i.name, i.value) for i in v.declaredType.items]
    assert [u.variable.name for u in md3.outputs] == [u.variable.name for u in md2.outputs]
    for u3, u2 in zip(md3.outputs + md3.initialUnknowns, md2.outputs + md2.initialUnknowns):
        assert u3.variable.name == u2.variable.name
        names = lambda deps: None if deps is None else sorted(d.name for d in deps)  # noqa: E731
        assert names(u3.dependencies) == names(u2.dependencies), u3.variable.name
    assert {u.name for u in md3.unitDefinitions} >= {u.name for u in md2.unitDefinitions}


# The paper's turn (plant + controller, perfect feedback) and the noisy three-unit loop, 10 s.
LOOPS = ["B_engineered_real_plant", "D_estimated_paper_noisy"]


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
@pytest.mark.parametrize("scenario", LOOPS)
def test_the_3_0_loop_computes_what_the_2_0_loop_computes(fmus, fmus3, scenario, master):
    sc = dataclasses.replace(S.SCENARIOS[scenario], t_end=10.0)
    two, three = S.simulate(fmus, sc, master=master), S.simulate(fmus3, sc, master=master)
    assert two["failure"] is None and three["failure"] is None
    assert two.keys() == three.keys() and len(two["time"]) == 10001
    for column in two.keys() - {"failure"}:
        a, b = np.asarray(two[column]), np.asarray(three[column])
        scale = np.maximum(np.abs(a), np.finfo(float).tiny)
        assert np.all(np.abs(a - b) <= 1e-12 * scale), column  # the goal; the runs are bit-identical


def test_fmpys_own_master_runs_the_3_0_plant_as_the_2_0_one():
    runs = [simulate_fmu(str(path), stop_time=1.0, step_size=1e-3, output_interval=1e-3, output=["x", "y", "theta"],
                         start_values={"omega_l_cmd": 8.0, "omega_r_cmd": 7.0})
            for path in (fmu_path("TrackedVehiclePlant"), fmi3_path("TrackedVehiclePlant"))]
    assert len(runs[1]) == 1001 and runs[1]["x"][-1] > 1.0
    for name in ("x", "y", "theta"):
        assert np.array_equal(runs[0][name], runs[1][name]), name


def plant3(initialized=True):
    fmu = Fmu(fmi3_path("TrackedVehiclePlant"), instance_name="bad3")
    if initialized:
        fmu.initialize()
    return fmu


def serialized(fmu):
    state = fmu.slave.getFMUState()
    data = fmu.slave.serializeFMUState(state)
    fmu.slave.freeFMUState(state)
    return bytes(data)


def corrupt(fmu):
    data = bytearray(serialized(fmu))
    data[len(data) // 2] ^= 0x55
    return bytes(data)


def time_vr(fmu):
    return fmu.vr("time")


# (case, initialized?, action, message that must be logged): the cases of test_bad_input.py in
# FMI 3.0 terms, and those of 3.0's own (types, time, nValues, Event Mode).
CASES = [
    ("NaN input", True, lambda f: f.slave.setFloat64([f.vr("omega_l_cmd")], [math.nan]), "fmi3SetFloat64: 'omega_l_cmd' = NaN rejected: values must be finite"),
    ("bad value last of several", True, lambda f: f.slave.setFloat64([f.vr("omega_l_cmd"), f.vr("omega_r_cmd")], [5.0, -math.inf]), "'omega_r_cmd' = -inf rejected"),
    ("unknown value reference", True, lambda f: f.slave.getFloat64([99999]), "fmi3GetFloat64: unknown value reference 99999"),
    ("wrong type", True, lambda f: f.slave.getFloat64([f.vr("actuation")]), "'actuation', a Int64 (an Enumeration), not a Float64"),
    ("enumeration as Int32", False, lambda f: f.slave.setInt32([f.vr("actuation")], [1]), "fmi3SetInt32: value reference"),
    ("set an output", True, lambda f: f.slave.setFloat64([f.vr("x")], [1.0]), "fmi3SetFloat64: cannot set 'x' in state StepMode: it is an output"),
    ("set time", True, lambda f: f.slave.setFloat64([time_vr(f)], [1.0]), "'time', the independent variable"),
    ("fixed parameter after init", True, lambda f: f.slave.setFloat64([f.vr("m")], [4000.0]), "set only before fmi3ExitInitializationMode"),
    ("parameter below range", False, lambda f: f.slave.setFloat64([f.vr("m")], [-1.0]), "'m' = -1 is outside its allowed range [1, 1000000]"),
    ("integer out of range", False, lambda f: f.slave.setInt32([f.vr("seed")], [-1]), "'seed' = -1 is outside its allowed range [0, 2147483647]"),
    ("not an enumeration item", False, lambda f: f.slave.setInt64([f.vr("actuation")], [2]), "'actuation' = 2 is not an item of its enumeration Actuation"),
    ("enumeration beyond 32 bits", False, lambda f: f.slave.setInt64([f.vr("actuation")], [2**40]), "no item of any enumeration"),
    ("nValues differs", True, lambda f: f.slave.getFloat64([f.vr("x")], nValues=2), "nValues = 2 differs from nValueReferences = 1"),
    ("a type without variables", True, lambda f: f.slave.getInt8([0]), "fmi3GetInt8: value reference 0 is no Int8 variable"),
    ("step before initialization", False, lambda f: f.slave.doStep(0.0, 1e-3), "fmi3DoStep: not allowed in state Instantiated"),
    ("exit without enter", False, lambda f: f.slave.exitInitializationMode(), "fmi3ExitInitializationMode: not allowed in state Instantiated"),
    ("get in instantiated", False, lambda f: f.slave.getFloat64([f.vr("x")]), "fmi3GetFloat64: not allowed in state Instantiated"),
    ("enter initialization twice", True, lambda f: f.slave.enterInitializationMode(), "fmi3EnterInitializationMode: not allowed in state StepMode"),
    ("stop before start", False, lambda f: f.slave.enterInitializationMode(startTime=1.0, stopTime=0.5), "fmi3EnterInitializationMode: stopTime 0.5 is before startTime 1"),
    ("time mismatch", True, lambda f: f.slave.doStep(5.0, 1e-3), "fmi3DoStep: currentCommunicationPoint 5 does not match the FMU's time 0"),
    ("negative step", True, lambda f: f.slave.doStep(0.0, -1e-3), "communicationStepSize -0.001 must be positive"),
    ("zero step", True, lambda f: f.slave.doStep(0.0, 0.0), "communicationStepSize 0 must be positive"),
    ("corrupt serialized state", True, lambda f: f.slave.deserializeFMUState(corrupt(f)), "corrupt (checksum mismatch)"),
    ("foreign bytes as state", True, lambda f: f.slave.deserializeFMUState(b"certainly not an FMU state"), "bad magic"),
    ("truncated state", True, lambda f: f.slave.deserializeFMUState(serialized(f)[:20]), "truncated"),
    ("output derivatives", True, lambda f: f.slave.getOutputDerivatives([f.vr("x")], [1]), "fmi3GetOutputDerivatives is not supported"),
    ("event mode", True, lambda f: f.slave.enterEventMode(), "fmi3EnterEventMode is not supported: hasEventMode is false"),
    ("configuration mode", True, lambda f: f.slave.fmi3EnterConfigurationMode(f.slave.component), "no structural parameters"),
]


@pytest.mark.parametrize("case, initialized, action, message", CASES, ids=[c[0] for c in CASES])
def test_bad_call_is_refused_with_a_message_and_the_instance_carries_on(case, initialized, action, message):
    fmu = plant3(initialized)
    before = fmu.get("omega_l_cmd") if initialized else None
    assert status_of(action, fmu) == ERROR
    assert any(message in m for m in fmu.errors()), f"{message!r} not in {fmu.errors()}"
    if initialized:
        assert fmu.get("omega_l_cmd") == before, "a refused call changes nothing"
        fmu.set(omega_l_cmd=3.0, omega_r_cmd=3.0)
        fmu.step(1e-3)  # still usable
        assert fmu.get("v") > 0 and fmu.slave.getFloat64([time_vr(fmu)]) == [1e-3]
    else:
        fmu.enter_initialization()
        fmu.exit_initialization()
    fmu.free()


def test_states_restore_the_run_and_serialize_and_2_0_instances_are_not_3_0_ones():
    fmu = plant3()
    fmu.set(omega_l_cmd=8.0, omega_r_cmd=7.0)
    state = fmu.slave.getFMUState()
    blob = fmu.slave.serializeFMUState(state)
    for _ in range(50):
        fmu.step(1e-3)
    after = fmu.get("x", "y", "theta")
    for restore in (lambda: fmu.slave.setFMUState(state), lambda: fmu.slave.setFMUState(fmu.slave.deserializeFMUState(blob))):
        restore()
        fmu.time = 0.0
        assert fmu.slave.getFloat64([time_vr(fmu)]) == [0.0]
        for _ in range(50):
            fmu.step(1e-3)
        assert fmu.get("x", "y", "theta") == after
    # an FMI 2.0 instance of the same library is refused by the 3.0 functions, and the reverse
    two = Fmu(fmu_path("TrackedVehiclePlant"), instance_name="two")
    dll = fmu.slave.dll  # fmpy declared the argument types of the fmi3 functions, not of the fmi2 ones
    assert dll.fmi3Terminate(two.slave.component) == ERROR
    assert any("fmi3Terminate: this instance of TrackedVehiclePlant is not an FMI 3.0 instance" in m
               for m in two.errors()), two.errors()
    assert dll.fmi2Terminate(ctypes.c_void_p(fmu.slave.component)) == ERROR
    two.free()
    fmu.free()


def test_instantiation_refusals_are_logged():
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        Fmu(fmi3_path("TrackedVehiclePlant"), guid="{00000000-0000-0000-0000-000000000000}", messages=messages)
    assert any("instantiationToken mismatch" in m.message for m in messages), messages
    fmu = plant3()
    dll, md = fmu.slave.dll, fmu.description
    log = fmu.slave.logMessage
    dll.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    dll.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    token = md.guid.encode()
    event_mode = dll.fmi3InstantiateCoSimulation(b"ev", token, None, ctypes.c_bool(False), ctypes.c_bool(False),
                                                 ctypes.c_bool(True), ctypes.c_bool(False), None, ctypes.c_size_t(0),
                                                 None, log, fmu.slave.intermediateUpdate)
    assert event_mode is None
    assert any("eventModeUsed is true" in m for m in fmu.errors()), fmu.errors()
    fmu.free()
    # The plant offers Model Exchange (tests/test_model_exchange.py); the controller, without
    # continuous states, refuses it.
    controller = Fmu(fmi3_path("TrackedVehicleController"), instance_name="c3")
    dll = controller.slave.dll
    dll.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    me = dll.fmi3InstantiateModelExchange(b"me", controller.description.guid.encode(), None, ctypes.c_bool(False),
                                          ctypes.c_bool(False), None, controller.slave.logMessage)
    assert me is None
    assert any("implements Co-Simulation only" in m for m in controller.errors()), controller.errors()
    controller.free()


def test_null_pointers_are_refused():
    fmu = plant3()
    dll, c = fmu.slave.dll, fmu.slave.component
    n = ctypes.c_size_t
    assert dll.fmi3GetFloat64(c, None, n(1), None, n(1)) == ERROR
    assert any("argument 'valueReferences' is NULL but its size is 1" in m for m in fmu.errors())
    vr = (ctypes.c_uint32 * 1)(fmu.vr("x"))
    assert dll.fmi3GetFloat64(c, vr, n(1), None, n(1)) == ERROR
    assert dll.fmi3SetFloat64(c, None, n(1), None, n(1)) == ERROR
    assert dll.fmi3GetFloat64(c, None, n(0), None, n(0)) == 0, "no value references with NULL is fine"
    assert dll.fmi3GetFMUState(c, None) == ERROR
    assert dll.fmi3SetFMUState(c, None) == ERROR
    assert dll.fmi3SerializedFMUStateSize(c, None, None) == ERROR
    flags = [ctypes.c_bool() for _ in range(3)]
    assert dll.fmi3DoStep(c, ctypes.c_double(0.0), ctypes.c_double(1e-3), ctypes.c_bool(True),
                          *(ctypes.byref(f) for f in flags), None) == ERROR
    assert any("argument 'lastSuccessfulTime' is NULL" in m for m in fmu.errors()), fmu.errors()
    assert dll.fmi3DoStep(None, ctypes.c_double(0.0), ctypes.c_double(1e-3), ctypes.c_bool(True), None, None, None,
                          None) == ERROR
    fmu.free()


def test_a_discarded_step_is_reported_and_the_instance_then_only_restores_or_terminates():
    """The estimator discards the step that sees a reading far out of range (as in
    test_estimator.py): fmi3Discard with lastSuccessfulTime at the step's start, the outputs as
    before; then the standard's StepDiscarded: no further step until an FMU state is set."""
    fmu = Fmu(fmi3_path("TrackedVehicleEstimator"), instance_name="discard")
    fmu.setup(h_design=10.0)  # extrapolated over the 10 s step, the reading blows the estimate up
    fmu.initialize()
    fmu.step(1e-3)
    state = fmu.slave.getFMUState()
    good = fmu.get("x", "y", "theta", "v", "v_lat", "omega")
    fmu.set(acc3_y=1000.0)
    flags = [ctypes.c_bool(True) for _ in range(3)]
    last = ctypes.c_double(-1.0)
    status = fmu.slave.dll.fmi3DoStep(fmu.slave.component, ctypes.c_double(1e-3), ctypes.c_double(10.0),
                                      ctypes.c_bool(True), *(ctypes.byref(f) for f in flags), ctypes.byref(last))
    assert status == DISCARD and last.value == 1e-3 and not any(f.value for f in flags)
    assert fmu.get("x", "y", "theta", "v", "v_lat", "omega") == good, "outputs as before, all finite"
    assert status_of(fmu.slave.doStep, 1e-3, 1e-3) == ERROR
    assert any("fmi3DoStep: not allowed in state StepDiscarded" in m for m in fmu.errors()), fmu.errors()
    fmu.slave.setFMUState(state)  # back in Step Mode, at 1 ms
    fmu.slave.doStep(1e-3, 1e-3)
    fmu.slave.freeFMUState(state)
    fmu.free()


def test_the_importer_survives_a_barrage_of_null_calls():
    """Every FMI 3.0 function with a NULL instance, in a separate process: a crash there shows
    as a signal, not as a dead test run."""
    path = fmi3_path("TrackedVehiclePlant")
    script = textwrap.dedent(f"""
        import ctypes
        from tracked_fmus.cosim import Fmu
        fmu = Fmu({str(path)!r})
        dll = ctypes.CDLL(fmu.slave.dll._name)  # fresh function objects, no argtypes
        header = {FUNCTIONS!r}
        for name in header:
            if name in ("fmi3GetVersion", "fmi3FreeInstance") or name.startswith("fmi3Instantiate"):
                continue
            status = getattr(dll, name)(None, 0, 0, 0, 0, 0, 0, 0, 0)
            assert status == 3, (name, status)
        dll.fmi3FreeInstance(None)
        print("survived", len(header))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "survived" in done.stdout


#: Every function of fmi3Functions.h (FMI 3.0): each must be a symbol of the library.
FUNCTIONS = """
fmi3GetVersion fmi3SetDebugLogging fmi3InstantiateModelExchange fmi3InstantiateCoSimulation
fmi3InstantiateScheduledExecution fmi3FreeInstance fmi3EnterInitializationMode fmi3ExitInitializationMode
fmi3EnterEventMode fmi3Terminate fmi3Reset fmi3GetFloat32 fmi3GetFloat64 fmi3GetInt8 fmi3GetUInt8 fmi3GetInt16
fmi3GetUInt16 fmi3GetInt32 fmi3GetUInt32 fmi3GetInt64 fmi3GetUInt64 fmi3GetBoolean fmi3GetString fmi3GetBinary
fmi3GetClock fmi3SetFloat32 fmi3SetFloat64 fmi3SetInt8 fmi3SetUInt8 fmi3SetInt16 fmi3SetUInt16 fmi3SetInt32
fmi3SetUInt32 fmi3SetInt64 fmi3SetUInt64 fmi3SetBoolean fmi3SetString fmi3SetBinary fmi3SetClock
fmi3GetNumberOfVariableDependencies fmi3GetVariableDependencies fmi3GetFMUState fmi3SetFMUState fmi3FreeFMUState
fmi3SerializedFMUStateSize fmi3SerializeFMUState fmi3DeserializeFMUState fmi3GetDirectionalDerivative
fmi3GetAdjointDerivative fmi3EnterConfigurationMode fmi3ExitConfigurationMode fmi3GetIntervalDecimal
fmi3GetIntervalFraction fmi3GetShiftDecimal fmi3GetShiftFraction fmi3SetIntervalDecimal fmi3SetIntervalFraction
fmi3SetShiftDecimal fmi3SetShiftFraction fmi3EvaluateDiscreteStates fmi3UpdateDiscreteStates
fmi3EnterContinuousTimeMode fmi3CompletedIntegratorStep fmi3SetTime fmi3SetContinuousStates
fmi3GetContinuousStateDerivatives fmi3GetEventIndicators fmi3GetContinuousStates fmi3GetNominalsOfContinuousStates
fmi3GetNumberOfEventIndicators fmi3GetNumberOfContinuousStates fmi3EnterStepMode fmi3GetOutputDerivatives
fmi3DoStep fmi3ActivateModelPartition
""".split()


@pytest.mark.parametrize("name", MODELS)
def test_every_function_of_the_header_is_exported(name):
    fmu = Fmu(fmi3_path(name), instance_name="symbols")
    missing = [f for f in FUNCTIONS if not hasattr(fmu.slave.dll, f)]
    assert missing == [] and len(FUNCTIONS) == 75
    wrapped = {n for cls in (fmi3._FMU3, fmi3.FMU3Slave, fmi3.FMU3Model) for n in dir(cls) if n.startswith("fmi3")}
    assert wrapped <= set(FUNCTIONS), "every function fmpy wraps is listed"
    fmu.free()
