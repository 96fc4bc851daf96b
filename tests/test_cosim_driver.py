"""The co-simulation driver `cosim.System`: its batched direct C calls give
exactly what a plain loop over fmpy's `getReal`/`setReal` gives, for both
masters; the masters differ where they should; a discarded step ends a run
with `failure`, an error raises; Integer and Boolean connections work."""

import ctypes
import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from tracked_fmus import scenarios as S
from tracked_fmus.cosim import FMICallException, Fmu, System

T_END = 0.5
#: plant -> controller first: the controller's commands answer the state just set
CONNECTIONS = [("plant", s, "controller", s) for s in S.STATE] + [("controller", c, "plant", c) for c in S.COMMANDS]


def plant_and_controller(fmus, scenario):
    plant = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
    controller = Fmu(fmus / "TrackedVehicleController.fmu", instance_name="controller")
    plant.setup(**scenario.plant)
    controller.setup(**scenario.controller)
    return {"plant": plant, "controller": controller}, CONNECTIONS


def reference_run(instances, connections, master, t_end, h, record):
    """The co-simulation written out with fmpy's ordinary calls, one
    connection at a time: initialisation (enter, propagate, exit), then at
    each point propagate, record, step every FMU."""
    def vr(name, variable):
        return instances[name].vr(variable)

    def propagate():
        if master == "ordered":
            for src, out, dst, inp in connections:
                instances[dst].slave.setReal([vr(dst, inp)], instances[src].slave.getReal([vr(src, out)]))
        else:
            values = [instances[src].slave.getReal([vr(src, out)]) for src, out, _, _ in connections]
            for (_, _, dst, inp), value in zip(connections, values):
                instances[dst].slave.setReal([vr(dst, inp)], value)

    for fmu in instances.values():
        fmu.slave.enterInitializationMode()
    propagate()
    for fmu in instances.values():
        fmu.slave.exitInitializationMode()
    n = int(round(t_end / h))
    rows, t = [], 0.0
    for k in range(n + 1):
        propagate()
        row = [t]
        for name, variables in record.items():
            row += instances[name].slave.getReal([vr(name, v) for v in variables])
        rows.append(row)
        if k == n:
            break
        for fmu in instances.values():
            fmu.slave.doStep(t, h)
        t = (k + 1) * h
    data = np.array(rows)
    columns = ["time"] + [f"{name}.{v}" for name, variables in record.items() for v in variables]
    return {c: data[:, i] for i, c in enumerate(columns)}


RECORD = {"plant": S.PLANT_RECORD, "controller": S.CONTROLLER_RECORD}


@pytest.fixture(scope="module")
def fast(fmus):
    """B_engineered_real_plant for T_END through System, by master."""
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    runs = {}
    for master in ["ordered", "jacobi"]:
        instances, connections = plant_and_controller(fmus, scenario)
        system = System(instances, connections, master=master)
        system.initialize()
        runs[master] = system.run(T_END, scenario.h, RECORD)
        assert system.failure is None
        system.free()
    return runs


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_batched_driver_is_bit_identical_to_a_plain_fmpy_loop(fmus, fast, master):
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    instances, connections = plant_and_controller(fmus, scenario)
    try:
        expected = reference_run(instances, connections, master, T_END, scenario.h, RECORD)
    finally:
        for fmu in instances.values():
            fmu.free()
    data = fast[master]
    assert data.keys() == expected.keys()
    assert len(data["time"]) == int(round(T_END / scenario.h)) + 1
    for column, values in expected.items():
        np.testing.assert_array_equal(data[column], values, err_msg=column)


def test_jacobi_and_ordered_masters_give_the_identical_run(fast):
    # No unit in the loop has direct feedthrough (the controller answers the
    # state one step later, as a digital controller with one sample of
    # computation latency), so it does not matter whether the master sets the
    # plant's state into the controller before or after reading the
    # controller's command: the two runs are bit-identical. (With the former
    # feedthrough controller they parted from the second step on.)
    ordered, jacobi = fast["ordered"], fast["jacobi"]
    assert ordered.keys() == jacobi.keys()
    for column in ordered:
        np.testing.assert_array_equal(ordered[column], jacobi[column], err_msg=column)
    assert np.ptp(ordered["plant.x"]) > 0.1, "the vehicle moves"


def test_initialisation_propagates_the_initial_outputs(fmus):
    # After System.initialize the controller sees the plant's initial pose,
    # as in libcosim and OMSimulator; instances initialised one by one see it
    # only at the first communication point.
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    instances, connections = plant_and_controller(fmus, scenario)
    system = System(instances, connections)
    system.initialize()
    assert instances["controller"].get("x", "y") == [-1.0, -2.0]
    assert all(fmu.state == "stepping" for fmu in instances.values())
    system.free()
    instances, connections = plant_and_controller(fmus, scenario)
    for fmu in instances.values():
        fmu.enter_initialization()
        fmu.exit_initialization()
    assert instances["controller"].get("x", "y") == [0.0, 0.0]
    with pytest.raises(RuntimeError, match="not initialised yet"):
        System(instances, connections).initialize()
    for fmu in instances.values():
        fmu.free()


def test_instances_initialised_one_by_one_still_run(fmus, fast):
    # The former flow (Fmu.initialize per instance, then System.run). The
    # controller then never saw the plant's initial pose before its first
    # command, which is the law at its inputs' start values (the origin, at
    # rest, where the reference starts too): the command for the first step
    # differs, and the vehicle at rest at [-1, -2] barely answers it.
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    plant = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
    controller = Fmu(fmus / "TrackedVehicleController.fmu", instance_name="controller")
    plant.initialize(**scenario.plant)
    controller.initialize(**scenario.controller)
    system = System({"plant": plant, "controller": controller}, CONNECTIONS)
    data = system.run(T_END, scenario.h, RECORD)
    system.free()
    assert data.keys() == fast["ordered"].keys()
    np.testing.assert_array_equal(data["time"], fast["ordered"]["time"])
    dx = np.abs(data["plant.x"] - fast["ordered"]["plant.x"]).max()
    assert 0.0 < dx < 1e-4, dx


def test_a_discarded_step_ends_the_run_with_failure(fmus):
    # The paper's law on the sliding plant spins out (the right-half-plane
    # zero of the course) until the plant's integrator gives up (fmi2Discard,
    # measured at 0.13-0.15 s: where exactly a diverging run is given up
    # depends on the integrator's step sequence); the run ends there with the
    # plant's message, the last recorded point being the discarded step's start.
    scenario = dataclasses.replace(S.SCENARIOS["A_ideal_loop"], t_end=1.0)
    data = S.simulate(fmus, scenario)
    assert data["failure"] is not None
    t_fail, why = data["failure"]
    assert 0.05 < t_fail < 0.5
    prefix = "plant: fmi2DoStep: step from t = "
    assert why.startswith(prefix) and "discarded" in why, why
    assert float(why[len(prefix):].split()[0]) == pytest.approx(t_fail), why
    # Rows up to the point whose step failed, every column as long as time.
    assert data["time"][-1] == t_fail
    assert {len(v) for k, v in data.items() if k != "failure"} == {len(data["time"])} == {round(t_fail / 1e-3) + 1}
    assert np.all(np.isfinite(data["plant.x"]))


def test_an_error_raises_with_the_status_and_the_instance(fmus):
    # Connecting an output to a fixed parameter: fine while setting up, refused
    # with fmi2Error once the instances are initialised.
    plant = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
    controller = Fmu(fmus / "TrackedVehicleController.fmu", instance_name="controller")
    plant.initialize()
    controller.initialize()
    system = System({"plant": plant, "controller": controller}, [("plant", "v", "controller", "m")])
    with pytest.raises(FMICallException) as e:
        system.run(0.01, 1e-3, {"plant": ["x"]})
    assert e.value.status == 3 and e.value.function == "fmi2SetReal" and e.value.instance == "controller"
    assert any("cannot set 'm'" in m for m in controller.errors()), controller.errors()
    system.free()


def test_unknown_master_and_mismatched_types_are_refused(fmus):
    plant = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
    controller = Fmu(fmus / "TrackedVehicleController.fmu", instance_name="controller")
    try:
        with pytest.raises(ValueError, match="master"):
            System({"plant": plant}, [], master="gauss-seidel")
        with pytest.raises(ValueError, match="types differ"):
            System({"plant": plant, "controller": controller}, [("plant", "seed", "controller", "x")])
    finally:
        plant.free()
        controller.free()


# -- Integer and Boolean connections ------------------------------------------
#
# None of the three FMUs has an Integer or Boolean input or output (those
# types are parameters only), so the non-Real paths are exercised with stand-in
# FMUs: Python state behind real C-callable function pointers (ctypes
# callbacks), driven through exactly the calls the FMUs get. They also log
# every call, which shows the batching.

GET = {t: ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                           ctypes.POINTER(c)) for t, c in [("Real", ctypes.c_double), ("Integer", ctypes.c_int),
                                                           ("Boolean", ctypes.c_int)]}
DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class StandIn:
    """What `System` uses of an `Fmu`, with `outputs(values)` computing the
    outputs from the inputs and the step count `n`."""

    def __init__(self, name, variables, outputs, log):
        self.name, self.outputs, self.log = name, outputs, log
        self.variables = {v: SimpleNamespace(name=v, valueReference=i, type=t) for i, (v, t) in enumerate(variables.items())}
        self.names = list(variables)
        self.values = {v: 0 for v in variables}
        self.steps, self.time, self.state, self.messages = 0, 0.0, "instantiated", []
        functions = {}
        for t in GET:
            functions[f"fmi2Get{t}"] = GET[t](self._getter(t))
            functions[f"fmi2Set{t}"] = GET[t](self._setter(t))
        functions["fmi2DoStep"] = DO_STEP(self._do_step)
        self.slave = SimpleNamespace(component=id(self), dll=SimpleNamespace(**functions), instanceName=name)

    def _getter(self, t):
        def get(c, vr, n, values):
            names = [self.names[vr[i]] for i in range(n)]
            self.log.append((self.name, f"get{t}", names))
            self.values.update(self.outputs(self.values, self.steps))
            for i, v in enumerate(names):
                values[i] = self.values[v]
            return 0
        return get

    def _setter(self, t):
        def set_(c, vr, n, values):
            names = [self.names[vr[i]] for i in range(n)]
            self.log.append((self.name, f"set{t}", names))
            for i, v in enumerate(names):
                self.values[v] = values[i]
            return 0
        return set_

    def _do_step(self, c, t, h, no_set_prior):
        self.log.append((self.name, "doStep", [round(t, 9)]))
        self.steps += 1
        return 0

    def vr(self, name):
        return self.variables[name].valueReference

    def setup(self, start_time=0.0, stop_time=None, tolerance=None):
        self.state, self.time = "setup", start_time

    def enter_initialization(self):
        self.log.append((self.name, "enter", []))
        self.state = "initialization"

    def exit_initialization(self):
        self.log.append((self.name, "exit", []))
        self.state = "stepping"

    def errors(self):
        return []

    def free(self):
        pass


def stand_ins(log):
    """Counters a, b (Integer n = steps and n2 = 2 n, Boolean odd, Real
    half = n/2, b's offset by 100) into sinks s (echoes its three inputs, with feedthrough)
    and t (sum of two Real inputs, one from each counter)."""
    def counter(offset):
        return lambda v, n: {"n": n, "n2": 2 * n, "odd": n % 2, "half": n / 2 + offset}

    outputs = {"n": "Integer", "n2": "Integer", "odd": "Boolean", "half": "Real"}
    a = StandIn("a", outputs, counter(0), log)
    b = StandIn("b", outputs, counter(100), log)
    s = StandIn("s", {"n_in": "Integer", "odd_in": "Boolean", "half_in": "Real",
                      "n_out": "Integer", "odd_out": "Boolean", "twice": "Real"},
                lambda v, n: {"n_out": v["n_in"], "odd_out": v["odd_in"], "twice": 2 * v["half_in"]}, log)
    t = StandIn("t", {"half_in": "Real", "half2_in": "Real", "sum": "Real"},
                lambda v, n: {"sum": v["half_in"] + v["half2_in"]}, log)
    connections = [("a", "n", "s", "n_in"), ("a", "odd", "s", "odd_in"), ("a", "half", "s", "half_in"),
                   ("b", "half", "t", "half_in"), ("a", "half", "t", "half2_in")]
    return {"a": a, "b": b, "s": s, "t": t}, connections


#: One communication point's propagation, by master.
PROPAGATION = {
    # batches by consecutive target: (a -> s) x 3 types, then (b, a -> t)
    "ordered": [("a", "getInteger", ["n"]), ("a", "getBoolean", ["odd"]), ("a", "getReal", ["half"]),
                ("s", "setInteger", ["n_in"]), ("s", "setBoolean", ["odd_in"]), ("s", "setReal", ["half_in"]),
                ("b", "getReal", ["half"]), ("a", "getReal", ["half"]), ("t", "setReal", ["half_in", "half2_in"])],
    # every output once, then every input
    "jacobi": [("a", "getInteger", ["n"]), ("a", "getBoolean", ["odd"]), ("a", "getReal", ["half"]),
               ("b", "getReal", ["half"]), ("s", "setInteger", ["n_in"]), ("s", "setBoolean", ["odd_in"]),
               ("s", "setReal", ["half_in"]), ("t", "setReal", ["half_in", "half2_in"])],
}


def test_recorded_outputs_of_every_type_land_in_their_columns_once_each():
    # every type of a unit mixed, two Integers in one table, and names given twice
    log = []
    instances, connections = stand_ins(log)
    system = System(instances, connections)
    system.initialize()
    record = {"a": ["half", "n", "odd", "n2", "half", "n"], "b": ["n2", "odd", "n"], "t": ["sum", "sum"]}
    data = system.run(0.4, 0.1, record)
    assert list(data) == ["time", "a.half", "a.n", "a.odd", "a.n2", "b.n2", "b.odd", "b.n", "t.sum"]
    k = np.arange(5)
    expected = {"a.half": k / 2, "a.n": k, "a.odd": k % 2, "a.n2": 2 * k, "b.n2": 2 * k, "b.odd": k % 2, "b.n": k,
                "t.sum": k + 100.0}
    for name, want in expected.items():
        assert data[name].dtype == np.float64, name
        np.testing.assert_array_equal(data[name], want, err_msg=name)


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_integer_and_boolean_connections_one_call_per_fmu_and_type(master):
    log = []
    instances, connections = stand_ins(log)
    system = System(instances, connections, master=master)
    system.initialize()
    # the ordered master propagates once, the Jacobi master once per instance
    passes = 1 if master == "ordered" else len(instances)
    init = [("a", "enter", []), ("b", "enter", []), ("s", "enter", []), ("t", "enter", []),
            *PROPAGATION[master] * passes, ("a", "exit", []), ("b", "exit", []), ("s", "exit", []), ("t", "exit", [])]
    assert log == init
    del log[:]
    record = {"a": ["n"], "s": ["n_out", "odd_out", "twice"], "t": ["sum"]}
    data = system.run(0.5, 0.1, record)
    k = np.arange(6)
    np.testing.assert_array_equal(data["time"], [0.0, 0.1, 0.2, 0.30000000000000004, 0.4, 0.5])
    np.testing.assert_array_equal(data["a.n"], k)
    np.testing.assert_array_equal(data["s.n_out"], k)
    np.testing.assert_array_equal(data["s.odd_out"], k % 2)
    np.testing.assert_array_equal(data["s.twice"], k)
    np.testing.assert_array_equal(data["t.sum"], k + 100.0)
    recording = [("a", "getInteger", ["n"]), ("s", "getInteger", ["n_out"]), ("s", "getBoolean", ["odd_out"]),
                 ("s", "getReal", ["twice"]), ("t", "getReal", ["sum"])]
    point = PROPAGATION[master] + recording
    assert log[:len(point)] == point
    assert log[len(point):len(point) + 4] == [(name, "doStep", [0.0]) for name in "abst"]
    assert len(log) == 6 * len(point) + 5 * 4
