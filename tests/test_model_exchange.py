"""The plant's FMI 2.0 and FMI 3.0 archives offer Model Exchange beside
Co-Simulation: one `ModelExchange` and one `CoSimulation` element with the same
modelIdentifier, one binary. The archives are valid; fmpy's CVode, integrating
the ME plant with the sprocket commands a Co-Simulation run of the paper's turn
recorded (held per 1 ms), follows the Co-Simulation plant within 1 mm, the 3.0
ME plant as the 2.0 one; bad calls on the ME interface are refused with a logged
reason, never a crash; the outputs depend on no input their model structure does
not list (docs/fmus.md, "Model Exchange"; docs/fmi3.md)."""

import ctypes
import math

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import DIST
from tracked_fmus import scenarios as S
from tracked_fmus.cosim import Fmu
from tracked_fmus.cosim.fmu import FMICallException
from tracked_fmus.cosim import fmu as F

STATES = ["x", "y", "theta", "v", "v_lat", "omega"]
NX = len(STATES)
ERROR = 3
VERSIONS = ["2.0", "3.0"]


def plant_of(version):
    """The plant's archive of FMI `version`."""
    path = DIST / ("fmi3" if version == "3.0" else "") / "TrackedVehiclePlant.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build.sh first (scripts/test.sh does)")
    return path


@pytest.mark.parametrize("version", VERSIONS)
def test_the_archive_is_valid_and_offers_both_interfaces(version):
    plant_fmu = plant_of(version)
    assert validate_fmu(str(plant_fmu)) == []
    md = fmpy.read_model_description(str(plant_fmu))
    assert md.fmiVersion == version
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "TrackedVehiclePlant"
    assert md.numberOfEventIndicators == 0
    assert not md.modelExchange.providesDirectionalDerivative
    assert [d.variable.name for d in md.derivatives] == [f"der_{s}" for s in STATES]
    assert [d.variable.derivative.name for d in md.derivatives] == STATES
    vrs = {v.name: v.valueReference for v in md.modelVariables if v.causality != "independent"}
    # appended after every variable of the Co-Simulation interface, whose value references stay
    # (3.0's `time` is one past them)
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


@pytest.fixture(scope="module")
def paper_turn(fmus):
    """The commands and the Co-Simulation run of the paper's turn, and the CVode runs of the ME
    plant under them, per version (made when a test first asks)."""
    signal, cs = commands_of_the_paper_turn(fmus)
    runs = {}

    def me(version):
        if version not in runs:
            scenario = S.SCENARIOS["B_engineered_real_plant"]
            runs[version] = fmpy.simulate_fmu(
                str(plant_of(version)), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8,
                start_values=dict(scenario.plant), input=signal, stop_time=scenario.t_end, output_interval=0.01,
                output=STATES)
        return runs[version]

    return cs, me


@pytest.mark.parametrize("version", VERSIONS)
def test_cvode_on_the_me_plant_follows_the_cs_plant_within_1_mm(paper_turn, version):
    cs, run = paper_turn
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    me = run(version)
    t = cs["time"]
    rows = np.searchsorted(t, me["time"] - 1e-9)
    assert np.all(np.abs(t[rows] - me["time"]) < 1e-9)
    assert me["time"][-1] == pytest.approx(scenario.t_end)
    position = np.hypot(me["x"] - cs["plant.x"][rows], me["y"] - cs["plant.y"][rows])
    heading = np.abs(me["theta"] - cs["plant.theta"][rows])
    assert position.max() <= 1e-3, f"position {position.max():.3g} m off"
    assert heading.max() <= 1e-3, f"heading {heading.max():.3g} rad off (1 mm at 1 m)"
    assert np.hypot(cs["plant.x"][-1] - cs["plant.x"][0], cs["plant.y"][-1] - cs["plant.y"][0]) > 5, "it drove"


def test_cvode_on_the_3_0_me_plant_computes_what_it_computes_on_the_2_0_one(paper_turn):
    """One binary, one right-hand side: the same solver on either API gives the same run (goal:
    1e-12 relative in every state; fmpy drives both through the same CVode code path, so the
    runs are bit-identical unless the two APIs' call sequences differ)."""
    _, run = paper_turn
    two, three = run("2.0"), run("3.0")
    assert np.array_equal(two["time"], three["time"])
    for s in STATES:
        scale = max(1.0, float(np.max(np.abs(two[s]))))
        assert np.max(np.abs(two[s] - three[s])) <= 1e-12 * scale, s


#: The ME functions the tests call, by FMI version.
ME_FUNCTIONS = {
    "set_states": ("fmi2SetContinuousStates", "fmi3SetContinuousStates"),
    "get_states": ("fmi2GetContinuousStates", "fmi3GetContinuousStates"),
    "derivatives": ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    "nominals": ("fmi2GetNominalsOfContinuousStates", "fmi3GetNominalsOfContinuousStates"),
    "event_indicators": ("fmi2GetEventIndicators", "fmi3GetEventIndicators"),
    "enter_ct": ("fmi2EnterContinuousTimeMode", "fmi3EnterContinuousTimeMode"),
    "set_time": ("fmi2SetTime", "fmi3SetTime"),
}


class MeInstance:
    """One Model Exchange instance of an FMU through fmpy's `FMU2Model` or `FMU3Model`, its log
    collected as `tracked_fmus.cosim.Fmu` collects it (the package's logger routing)."""

    _log = F.Fmu._log
    errors = F.Fmu.errors

    def __init__(self, path, name="me"):
        self.messages = []
        md, self.model = F.model_exchange_model(self, path, name)
        self.version = 3 if md.fmiVersion.startswith("3") else 2
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def to(self, mode):
        """Into "init" (initialization mode), "event" (Event Mode) or "ct" (Continuous-Time Mode)."""
        m = self.model
        if self.version == 2:
            m.setupExperiment(startTime=0.0)
            m.enterInitializationMode()
        else:
            m.enterInitializationMode(startTime=0.0)
        if mode != "init":
            self.on(mode)

    def on(self, mode):
        """From initialization mode on into "event" or "ct"."""
        self.model.exitInitializationMode()
        self.update()
        if mode == "ct":
            self.model.enterContinuousTimeMode()

    def update(self):
        """The event iteration: fmi2NewDiscreteStates or fmi3UpdateDiscreteStates."""
        if self.version == 2:
            self.model.newDiscreteStates()
        else:
            self.model.updateDiscreteStates()

    def call(self, name, *args):
        """The C function `name` of this version (a key of `ME_FUNCTIONS`, or the C name)."""
        name = ME_FUNCTIONS[name][self.version - 2] if name in ME_FUNCTIONS else name
        return getattr(self.model, name)(self.model.component, *args)

    def set_real(self, names, values):
        setter = self.model.setReal if self.version == 2 else self.model.setFloat64
        return setter([self.vr[n] for n in names], values)

    def get_real(self, names):
        getter = self.model.getReal if self.version == 2 else self.model.getFloat64
        return getter([self.vr[n] for n in names])

    def do_step(self):
        """fmi2DoStep or fmi3DoStep on this instance, raw: its status."""
        c, t, h = ctypes.c_void_p(self.model.component), ctypes.c_double(0.0), ctypes.c_double(1e-3)
        if self.version == 2:
            return self.model.dll.fmi2DoStep(c, t, h, 1)
        flags, last = (ctypes.c_bool * 3)(), ctypes.c_double()
        f = self.model.dll.fmi3DoStep
        f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + [ctypes.c_void_p] * 4
        return f(c, t, h, True, ctypes.byref(flags, 0), ctypes.byref(flags, 1), ctypes.byref(flags, 2),
                 ctypes.byref(last))

    def free(self):
        self.model.freeInstance()
        F.unroute(self)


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

def null_update(i):
    """The event iteration with a NULL result pointer."""
    if i.version == 2:
        return i.call("fmi2NewDiscreteStates", None)
    return i.call("fmi3UpdateDiscreteStates", None, *[ctypes.byref(ctypes.c_bool()) for _ in range(4)],
                  ctypes.byref(ctypes.c_double()))


# (case, mode the instance is brought to, the call, the message it must log in 2.0 and in 3.0)
BAD_CALLS = [
    ("derivatives before initialization", None, lambda i: i.call("derivatives", reals(*[0.0] * NX), NX),
     ("fmi2GetDerivatives: illegal call sequence", "fmi3GetContinuousStateDerivatives: not allowed in state Instantiated")),
    ("states set in Event Mode", "event", lambda i: i.call("set_states", reals(*START), NX),
     ("fmi2SetContinuousStates: illegal call sequence", "fmi3SetContinuousStates: not allowed in state EventMode")),
    ("Continuous-Time Mode entered twice", "ct", lambda i: i.call("enter_ct"),
     ("fmi2EnterContinuousTimeMode: illegal call sequence", "fmi3EnterContinuousTimeMode: not allowed in state ContinuousTimeMode")),
    ("Event Mode entered in Event Mode", "event", lambda i: i.call("fmi2EnterEventMode" if i.version == 2 else "fmi3EnterEventMode"),
     ("fmi2EnterEventMode: illegal call sequence", "fmi3EnterEventMode: not allowed in state EventMode")),
    ("a step in Continuous-Time Mode", "ct", lambda i: i.do_step(),
     ("fmi2DoStep: illegal call sequence", "fmi3DoStep: this instance was instantiated for Model Exchange")),
    ("NULL states", "ct", lambda i: i.call("set_states", None, NX), ("argument 'x' is NULL", "argument 'continuousStates' is NULL")),
    ("NULL derivatives", "ct", lambda i: i.call("derivatives", None, NX), ("argument 'derivatives' is NULL",) * 2),
    ("NULL event info", "event", null_update, ("argument 'fmi2eventInfo' is NULL", "argument 'discreteStatesNeedUpdate' is NULL")),
    ("NaN state", "ct", lambda i: i.call("set_states", reals(-1.0, math.nan, 0.0, 1.0, 0.0, 0.1), NX), ("state 1 ('y') = NaN rejected",) * 2),
    ("infinite state", "ct", lambda i: i.call("set_states", reals(-1.0, -2.0, 0.0, math.inf, 0.0, 0.1), NX), ("state 3 ('v') = inf rejected",) * 2),
    ("NaN time", "ct", lambda i: i.call("set_time", math.nan), ("fmi2SetTime: time NaN is not finite", "fmi3SetTime: time NaN is not finite")),
    ("too few states", "ct", lambda i: i.call("set_states", reals(*START[:5]), 5),
     ("nx = 5, but this model has 6 continuous states", "nContinuousStates = 5, but this model has 6 continuous states")),
    ("too many derivatives", "ct", lambda i: i.call("derivatives", reals(*[0.0] * 7), 7), ("nx = 7, but this model has 6", "nContinuousStates = 7, but this model has 6")),
    ("wrong nx of the nominals", "init", lambda i: i.call("nominals", reals(0.0), 1), ("nx = 1, but this model has 6", "nContinuousStates = 1, but this model has 6")),
    ("event indicators", "ct", lambda i: i.call("event_indicators", reals(0.0), 1),
     ("ni = 1, but this model has no event indicators", "nEventIndicators = 1, but this model has no event indicators")),
    ("a fixed parameter in Continuous-Time Mode", "ct", lambda i: i.set_real(["m"], [4000.0]), ("cannot set 'm'",) * 2),
    ("a tunable parameter in Continuous-Time Mode", "ct", lambda i: i.set_real(["mu_t"], [0.7]),
     ("only inputs can be set (tunable parameters in Event Mode)", "it is a tunable parameter, set in Event Mode only")),
]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("case, mode, call, message", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
def test_a_bad_me_call_is_refused_with_a_reason_and_the_instance_carries_on(version, case, mode, call, message):
    inst = MeInstance(plant_of(version))
    message = message[inst.version - 2]
    try:
        if mode is not None:
            inst.to(mode)
        assert status(call, inst) == ERROR
        assert any(message in m for m in inst.errors()), f"{message!r} not in {inst.errors()}"
        if mode is None:
            inst.to("ct")
        elif mode == "init":
            inst.on("ct")
        elif mode == "event":
            inst.model.enterContinuousTimeMode()
        # still usable: states set and read back, finite derivatives
        inst.model.setTime(0.5)
        inst.call("set_states", reals(*START), NX)
        x, dx = reals(*[0.0] * NX), reals(*[0.0] * NX)
        inst.call("get_states", x, NX)
        inst.call("derivatives", dx, NX)
        assert list(x) == list(START)
        assert all(math.isfinite(d) for d in dx) and dx[2] == START[5]  # theta' = omega
    finally:
        inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_me_calls_on_a_co_simulation_instance_and_on_null_are_refused(version):
    cs = Fmu(plant_of(version), instance_name="cs")
    try:
        cs.initialize()
        dll, c = cs.slave.dll, ctypes.c_void_p(cs.slave.component)
        calls = [ME_FUNCTIONS[f][cs.version - 2] for f in ("derivatives", "set_states", "get_states", "nominals")]
        for name in calls:
            f = getattr(dll, name)
            f.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
            assert f(c, reals(*[0.0] * NX), NX) == ERROR, name
            assert any(m.startswith(f"{name}: this instance was instantiated for Co-Simulation, not Model Exchange")
                       for m in cs.errors()), (name, cs.errors())
            assert f(None, reals(*[0.0] * NX), NX) == ERROR  # no instance to log through
        set_time, enter_event_mode = (getattr(dll, f"fmi{cs.version}{f}") for f in ("SetTime", "EnterEventMode"))
        set_time.argtypes = [ctypes.c_void_p, ctypes.c_double]
        assert set_time(c, 0.0) == ERROR and enter_event_mode(c) == ERROR
        assert any(f"fmi{cs.version}EnterEventMode" in m and "instantiated for Co-Simulation" in m
                   for m in cs.errors()), cs.errors()
        if cs.version == 3:
            n = ctypes.c_size_t(99)
            assert dll.fmi3GetNumberOfContinuousStates(c, ctypes.byref(n)) == ERROR and n.value == 99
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


@pytest.mark.parametrize("version", VERSIONS)
def test_the_derivatives_are_the_rates_the_cs_plant_integrates(version):
    """At the start of the paper's turn the ME derivatives match the CS plant's motion over 1 ms
    (a first-order difference: within the change of the rates over the step)."""
    plant_fmu = plant_of(version)
    inst = MeInstance(plant_fmu)
    cs = Fmu(plant_fmu, instance_name="cs")
    try:
        start = {"x0": -1.0, "y0": -2.0, "v0": 2.0, "omega0": -0.2}
        inst.to("init")
        inst.set_real(list(start), list(start.values()))
        inst.on("ct")
        dx = reals(*[0.0] * NX)
        inst.call("derivatives", dx, NX)
        named = inst.get_real([f"der_{s}" for s in STATES])
        assert list(dx) == list(named), "the derivatives function and the der_* variables agree"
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


@pytest.mark.parametrize("version", VERSIONS)
def test_under_me_the_sensors_read_the_state_alone_exact(version):
    """The accelerometers, GPS and encoders depend on no input (as the model structure declares) and
    carry no noise or hold under Model Exchange; an FMU state taken in Continuous-Time Mode restores
    the states."""
    inst = MeInstance(plant_of(version))
    try:
        m, vr = inst.model, inst.vr
        inst.to("init")
        noisy = {"acc_noise_std": 0.5, "gps_noise_std": 0.5, "enc_noise_std": 0.5, "gps_period": 0.1}
        inst.set_real(list(noisy), list(noisy.values()))
        inst.on("ct")
        m.setTime(0.37)
        state = (3.0, 4.0, 0.5, 6.0, 0.1, -0.6)
        inst.call("set_states", reals(*state), NX)
        readings = inst.get_real(S.SENSORS)
        inst.set_real(["omega_l_cmd", "omega_r_cmd"], [2.0, 30.0])
        assert inst.get_real(S.SENSORS) == readings, "no sensor output depends on an input"
        x, y, theta, v, v_lat, omega = state
        gx, gy = inst.get_real(["gps_px", "gps_py"])
        gps = inst.get_real(["gps_x", "gps_y"])
        assert gps[0] == pytest.approx(x + math.cos(theta) * gx - math.sin(theta) * gy, abs=1e-12)
        assert gps[1] == pytest.approx(y + math.sin(theta) * gx + math.cos(theta) * gy, abs=1e-12)
        r, b = inst.get_real(["r", "b"])
        enc = inst.get_real(["enc_l", "enc_r"])
        assert enc == pytest.approx([(v + b / 2 * omega) / r, (v - b / 2 * omega) / r], abs=1e-12)
        assert (m.getInteger if inst.version == 2 else m.getInt32)([vr["gps_fix_count"]]) == [1]
        get, put, free = ((m.getFMUstate, m.setFMUstate, m.freeFMUstate) if inst.version == 2
                          else (m.getFMUState, m.setFMUState, m.freeFMUState))
        saved = get()
        inst.call("set_states", reals(*START), NX)
        put(saved)
        back = reals(*[0.0] * NX)
        inst.call("get_states", back, NX)
        assert list(back) == list(state)
        free(saved)
    finally:
        inst.free()


def state_functions(fmpy_fmu, version):
    """get, serialize, free, deserialize of fmpy's FMU object of FMI `version` (2 or 3)."""
    names = (("getFMUstate", "serializeFMUstate", "freeFMUstate", "deSerializeFMUstate") if version == 2
             else ("getFMUState", "serializeFMUState", "freeFMUState", "deserializeFMUState"))
    return [getattr(fmpy_fmu, n) for n in names]


@pytest.mark.parametrize("version", VERSIONS)
def test_a_state_of_one_interface_is_refused_by_an_instance_of_the_other(version):
    cs = Fmu(plant_of(version), instance_name="cs")
    inst = MeInstance(plant_of(version))
    try:
        cs.initialize()
        cs.step(1e-3)
        get, serialize, free, deserialize = state_functions(cs.slave, cs.version)
        state = get()
        cs_bytes = bytes(serialize(state))
        free(state)
        inst.to("ct")
        me_get, me_serialize, me_free, me_deserialize = state_functions(inst.model, inst.version)
        assert status(lambda i: me_deserialize(cs_bytes), inst) == ERROR
        assert any("a state of Co-Simulation" in m for m in inst.errors()), inst.errors()
        state = me_get()
        me_bytes = bytes(me_serialize(state))
        me_free(state)
        assert status(lambda f: deserialize(me_bytes), cs) == ERROR
        assert any("a state of Model Exchange" in m for m in cs.errors()), cs.errors()
        cs.step(1e-3)  # both carry on
        inst.call("set_states", reals(*START), NX)
    finally:
        inst.free()
        cs.free()


#: The inputs of the plant, and a point of the state space where every law is active (moving,
#: turning, sliding sideways: the slips, friction and sensors all depend on the state there).
INPUTS = ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"]
PROBE_STATE = (3.0, 4.0, 0.5, 6.0, 0.1, -0.6)
PROBE_INPUTS = (20.0, 25.0, 3000.0, 3500.0)


#: A point near rest (track speeds inside the regularisation of the motion resistance's sign, the
#: footprint's slip velocities inside that of the lateral friction), with the GPS antenna off C:
#: the resistances then read the track speeds, and the GPS the heading through the lever arm.
NEAR_REST = ((3.0, 4.0, 0.5, 1e-4, 2e-5, -1e-4), {"gps_px": 0.6, "gps_py": -0.3})


def probed_dependencies(version, actuation, state=PROBE_STATE, parameters=None):
    """What each Real output of the ME plant in Continuous-Time Mode reads, by finite differences
    at `state` (with the Real `parameters` set): output name -> the inputs and states whose
    perturbation (1e-6 relative, at least 1e-6) changes it at all (no tolerance: an output that
    does not read a variable is bit-for-bit unchanged)."""
    inst = MeInstance(plant_of(version))
    md = fmpy.read_model_description(str(plant_of(version)))
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
    try:
        if inst.version == 2:
            inst.model.setupExperiment(startTime=0.0)
        setter = inst.model.setInteger if inst.version == 2 else inst.model.setInt64
        setter([inst.vr["actuation"]], [actuation])
        if parameters:
            inst.set_real(list(parameters), list(parameters.values()))
        inst.model.enterInitializationMode(**({} if inst.version == 2 else {"startTime": 0.0}))
        inst.on("ct")
        inst.model.setTime(0.37)

        def read(states, inputs):
            inst.call("set_states", reals(*states), NX)
            inst.set_real(INPUTS, list(inputs))
            return dict(zip(outputs, inst.get_real(outputs)))

        base = read(state, PROBE_INPUTS)
        assert all(math.isfinite(v) for v in base.values()), base
        found = {o: set() for o in outputs}
        for k, name in enumerate(STATES + INPUTS):
            states, inputs = list(state), list(PROBE_INPUTS)
            point = states if k < NX else inputs
            j = k if k < NX else k - NX
            point[j] += max(1e-6, 1e-6 * abs(point[j]))
            for o, v in read(states, inputs).items():
                if v != base[o]:
                    found[o].add(name)
        return found
    finally:
        inst.free()


def declared_dependencies(version):
    """Output name -> the names its ModelStructure lists (None: every known)."""
    md = fmpy.read_model_description(str(plant_of(version)))
    return {u.variable.name: None if u.dependencies is None else {d.name for d in u.dependencies} for u in md.outputs}


@pytest.mark.parametrize("actuation", [0, 1], ids=["sprocket_speed", "force"])
@pytest.mark.parametrize("version", VERSIONS)
def test_under_me_no_output_reads_an_input_its_model_structure_does_not_list(version, actuation):
    """Every input an output of the ME plant changes with is among its declared dependencies (an
    undeclared one would hide an algebraic loop from the importer)."""
    declared = declared_dependencies(version)
    found = probed_dependencies(version, actuation)
    assert set(found) == {o for o in declared if o != "gps_fix_count"}  # the one Integer output: 1 under ME
    undeclared = {o: sorted(found[o] & set(INPUTS) - declared[o]) for o in found if declared[o] is not None}
    assert {o: d for o, d in undeclared.items() if d} == {}
    # the probe sees the inputs it should: the slips and forces read the active commands
    active = INPUTS[:2] if actuation == 0 else INPUTS[2:]
    assert set().union(*found.values()) & set(INPUTS) == set(active), found


@pytest.mark.parametrize("version", VERSIONS)
def test_under_me_the_model_structure_lists_the_states_each_output_reads(version):
    """The continuous states each output's ModelStructure entry lists are those a perturbation
    changes it with, at the moving point or near rest, under either actuation: none missing (an
    importer sorting its equations would read the output too early) and none too many."""
    declared = declared_dependencies(version)
    found = {o: set() for o in declared if o != "gps_fix_count"}
    for actuation in (0, 1):
        for state, parameters in [(PROBE_STATE, None), NEAR_REST]:
            for o, reads in probed_dependencies(version, actuation, state, parameters).items():
                found[o] |= reads & set(STATES)
    assert {o: sorted(found[o]) for o in found} == {o: sorted(declared[o] & set(STATES)) for o in found}
