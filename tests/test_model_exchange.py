"""The plant's FMI 2.0 archive offers Model Exchange beside Co-Simulation: one
`ModelExchange` and one `CoSimulation` element with the same modelIdentifier,
one binary. The archive is valid; fmpy's CVode, integrating the ME plant with
the sprocket commands a Co-Simulation run of the paper's turn recorded (held
per 1 ms), follows the Co-Simulation plant within 1 mm; bad calls on the ME
interface are refused with a logged reason, never a crash (docs/fmus.md,
"Model Exchange")."""

import ctypes
import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu

from tracked_fmus import scenarios as S
from tracked_fmus.cosim import Fmu
from tracked_fmus.cosim.fmu import FMICallException
from tracked_fmus.cosim import fmu as F

STATES = ["x", "y", "theta", "v", "v_lat", "omega"]
NX = len(STATES)
ERROR = 3


def test_the_archive_is_valid_and_offers_both_interfaces(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []
    md = fmpy.read_model_description(str(plant_fmu))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "TrackedVehiclePlant"
    assert md.numberOfEventIndicators == 0
    assert not md.modelExchange.providesDirectionalDerivative
    assert [d.variable.name for d in md.derivatives] == [f"der_{s}" for s in STATES]
    assert [d.variable.derivative.name for d in md.derivatives] == STATES
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    # appended after every variable of the Co-Simulation interface, whose value references stay
    assert vrs["der_x"] == vrs["gps_fix_count"] + 1 and max(vrs.values()) == vrs["der_omega"]


def commands_of_the_paper_turn(fmus):
    """The controller's sprocket commands of the Co-Simulation loop B_engineered_real_plant (perfect
    state feedback, 10 s by 1 ms) as fmpy input held per step (each value over [t_k, t_k+1),
    a repeated time stamp at every step: an input event), and the run's data."""
    data = S.simulate(fmus, S.SCENARIOS["B_engineered_real_plant"])
    assert data["failure"] is None
    t = data["time"]
    held = {c: np.repeat(data[f"controller.{c}"][:-1], 2) for c in ("omega_l_cmd", "omega_r_cmd")}
    signal = np.zeros(2 * (len(t) - 1), dtype=[("time", float), ("omega_l_cmd", float), ("omega_r_cmd", float)])
    signal["time"] = np.repeat(t, 2)[1:-1]
    for c, values in held.items():
        signal[c] = values
    return signal, data


def test_cvode_on_the_me_plant_follows_the_cs_plant_within_1_mm(fmus):
    signal, cs = commands_of_the_paper_turn(fmus)
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    me = fmpy.simulate_fmu(str(fmus / "TrackedVehiclePlant.fmu"), fmi_type="ModelExchange", solver="CVode",
                           relative_tolerance=1e-8, start_values=dict(scenario.plant), input=signal,
                           stop_time=scenario.t_end, output_interval=0.01, output=["x", "y", "theta"])
    t = cs["time"]
    rows = np.searchsorted(t, me["time"] - 1e-9)
    assert np.all(np.abs(t[rows] - me["time"]) < 1e-9)
    assert me["time"][-1] == pytest.approx(scenario.t_end)
    position = np.hypot(me["x"] - cs["plant.x"][rows], me["y"] - cs["plant.y"][rows])
    heading = np.abs(me["theta"] - cs["plant.theta"][rows])
    assert position.max() <= 1e-3, f"position {position.max():.3g} m off"
    assert heading.max() <= 1e-3, f"heading {heading.max():.3g} rad off (1 mm at 1 m)"
    assert np.hypot(cs["plant.x"][-1] - cs["plant.x"][0], cs["plant.y"][-1] - cs["plant.y"][0]) > 5, "it drove"


class MeInstance:
    """One Model Exchange instance of an FMU through fmpy's `FMU2Model`, its log collected as
    `tracked_fmus.cosim.Fmu` collects it (the package's logger routing)."""

    _log = F.Fmu._log
    errors = F.Fmu.errors

    def __init__(self, path, name="me"):
        md, unzipdir = F.unpacked(path)
        self.messages = []
        F._next_id += 1
        self._id = F._next_id
        F._by_id[self._id] = self
        cb = self._callbacks = F.fmi2CallbackFunctions()
        cb.componentEnvironment = ctypes.c_void_p(self._id)
        cb.logger = F._route
        self._alloc = F.fmi2CallbackAllocateMemoryTYPE(lambda n, size: F._libc.calloc(n, size))
        self._free = F.fmi2CallbackFreeMemoryTYPE(lambda p: F._libc.free(p))
        cb.allocateMemory, cb.freeMemory = self._alloc, self._free
        if F.addLoggerProxy is not None:
            F.addLoggerProxy(ctypes.byref(cb))
        self.model = FMU2Model(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        self.model.instantiate(callbacks=cb)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def to(self, mode):
        """Into "init" (initialization mode), "event" (Event Mode) or "ct" (Continuous-Time Mode)."""
        m = self.model
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        if mode == "init":
            return
        m.exitInitializationMode()
        m.newDiscreteStates()
        if mode == "ct":
            m.enterContinuousTimeMode()

    def call(self, name, *args):
        return getattr(self.model, name)(self.model.component, *args)

    def free(self):
        self.model.freeInstance()
        F._by_id.pop(self._id, None)


def status(call, inst):
    """The FMI status of `call(inst)`: fmpy raises above Warning, a raw C call returns it."""
    try:
        returned = call(inst)
    except FMICallException as e:
        return e.status
    return returned if isinstance(returned, int) else 0


def reals(*values):
    return (ctypes.c_double * len(values))(*values)


START = (-1.0, -2.0, 0.0, 1.0, 0.0, 0.1)

# (case, mode the instance is brought to, the call, the message it must log)
BAD_CALLS = [
    ("derivatives before initialization", None, lambda i: i.call("fmi2GetDerivatives", reals(*[0.0] * NX), NX), "fmi2GetDerivatives: illegal call sequence"),
    ("states set in Event Mode", "event", lambda i: i.call("fmi2SetContinuousStates", reals(*START), NX), "fmi2SetContinuousStates: illegal call sequence"),
    ("Continuous-Time Mode entered twice", "ct", lambda i: i.call("fmi2EnterContinuousTimeMode"), "fmi2EnterContinuousTimeMode: illegal call sequence"),
    ("a step in Continuous-Time Mode", "ct", lambda i: i.model.dll.fmi2DoStep(ctypes.c_void_p(i.model.component), ctypes.c_double(0.0), ctypes.c_double(1e-3), 1), "fmi2DoStep: illegal call sequence"),
    ("NULL states", "ct", lambda i: i.call("fmi2SetContinuousStates", None, NX), "argument 'x' is NULL"),
    ("NULL derivatives", "ct", lambda i: i.call("fmi2GetDerivatives", None, NX), "argument 'derivatives' is NULL"),
    ("NULL event info", "event", lambda i: i.call("fmi2NewDiscreteStates", None), "argument 'fmi2eventInfo' is NULL"),
    ("NaN state", "ct", lambda i: i.call("fmi2SetContinuousStates", reals(-1.0, math.nan, 0.0, 1.0, 0.0, 0.1), NX), "state 1 ('y') = NaN rejected"),
    ("infinite state", "ct", lambda i: i.call("fmi2SetContinuousStates", reals(-1.0, -2.0, 0.0, math.inf, 0.0, 0.1), NX), "state 3 ('v') = inf rejected"),
    ("NaN time", "ct", lambda i: i.call("fmi2SetTime", math.nan), "fmi2SetTime: time NaN is not finite"),
    ("too few states", "ct", lambda i: i.call("fmi2SetContinuousStates", reals(*START[:5]), 5), "nx = 5, but this model has 6 continuous states"),
    ("too many derivatives", "ct", lambda i: i.call("fmi2GetDerivatives", reals(*[0.0] * 7), 7), "nx = 7, but this model has 6"),
    ("wrong nx of the nominals", "init", lambda i: i.call("fmi2GetNominalsOfContinuousStates", reals(0.0), 1), "nx = 1, but this model has 6"),
    ("event indicators", "ct", lambda i: i.call("fmi2GetEventIndicators", reals(0.0), 1), "ni = 1, but this model has no event indicators"),
    ("a fixed parameter in Continuous-Time Mode", "ct", lambda i: i.model.setReal([i.vr["m"]], [4000.0]), "cannot set 'm'"),
    ("a tunable parameter in Continuous-Time Mode", "ct", lambda i: i.model.setReal([i.vr["mu_t"]], [0.7]), "only inputs can be set (tunable parameters in Event Mode)"),
]


@pytest.mark.parametrize("case, mode, call, message", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
def test_a_bad_me_call_is_refused_with_a_reason_and_the_instance_carries_on(plant_fmu, case, mode, call, message):
    inst = MeInstance(plant_fmu)
    try:
        if mode is not None:
            inst.to(mode)
        assert status(call, inst) == ERROR
        assert any(message in m for m in inst.errors()), f"{message!r} not in {inst.errors()}"
        if mode is None:
            inst.to("ct")
        elif mode in ("init", "event"):
            if mode == "init":
                inst.model.exitInitializationMode()
                inst.model.newDiscreteStates()
            inst.model.enterContinuousTimeMode()
        # still usable: states set and read back, finite derivatives
        inst.model.setTime(0.5)
        inst.call("fmi2SetContinuousStates", reals(*START), NX)
        x, dx = reals(*[0.0] * NX), reals(*[0.0] * NX)
        inst.call("fmi2GetContinuousStates", x, NX)
        inst.call("fmi2GetDerivatives", dx, NX)
        assert list(x) == list(START)
        assert all(math.isfinite(d) for d in dx) and dx[2] == START[5]  # theta' = omega
    finally:
        inst.free()


def test_me_calls_on_a_co_simulation_instance_and_on_null_are_refused(plant_fmu):
    cs = Fmu(plant_fmu, instance_name="cs")
    try:
        cs.initialize()
        dll, c = cs.slave.dll, ctypes.c_void_p(cs.slave.component)
        dll.fmi2GetDerivatives.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
        assert dll.fmi2GetDerivatives(c, reals(*[0.0] * NX), NX) == ERROR
        assert any("instantiated for Co-Simulation, not Model Exchange" in m for m in cs.errors()), cs.errors()
        assert dll.fmi2GetDerivatives(None, reals(*[0.0] * NX), NX) == ERROR  # no instance to log through
        cs.step(1e-3)  # the Co-Simulation instance carries on
    finally:
        cs.free()


def test_the_controller_and_the_estimator_offer_co_simulation_only(controller_fmu, fmus):
    for name in ("TrackedVehicleController", "TrackedVehicleEstimator"):
        fmu = Fmu(fmus / f"{name}.fmu", instance_name="cs")
        try:
            assert fmu.description.modelExchange is None
            dll = fmu.slave.dll
            dll.fmi2Instantiate.restype = ctypes.c_void_p
            guid = fmu.description.guid.encode()
            assert dll.fmi2Instantiate(b"me", 0, guid, None, ctypes.byref(fmu._callbacks), 0, 0) is None
            assert any("fmuType 0 requested" in m and "Co-Simulation (fmuType 1) only" in m for m in fmu.errors())
        finally:
            fmu.free()


def test_the_derivatives_are_the_rates_the_cs_plant_integrates(plant_fmu):
    """At the start of the paper's turn the ME derivatives match the CS plant's motion over 1 ms
    (a first-order difference: within the change of the rates over the step)."""
    inst = MeInstance(plant_fmu)
    cs = Fmu(plant_fmu, instance_name="cs")
    try:
        start = {"x0": -1.0, "y0": -2.0, "v0": 2.0, "omega0": -0.2}
        inst.model.setupExperiment(startTime=0.0)
        for name, value in start.items():
            inst.model.setReal([inst.vr[name]], [value])
        inst.model.enterInitializationMode()
        inst.model.exitInitializationMode()
        inst.model.newDiscreteStates()
        inst.model.enterContinuousTimeMode()
        dx = reals(*[0.0] * NX)
        inst.call("fmi2GetDerivatives", dx, NX)
        named = inst.model.getReal([inst.vr[f"der_{s}"] for s in STATES])
        assert list(dx) == list(named), "fmi2GetDerivatives and the der_* variables agree"
        cs.setup(**start)
        cs.initialize()
        before = [cs.get(s) for s in STATES]
        cs.step(1e-4)
        after = [cs.get(s) for s in STATES]
        for s, d, a, b in zip(STATES, dx, after, before):
            assert (a - b) / 1e-4 == pytest.approx(d, rel=1e-2, abs=1e-3), s
    finally:
        inst.free()
        cs.free()


def test_under_me_the_sensors_read_the_state_alone_exact(plant_fmu):
    """The accelerometers, GPS and encoders depend on no input (as the model structure declares) and
    carry no noise or hold under Model Exchange; an FMU state taken in Continuous-Time Mode restores
    the states."""
    inst = MeInstance(plant_fmu)
    try:
        m, vr = inst.model, inst.vr
        m.setupExperiment(startTime=0.0)
        noisy = {"acc_noise_std": 0.5, "gps_noise_std": 0.5, "enc_noise_std": 0.5, "gps_period": 0.1}
        for name, value in noisy.items():
            m.setReal([vr[name]], [value])
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.newDiscreteStates()
        m.enterContinuousTimeMode()
        m.setTime(0.37)
        state = (3.0, 4.0, 0.5, 6.0, 0.1, -0.6)
        inst.call("fmi2SetContinuousStates", reals(*state), NX)
        sensors = [vr[s] for s in S.SENSORS]
        readings = m.getReal(sensors)
        m.setReal([vr["omega_l_cmd"], vr["omega_r_cmd"]], [2.0, 30.0])
        assert m.getReal(sensors) == readings, "no sensor output depends on an input"
        x, y, theta, v, v_lat, omega = state
        gx, gy = m.getReal([vr["gps_px"], vr["gps_py"]])
        gps = m.getReal([vr["gps_x"], vr["gps_y"]])
        assert gps[0] == pytest.approx(x + math.cos(theta) * gx - math.sin(theta) * gy, abs=1e-12)
        assert gps[1] == pytest.approx(y + math.sin(theta) * gx + math.cos(theta) * gy, abs=1e-12)
        r, b = m.getReal([vr["r"], vr["b"]])
        enc = m.getReal([vr["enc_l"], vr["enc_r"]])
        assert enc == pytest.approx([(v + b / 2 * omega) / r, (v - b / 2 * omega) / r], abs=1e-12)
        assert m.getInteger([vr["gps_fix_count"]]) == [1]
        saved = m.getFMUstate()
        inst.call("fmi2SetContinuousStates", reals(*START), NX)
        m.setFMUstate(saved)
        back = reals(*[0.0] * NX)
        inst.call("fmi2GetContinuousStates", back, NX)
        assert list(back) == list(state)
        m.freeFMUstate(saved)
    finally:
        inst.free()


def test_a_state_of_one_interface_is_refused_by_an_instance_of_the_other(plant_fmu):
    cs = Fmu(plant_fmu, instance_name="cs")
    inst = MeInstance(plant_fmu)
    try:
        cs.initialize()
        cs.step(1e-3)
        state = cs.slave.getFMUstate()
        cs_bytes = bytes(cs.slave.serializeFMUstate(state))
        cs.slave.freeFMUstate(state)
        inst.to("ct")
        assert status(lambda i: i.model.deSerializeFMUstate(cs_bytes), inst) == ERROR
        assert any("a state of Co-Simulation" in m for m in inst.errors()), inst.errors()
        state = inst.model.getFMUstate()
        me_bytes = bytes(inst.model.serializeFMUstate(state))
        inst.model.freeFMUstate(state)
        assert status(lambda f: f.slave.deSerializeFMUstate(me_bytes), cs) == ERROR
        assert any("a state of Model Exchange" in m for m in cs.errors()), cs.errors()
        cs.step(1e-3)  # both carry on
        inst.call("fmi2SetContinuousStates", reals(*START), NX)
    finally:
        inst.free()
        cs.free()
