"""Bad input from the importer's side, through fmpy's low-level API: each
case asserts the status, the logged message, and that the instance (and the
process) carries on."""

import ctypes
import math
import subprocess
import sys
import textwrap

import pytest

from conftest import ROOT
from tracked_fmus.cosim import Fmu, status_of

ERROR, DISCARD = 3, 2


def plant(plant_fmu, initialized=True):
    fmu = Fmu(plant_fmu, instance_name="bad")
    if initialized:
        fmu.initialize()
    else:
        fmu.slave.setupExperiment(startTime=0.0)
    return fmu


# (case, initialized?, action, message that must be logged)
CASES = [
    ("NaN input", True, lambda f: f.slave.setReal([f.vr("omega_l_cmd")], [math.nan]), "'omega_l_cmd' = NaN rejected: values must be finite"),
    ("infinite input", True, lambda f: f.slave.setReal([f.vr("F_l_cmd")], [math.inf]), "'F_l_cmd' = inf rejected"),
    ("bad value last of several", True, lambda f: f.slave.setReal([f.vr("omega_l_cmd"), f.vr("omega_r_cmd")], [5.0, -math.inf]), "'omega_r_cmd' = -inf rejected"),
    ("unknown value reference", True, lambda f: f.slave.getReal([99999]), "unknown value reference 99999"),
    ("wrong base type", True, lambda f: f.slave.getReal([f.vr("actuation")]), "'actuation', a Integer, not a Real"),
    ("set an output", True, lambda f: f.slave.setReal([f.vr("x")], [1.0]), "cannot set 'x'"),
    ("fixed parameter after init", True, lambda f: f.slave.setReal([f.vr("m")], [4000.0]), "can be set only before fmi2ExitInitializationMode"),
    ("parameter below range", False, lambda f: f.slave.setReal([f.vr("m")], [-1.0]), "'m' = -1 is outside its allowed range [1, 1000000]"),
    ("parameter above range", False, lambda f: f.slave.setReal([f.vr("phi")], [2.0]), "'phi' = 2 is outside its allowed range [0, 1.5]"),
    ("integer out of range", False, lambda f: f.slave.setInteger([f.vr("seed")], [-1]), "'seed' = -1 is outside its allowed range [0, 2147483647]"),
    ("not an enumeration item", False, lambda f: f.slave.setInteger([f.vr("actuation")], [2]), "'actuation' = 2 is not an item of its enumeration Actuation: 0 (sprocket_speed), 1 (force)"),
    ("step before initialization", False, lambda f: f.slave.doStep(0.0, 1e-3), "fmi2DoStep: illegal call sequence"),
    ("exit without enter", False, lambda f: f.slave.exitInitializationMode(), "fmi2ExitInitializationMode: illegal call sequence"),
    ("get in instantiated", False, lambda f: f.slave.getReal([f.vr("x")]), "fmi2GetReal: illegal call sequence"),
    ("setup after init", True, lambda f: f.slave.setupExperiment(startTime=0.0), "fmi2SetupExperiment: illegal call sequence"),
    ("time mismatch", True, lambda f: f.slave.doStep(5.0, 1e-3), "currentCommunicationPoint 5 does not match the FMU's time 0"),
    ("negative step", True, lambda f: f.slave.doStep(0.0, -1e-3), "communicationStepSize -0.001 must be positive"),
    ("zero step", True, lambda f: f.slave.doStep(0.0, 0.0), "communicationStepSize 0 must be positive"),
    ("corrupt serialized state", True, lambda f: f.slave.deSerializeFMUstate(corrupt(f)), "corrupt (checksum mismatch)"),
    ("foreign bytes as state", True, lambda f: f.slave.deSerializeFMUstate(b"certainly not an FMU state"), "bad magic"),
    ("truncated state", True, lambda f: f.slave.deSerializeFMUstate(serialized(f)[:20]), "truncated"),
    ("derivatives not supported", True, lambda f: f.slave.getRealOutputDerivatives([f.vr("x")], [1]), "fmi2GetRealOutputDerivatives is not supported"),
]


def serialized(fmu):
    state = fmu.slave.getFMUstate()
    data = fmu.slave.serializeFMUstate(state)
    fmu.slave.freeFMUstate(state)
    return bytes(data)


def corrupt(fmu):
    data = bytearray(serialized(fmu))
    data[len(data) // 2] ^= 0x55
    return bytes(data)


@pytest.mark.parametrize("case, initialized, action, message", CASES, ids=[c[0] for c in CASES])
def test_bad_call_is_refused_with_a_message_and_the_instance_carries_on(plant_fmu, case, initialized, action, message):
    fmu = plant(plant_fmu, initialized)
    before = fmu.get("omega_l_cmd") if initialized else None
    assert status_of(action, fmu) == ERROR
    assert any(message in m for m in fmu.errors()), f"{message!r} not in {fmu.errors()}"
    if initialized:
        assert fmu.get("omega_l_cmd") == before, "a refused call changes nothing"
        fmu.set(omega_l_cmd=3.0, omega_r_cmd=3.0)
        fmu.step(1e-3)  # still usable
        assert fmu.get("v") > 0
    else:
        fmu.slave.enterInitializationMode()
        fmu.slave.exitInitializationMode()
    fmu.free()


def _acc1(fmu):
    """The start values of accelerometer 1's mounting point (acc1_px, acc1_py)."""
    return {f"acc2_{axis}": float(fmu.variables[f"acc1_{axis}"].start) for axis in ("px", "py")}


@pytest.mark.parametrize("case, values, why", [
    # each within its range, but accelerometer 2 mounted where accelerometer 1 is
    ("coincident accelerometers", _acc1, "accelerometers 1 and 2 coincide"),
    ("rtol", lambda f: {"rtol": 1e-6}, None),  # accepted: a control case
])
def test_parameters_are_checked_as_a_whole_at_exit_initialization(plant_fmu, case, values, why):
    fmu = plant(plant_fmu, initialized=False)
    good = {name: float(fmu.variables[name].start) for name in values(fmu)}
    fmu.set(**values(fmu))
    fmu.slave.enterInitializationMode()
    if why is None:
        fmu.slave.exitInitializationMode()
        fmu.free()
        return
    assert status_of(fmu.slave.exitInitializationMode) == ERROR
    assert any(why in m and "fmi2ExitInitializationMode" in m for m in fmu.errors()), fmu.errors()
    fmu.set(**good)
    fmu.slave.exitInitializationMode()  # corrected, it goes on
    fmu.free()


@pytest.mark.parametrize("which", ["plant", "controller"])
@pytest.mark.parametrize("value", [5e-324, 1e-6])
def test_a_positive_inertia_below_its_minimum_is_refused_where_it_is_set(plant_fmu, controller_fmu, which, value):
    """Issue 19 item 5: `I` = 5e-324 is within the declared [0, 1e9] (0 means "derived"), but a
    positive inertia must be at least 1e-3. It used to be accepted by fmi2SetReal, and the
    controller's outputs in initialization mode were then NaN with fmi2OK (the law divides by
    sqrt(I/m)); only fmi2ExitInitializationMode refused it. fmi2SetReal now refuses it, with the
    reason, and the instance keeps the inertia it had."""
    fmu = Fmu(plant_fmu if which == "plant" else controller_fmu, instance_name=which)
    fmu.slave.setupExperiment(startTime=0.0)
    assert status_of(lambda: fmu.set(I=value)) == ERROR
    text = {5e-324: "5e-324", 1e-6: "1e-6"}[value]
    assert any(f"fmi2SetReal: 'I' = {text} rejected: a positive yaw inertia I must be at least 1e-3 kg m^2"
               in m for m in fmu.errors()), fmu.errors()
    fmu.slave.enterInitializationMode()
    outputs = [v.name for v in fmu.description.modelVariables if v.causality == "output" and v.type == "Real"]
    values = fmu.get(*outputs)
    assert all(math.isfinite(x) for x in values), dict(zip(outputs, values))
    assert fmu.get("I") == 0.0 and fmu.get("I_effective") == 3700.0 * (5.0**2 + 1.1**2) / 12.0
    fmu.set(I=1e-3)  # the smallest positive inertia accepted
    assert fmu.get("I_effective") == 1e-3
    fmu.free()


@pytest.mark.parametrize("value, reason", [(math.nan, "must be finite"), (math.inf, "must be finite"),
                                           (-1e-3, "range"), (1.5, "range")])
def test_the_controllers_state_age_is_refused_outside_its_range(controller_fmu, value, reason):
    """`state_age` (how old the fed-back state is, s) is in [0, 1]: a value outside is refused
    where it is set, with the reason, and the controller steps on with the age it had."""
    fmu = Fmu(controller_fmu, instance_name="controller")
    fmu.initialize()
    fmu.set(state_age=0.01)
    assert status_of(lambda: fmu.set(state_age=value)) == ERROR
    assert any("state_age" in m and reason in m for m in fmu.errors()), fmu.errors()
    assert fmu.get("state_age") == 0.01
    fmu.step(0.01)
    assert all(math.isfinite(x) for x in fmu.get("omega_l_cmd", "omega_r_cmd"))
    fmu.free()


def test_an_output_the_values_set_do_not_define_is_refused_not_returned_as_nan(controller_fmu):
    """The layer's guard behind every such check: in initialization mode the controller's outputs
    are the law at the fed-back state set then, which a state far beyond anything physical makes
    overflow; fmi2GetReal then fails naming the output instead of returning NaN with fmi2OK (and
    fmi2ExitInitializationMode refuses that state)."""
    fmu = Fmu(controller_fmu, instance_name="overflow")
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    fmu.set(v=-1e308)
    assert status_of(fmu.get, "F_l_cmd") == ERROR
    assert any("fmi2GetReal: 'F_l_cmd' = " in m and "is not finite in state InitializationMode" in m
               for m in fmu.errors()), fmu.errors()
    assert math.isfinite(fmu.get("x_ref")), "an output the state set defines is still read"
    assert status_of(fmu.slave.exitInitializationMode) == ERROR
    fmu.set(v=0.0)
    assert math.isfinite(fmu.get("F_l_cmd"))
    fmu.slave.exitInitializationMode()
    fmu.free()


@pytest.mark.parametrize("name, value", [("m", 0.0), ("K", 0.0), ("l", 5e-324), ("phi", math.pi / 2), ("g", 1e308)])
def test_values_the_model_refuses_are_outside_the_declared_range(plant_fmu, name, value):
    fmu = plant(plant_fmu, initialized=False)
    assert status_of(lambda: fmu.set(**{name: value})) == ERROR
    assert any(f"'{name}' = " in m and "outside its allowed range" in m for m in fmu.errors()), fmu.errors()
    fmu.free()


def test_wrong_guid_is_refused_at_instantiation(plant_fmu):
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        Fmu(plant_fmu, guid="{00000000-0000-0000-0000-000000000000}", messages=messages)
    assert any("GUID mismatch" in m.message for m in messages), messages


def test_wrong_fmu_type_is_refused_at_instantiation(plant_fmu):
    fmu = plant(plant_fmu)
    dll = fmu.slave.dll
    dll.fmi2Instantiate.restype = ctypes.c_void_p
    md = fmu.description
    # (the plant offers Model Exchange too, fmuType 0: tests/test_model_exchange.py; 2 is no fmi2Type)
    c = dll.fmi2Instantiate(b"me", 2, md.guid.encode(), b"file:///tmp", ctypes.byref(fmu._callbacks), 0, 0)
    assert c is None
    assert any("fmuType 2 requested" in m for m in fmu.errors())
    assert dll.fmi2Instantiate(b"me", 1, md.guid.encode(), None, None, 0, 0) is None  # NULL callbacks
    fmu.free()


def test_null_pointers_are_refused(plant_fmu):
    fmu = plant(plant_fmu)
    dll, c = fmu.slave.dll, fmu.slave.component
    assert dll.fmi2GetReal(c, None, 1, None) == ERROR
    assert any("argument 'vr' is NULL but nvr = 1" in m for m in fmu.errors())
    vr = (ctypes.c_uint * 1)(fmu.vr("x"))
    assert dll.fmi2GetReal(c, vr, 1, None) == ERROR
    assert dll.fmi2SetReal(c, None, 1, None) == ERROR
    assert dll.fmi2GetReal(c, None, 0, None) == 0, "nvr = 0 with NULL is fine"
    assert dll.fmi2GetFMUstate(c, None) == ERROR
    assert dll.fmi2SetFMUstate(c, None) == ERROR
    assert dll.fmi2SerializedFMUstateSize(c, None, None) == ERROR
    assert dll.fmi2GetRealStatus(c, 2, None) == ERROR
    assert dll.fmi2DoStep(None, ctypes.c_double(0.0), ctypes.c_double(1e-3), 1) == ERROR
    fmu.free()


def test_percent_signs_in_messages_reach_the_importer_literally(plant_fmu):
    fmu = plant(plant_fmu)
    names = (ctypes.c_char_p * 1)(b"bogus%s%n%d")
    assert fmu.slave.dll.fmi2SetDebugLogging(fmu.slave.component, 1, 1, names) == ERROR
    assert any("unknown log category 'bogus%s%n%d'" in m for m in fmu.errors()), fmu.errors()
    fmu.free()


def test_status_queries(plant_fmu):
    fmu = plant(plant_fmu)
    fmu.step(1e-3)
    assert fmu.slave.getRealStatus(2) == pytest.approx(1e-3)  # fmi2LastSuccessfulTime
    assert fmu.slave.getBooleanStatus(3) is False or fmu.slave.getBooleanStatus(3) == 0  # fmi2Terminated
    assert status_of(fmu.slave.getStatus, 0) == DISCARD
    assert status_of(fmu.slave.getRealStatus, 0) == DISCARD
    fmu.free()


def test_reset_returns_to_start_values(plant_fmu):
    fmu = plant(plant_fmu, initialized=False)
    fmu.set(x0=5.0, m=4000.0)
    fmu.slave.enterInitializationMode()
    fmu.slave.exitInitializationMode()
    fmu.set(omega_l_cmd=8.0, omega_r_cmd=8.0)
    fmu.step(0.1)
    fmu.slave.reset()
    fmu.initialize()
    assert fmu.get("x") == 0.0 and fmu.get("v") == 0.0
    assert fmu.get("omega_l_cmd") == 15.12 and fmu.get("F_l_cmd") == 0.0  # the inputs' start values
    assert fmu.get("I_effective") == 3700.0 * (5.0**2 + 1.1**2) / 12.0  # back to the start mass
    fmu.free()


def test_the_importer_survives_a_barrage_of_null_calls(plant_fmu):
    """Every FMI function with a NULL instance, in a separate process: a crash
    there shows as a signal, not as a dead test run."""
    script = textwrap.dedent(f"""
        import ctypes, sys
        from tracked_fmus.cosim import Fmu
        fmu = Fmu({str(plant_fmu)!r})
        dll = ctypes.CDLL(fmu.slave.dll._name)  # fresh function objects, no argtypes
        calls = ["fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                 "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean",
                 "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString",
                 "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize",
                 "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2SetDebugLogging",
                 "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                 "fmi2GetStringStatus", "fmi2CancelStep", "fmi2GetDirectionalDerivative",
                 "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"]
        for name in calls:
            status = getattr(dll, name)(None, 0, 0, 0, 0, 0, 0, 0)
            assert status == 3, (name, status)
        getattr(dll, "fmi2FreeInstance")(None)
        print("survived", len(calls))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60,
                          cwd=str(ROOT / "tests"))
    assert done.returncode == 0, done.stderr
    assert "survived 29" in done.stdout


# -- hardening (issue 10) -----------------------------------------------------


def test_an_instance_of_another_fmu_is_refused_and_keeps_working(plant_fmu, controller_fmu):
    """A plant instance passed to the controller's functions: fmi2Error with a
    message through the plant's own logger, no crash, and the plant instance
    goes on (in a separate process: a crash shows as a signal)."""
    script = textwrap.dedent(f"""
        import ctypes
        from tracked_fmus.cosim import Fmu
        plant = Fmu({str(plant_fmu)!r}, instance_name="the plant")
        plant.initialize()
        controller = Fmu({str(controller_fmu)!r}, instance_name="the controller")
        controller.initialize()
        dll = ctypes.CDLL(controller.slave.dll._name)  # the controller's library, bare functions
        c = ctypes.c_void_p(plant.slave.component)
        statuses = []
        statuses.append(dll.fmi2DoStep(c, ctypes.c_double(0.0), ctypes.c_double(1e-3), 1))
        vr, out = (ctypes.c_uint * 1)(0), (ctypes.c_double * 1)(-1.0)
        statuses.append(dll.fmi2GetReal(c, vr, 1, out))
        assert out[0] == -1.0, out[0]
        dll.fmi2FreeInstance(c)
        print("statuses", statuses)
        for m in plant.messages:
            print("message", m.instance, "|", m.message)
        assert controller.messages == [], controller.messages
        plant.set(omega_l_cmd=3.0, omega_r_cmd=3.0)
        plant.step(1e-3)
        assert plant.get("v") > 0
        plant.free()
        controller.free()
        print("survived")
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60,
                          cwd=str(ROOT / "tests"))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "statuses [3, 3]" in done.stdout and "survived" in done.stdout
    messages = [line for line in done.stdout.splitlines() if line.startswith("message")]
    assert len(messages) == 3, messages
    for line, function in zip(messages, ["fmi2DoStep", "fmi2GetReal", "fmi2FreeInstance"]):
        assert line.startswith("message the plant |"), line
        assert (f"{function}: instance 'the plant' is an instance of TrackedVehiclePlant from another FMU "
                "library, not of TrackedVehicleController: refused") in line, line


def _state_parts(data: bytes):
    """(header, payload) of a serialized state (layout: fmi2/src/snapshot.rs)."""
    guid_len = int.from_bytes(data[12:16], "little")
    at = 16 + guid_len
    payload_len = int.from_bytes(data[at:at + 8], "little")
    return data[:at + 8], data[at + 8:at + 8 + payload_len]


def _with_checksum(header: bytes, payload: bytes) -> bytes:
    import hashlib
    body = header[:-8] + len(payload).to_bytes(8, "little") + payload
    return body + hashlib.sha256(body).digest()


def _replace(payload: bytes, old: float, new: float, last_only=False) -> bytes:
    import struct
    old_b, new_b = struct.pack("<d", old), struct.pack("<d", new)
    assert old_b in payload, old
    if last_only:
        at = payload.rindex(old_b)
        return payload[:at] + new_b + payload[at + 8:]
    return payload.replace(old_b, new_b)


@pytest.mark.parametrize("case, edit, message", [
    # the running plant's copy of rtol (the last one in the payload) made NaN: the model's finite check
    ("NaN in the plant's state", lambda p: _replace(p, 1.2345e-7, math.nan, last_only=True), "plant.plant.tol.rtol = NaN is not finite"),
    # the parameter itself out of its declared range: the layer's check
    ("parameter out of range", lambda p: _replace(p, 1.2345e-7, 0.5), "'rtol' = 0.5 is outside its allowed range"),
    # an inverted range: the internal step bounds h_min > h_max
    ("inverted range", lambda p: _replace(p, 1e-14, 2.0), "h_max = 1 must be >= h_min = 2"),
    # a running plant that does not carry the FMU's parameters
    ("broken invariant", lambda p: _replace(p, 1.2345e-7, 1e-6, last_only=True), "parameters differ"),
])
def test_a_crafted_state_with_a_valid_checksum_is_refused(plant_fmu, case, edit, message):
    fmu = plant(plant_fmu, initialized=False)
    fmu.set(rtol=1.2345e-7)
    fmu.slave.enterInitializationMode()
    fmu.slave.exitInitializationMode()
    fmu.set(omega_l_cmd=3.0, omega_r_cmd=3.0)
    fmu.step(1e-3)
    good = serialized(fmu)
    header, payload = _state_parts(good)
    assert _with_checksum(header, payload) == good
    bad = _with_checksum(header, edit(payload))
    before = fmu.get("x", "v", "omega")
    assert status_of(fmu.slave.deSerializeFMUstate, bad) == ERROR
    assert any("fmi2DeSerializeFMUstate: serialized FMU state refused" in m and message in m
               for m in fmu.errors()), fmu.errors()
    assert fmu.get("x", "v", "omega") == before, "the instance keeps its state"
    fmu.step(1e-3)
    state = fmu.slave.deSerializeFMUstate(good)  # the untouched bytes still restore
    fmu.slave.setFMUstate(state)
    fmu.slave.freeFMUstate(state)
    fmu.free()


@pytest.mark.parametrize("which, parameters", [
    ("plant", {}),
    ("controller", {}),
    ("controller", {"trajectory": 1, "limit_gains": False}),
])
def test_states_of_running_fmus_pass_the_validation(plant_fmu, controller_fmu, which, parameters):
    """Every state an FMU reaches restores: the validation refuses crafted states only."""
    fmu = Fmu(plant_fmu if which == "plant" else controller_fmu, instance_name=which)
    state = fmu.slave.getFMUstate()  # before initialisation too
    fmu.slave.setFMUstate(state)
    fmu.initialize(**parameters)
    for _ in range(50):
        fmu.step(1e-3)
    fmu.slave.freeFMUstate(state)
    state = fmu.slave.getFMUstate()
    fmu.slave.setFMUstate(state)
    data = fmu.slave.serializeFMUstate(state)
    other = fmu.slave.deSerializeFMUstate(data)
    fmu.slave.setFMUstate(other)
    fmu.step(1e-3)
    assert fmu.errors() == []
    fmu.slave.freeFMUstate(state)
    fmu.slave.freeFMUstate(other)
    fmu.free()


def test_a_huge_refused_string_gives_a_capped_message(controller_fmu):
    fmu = Fmu(controller_fmu, instance_name="huge")
    fmu.slave.setupExperiment(startTime=0.0)
    huge = "0,0; 1," + "x" * 10_000_000
    assert status_of(lambda: fmu.set(waypoints=huge)) == ERROR
    errors = fmu.errors()
    assert len(errors) == 1, [len(m) for m in errors]
    assert len(errors[0]) <= 4096, len(errors[0])
    assert "'waypoints' rejected" in errors[0] and "bytes)" in errors[0], errors[0]
    fmu.free()


def test_a_step_beyond_the_integrator_budget_is_refused_at_once(plant_fmu):
    fmu = plant(plant_fmu)
    fmu.step(1e-3)
    diagnostics = ["diag_steps", "diag_rhs_evals", "diag_newton_iterations"]
    work = fmu.slave.getInteger([fmu.vr(n) for n in diagnostics])
    assert work[0] > 0
    fmu.slave.setReal([fmu.vr("omega_l_cmd")], [1e-310])  # subnormal: the case that spent the budget
    assert status_of(fmu.slave.doStep, 1e-3, 1e300) == ERROR
    assert any("communicationStepSize 1e300 exceeds the largest communication step this plant accepts, 200000 s"
               in m for m in fmu.errors()), fmu.errors()
    assert fmu.slave.getInteger([fmu.vr(n) for n in diagnostics]) == work, "the integrator did not run"
    fmu.step(1e-3)  # refused, not failed: the instance goes on
    fmu.free()
