"""Random FMI call sequences over the C ABI of a packaged FMU, checked
against a shadow of the standard's state machine.

Each sequence instantiates the FMU and makes `calls` random calls, valid and
invalid: the life cycle (setup, enter and exit initialization, terminate,
reset), steps of good and bad sizes and times, gets and sets of every type
with valid and unknown value references and with non-finite, huge and
out-of-range values, strings of garbage, FMU states taken, restored,
serialized, corrupted and freed. The shadow machine knows which calls the
standard allows in which state and what each successful call does to the
state. A violation is:

- a status outside fmi2OK .. fmi2Pending, or fmi2Fatal;
- a call the state does not allow that does not return fmi2Error;
- a non-finite Real from an fmi2GetReal that returned fmi2OK;
- a caught panic (the layer logs "internal error");
- the process dying (a crash): the test runs this module in a subprocess.

    python tests/call_sequences.py --fmus dist [--seeds 0-99] [--calls 400]

prints one JSON line per FMU: sequences, calls, statuses seen, violations.
An FMI 3.0 archive (`--fmus dist/fmi3`) gets the same sequences through the 3.0
functions (`Sequence3`): the experiment goes to fmi3EnterInitializationMode,
values to fmi3Get/Set{Float64,Int32,Int64,Boolean,String} (with nValues, now
and then a wrong one), fmi3DoStep reports lastSuccessfulTime, and `time` is read
and checked against the shadow's time where 2.0 asks fmi2GetRealStatus. The
shadow's state names are the 2.0 ones (3.0's StepMode is StepComplete, its
StepDiscarded is StepFailed: the same table).

`--me` drives the Model Exchange interface of an FMU that offers it (the
plant, 2.0 or 3.0: `SequenceME`, `SequenceME3`), against the ME table
(`ALLOWED_ME`: Event Mode after initialization, Continuous-Time Mode): besides
the life cycle, values and FMU states, fmi2/3SetTime, SetContinuousStates
(plausible, non-finite or huge states, a wrong nx, NULL), the derivatives,
states, nominals and event indicators (fmi3GetNumberOf* too), Event Mode and
its iteration, CompletedIntegratorStep, and DoStep (a Co-Simulation function:
always refused). A violation is then also: states set with a non-finite value
or a wrong nx not refused; a derivative, state, nominal or output read with OK
that is not finite; states read back other than the ones set; an event
iteration or integrator step that asks for anything (the plant has no events).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import pathlib
import random
import sys

from fmpy import read_model_description

from tracked_fmus.cosim.fmu import Fmu, unroute

MODELS = ["TrackedVehiclePlant", "TrackedVehicleController", "TrackedVehicleEstimator"]
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)

ALLOWED = {
    "setup": {"Instantiated"},
    "enter": {"Instantiated"},
    "exit": {"InitializationMode"},
    "terminate": {"StepComplete", "StepFailed"},
    "get": {"InitializationMode", "StepComplete", "StepFailed", "Terminated", "Error"},
    "set": {"Instantiated", "InitializationMode", "StepComplete"},
    "step": {"StepComplete"},
    "status": {"StepComplete", "StepFailed", "Terminated"},
    "reset": None,  # always
    "fmu_state": None,
}

#: The ME table (2.0 and 3.0 alike for this layer): the states an instance of Model Exchange goes
#: through, and which of them allow each call.
ALLOWED_ME = {
    "setup": {"Instantiated"},
    "enter": {"Instantiated"},
    "exit": {"InitializationMode"},
    "terminate": {"EventMode", "ContinuousTimeMode"},
    "get": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated", "Error"},
    "set": {"Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode"},
    "step": set(),  # fmi2DoStep/fmi3DoStep: Co-Simulation only
    "status": set(),  # fmi2Get*Status: Co-Simulation only
    "event": {"ContinuousTimeMode"},  # fmi2/3EnterEventMode
    "update": {"EventMode"},  # fmi2NewDiscreteStates, fmi3UpdateDiscreteStates
    "ct": {"EventMode"},  # fmi2/3EnterContinuousTimeMode
    "completed": {"ContinuousTimeMode"},
    "time": {"EventMode", "ContinuousTimeMode"},
    "set_states": {"ContinuousTimeMode"},
    "continuous": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated", "Error"},
    "nominals": {"Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "count": None,  # fmi3GetNumberOf*
    "reset": None,
    "fmu_state": None,
}

REALS = [0.0, 1.0, -1.0, 1e-3, 8.0, -0.8, 0.5, 1e6, -1e6, 1e300, -1e308, 5e-324, math.nan, math.inf, -math.inf]
STEPS = [1e-3, 1e-3, 1e-3, 2e-3, 0.01, 0.1, 1.0, 0.0, -1e-3, math.nan, math.inf, 5e-324]
INTEGERS = [0, 1, 2, -1, 7, 2**31 - 1, -(2**31)]
STRINGS = [b"0,0; 10,0; 20,5", b"0,0; 12,0; 24,0; 30,5; 24,10; 12,10; 0,10", b"", b"garbage", b"0,0;;;1", b"nan,0; 1,1",
           b"x" * 5000, "\u00e9\u00e8".encode(), b"0,0; 1e308,0"]


class Sequence:
    """One instance, its shadow state and the C functions with their argument types."""

    #: The states in which every Real output read with OK must be finite.
    RUNNING = {"StepComplete"}

    def __init__(self, fmu_path: pathlib.Path, rng: random.Random):
        self.rng = rng
        self.fmu = Fmu(fmu_path, instance_name="fuzz", logging_on=rng.random() < 0.5)
        self.c = ctypes.c_void_p(self.fmu.slave.component if not isinstance(self.fmu.slave.component, ctypes.c_void_p)
                                 else self.fmu.slave.component.value)
        dll = self.fmu.slave.dll
        self.f = {}
        vp, u, d, i, sz = ctypes.c_void_p, ctypes.c_uint, ctypes.c_double, ctypes.c_int, ctypes.c_size_t
        for name, args in {
            "fmi2SetupExperiment": [vp, i, d, d, i, d],
            "fmi2EnterInitializationMode": [vp], "fmi2ExitInitializationMode": [vp],
            "fmi2Terminate": [vp], "fmi2Reset": [vp],
            "fmi2DoStep": [vp, d, d, i],
            "fmi2GetReal": [vp, vp, sz, vp], "fmi2SetReal": [vp, vp, sz, vp],
            "fmi2GetInteger": [vp, vp, sz, vp], "fmi2SetInteger": [vp, vp, sz, vp],
            "fmi2GetBoolean": [vp, vp, sz, vp], "fmi2SetBoolean": [vp, vp, sz, vp],
            "fmi2GetString": [vp, vp, sz, vp], "fmi2SetString": [vp, vp, sz, vp],
            "fmi2GetRealStatus": [vp, i, vp],
            "fmi2GetFMUstate": [vp, vp], "fmi2SetFMUstate": [vp, vp], "fmi2FreeFMUstate": [vp, vp],
            "fmi2SerializedFMUstateSize": [vp, vp, vp], "fmi2SerializeFMUstate": [vp, vp, vp, sz],
            "fmi2DeSerializeFMUstate": [vp, vp, sz, vp],
        }.items():
            fn = getattr(dll, name)
            fn.argtypes, fn.restype = args, ctypes.c_int
            self.f[name] = fn
        md = self.fmu.description
        self.by_type = {t: [v.valueReference for v in md.modelVariables if v.type == t or
                            (t == "Integer" and v.type == "Enumeration")]
                        for t in ("Real", "Integer", "Boolean", "String")}
        self.outputs = {v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"}
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        self.state, self.time = "Instantiated", 0.0
        self.saved: list[tuple[ctypes.c_void_p, str, float]] = []
        self.violations: list[str] = []
        self.statuses: dict[str, int] = {}
        #: calls made in each shadow state, and successful steps
        self.visited: dict[str, int] = {}
        self.steps = 0

    # -- bookkeeping -------------------------------------------------------

    def check(self, call: str, kind: str, status: int, allowed: bool):
        self.statuses[str(status)] = self.statuses.get(str(status), 0) + 1
        self.visited[self.state] = self.visited.get(self.state, 0) + 1
        if call.endswith("DoStep") and status == OK:
            self.steps += 1
        if status not in (OK, WARNING, DISCARD, ERROR, PENDING):
            self.violations.append(f"{call} in {self.state}: status {status}")
        if not allowed and status != ERROR:
            self.violations.append(f"{call} not allowed in {self.state} returned {status}, not fmi2Error")

    def allowed(self, kind: str) -> bool:
        states = ALLOWED[kind]
        return states is None or self.state in states

    def vrs(self, base: str) -> list[int]:
        pool = self.by_type[base] or [0]
        n = self.rng.choice([0, 1, 1, 2, 3, 5])
        out = [self.rng.choice(pool) for _ in range(n)]
        if out and self.rng.random() < 0.15:
            out[self.rng.randrange(len(out))] = self.rng.choice([9999, 2**32 - 1, 123456])
        return out

    # -- the calls ---------------------------------------------------------

    def setup(self):
        allowed = self.allowed("setup")
        start = self.rng.choice([0.0, 0.0, 1.5, -2.0, math.nan])
        stop_defined = self.rng.random() < 0.3
        status = self.f["fmi2SetupExperiment"](self.c, self.rng.random() < 0.3, 1e-6, start, stop_defined,
                                                start + self.rng.choice([10.0, 0.5, -1.0]))
        self.check("fmi2SetupExperiment", "setup", status, allowed)
        if allowed and status <= WARNING:
            self.time = start

    def lifecycle(self, kind: str, name: str, to: str):
        allowed = self.allowed(kind)
        status = self.f[name](self.c)
        self.check(name, kind, status, allowed)
        if allowed and status <= WARNING:
            self.state = to
            if kind == "reset":
                self.time = 0.0

    def step(self):
        allowed = self.allowed("step")
        h = self.rng.choice(STEPS)
        t = self.time if self.rng.random() < 0.85 else self.time + self.rng.choice([1.0, -0.5, math.nan])
        status = self.f["fmi2DoStep"](self.c, t, h, 1)
        bad = not (math.isfinite(h) and h > 0.0 and math.isfinite(t) and abs(t - self.time) <= 1e-9 * (1 + abs(t)))
        self.check("fmi2DoStep", "step", status, allowed)
        if allowed and bad and status != ERROR:
            self.violations.append(f"fmi2DoStep(t={t}, h={h}) at time {self.time} returned {status}, not fmi2Error")
        if allowed and status <= WARNING:
            self.time = t + h
        elif allowed and status == DISCARD:
            self.state = "StepFailed"

    def get(self, base: str):
        allowed = self.allowed("get")
        vrs = self.vrs(base)
        n = len(vrs)
        vr = (ctypes.c_uint * max(n, 1))(*vrs)
        ctype = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p}[base]
        values = (ctype * max(n, 1))()
        status = self.f[f"fmi2Get{base}"](self.c, ctypes.cast(vr, ctypes.c_void_p), n, ctypes.cast(values, ctypes.c_void_p))
        self.check(f"fmi2Get{base}", "get", status, allowed)
        if base == "Real" and status == OK and self.state in self.RUNNING:
            for r, v in zip(vrs, values[:n]):
                if r in self.outputs and not math.isfinite(v):
                    self.violations.append(f"fmi2GetReal: output vr {r} = {v} with fmi2OK")

    def set(self, base: str):
        allowed = self.allowed("set")
        vrs = self.vrs(base)
        n = len(vrs)
        vr = (ctypes.c_uint * max(n, 1))(*vrs)
        if base == "Real":
            values = (ctypes.c_double * max(n, 1))(*[self.rng.choice(REALS) for _ in range(n)])
        elif base in ("Integer", "Boolean"):
            pool = INTEGERS if base == "Integer" else [0, 1, 2, -1]
            values = (ctypes.c_int * max(n, 1))(*[self.rng.choice(pool) for _ in range(n)])
        else:
            values = (ctypes.c_char_p * max(n, 1))(*[self.rng.choice(STRINGS) for _ in range(n)])
        status = self.f[f"fmi2Set{base}"](self.c, ctypes.cast(vr, ctypes.c_void_p), n, ctypes.cast(values, ctypes.c_void_p))
        self.check(f"fmi2Set{base}", "set", status, allowed)
        if base == "Real" and n and any(not math.isfinite(v) for v in values[:n]) and status not in (ERROR,):
            if allowed:
                self.violations.append(f"fmi2SetReal of a non-finite value returned {status}, not fmi2Error")

    def poison(self):
        """An input far beyond anything physical, so that steps that must fail (fmi2Discard, the
        state StepFailed) are reached by design and not by the luck of the draw."""
        if not self.inputs:
            return self.set("Real")
        allowed = self.allowed("set")
        vr = (ctypes.c_uint * 1)(self.rng.choice(self.inputs))
        value = (ctypes.c_double * 1)(self.rng.choice([1e308, -1e308, 1e300, -1e300, 1e30]))
        status = self.f["fmi2SetReal"](self.c, ctypes.cast(vr, ctypes.c_void_p), 1, ctypes.cast(value, ctypes.c_void_p))
        self.check("fmi2SetReal", "set", status, allowed)

    def status(self):
        allowed = self.allowed("status")
        value = ctypes.c_double()
        status = self.f["fmi2GetRealStatus"](self.c, 2, ctypes.byref(value))  # fmi2LastSuccessfulTime
        self.check("fmi2GetRealStatus", "status", status, allowed)

    #: The FMU state functions' names (FMI 3.0: `Sequence3.STATE_FUNCTIONS`).
    STATE_FUNCTIONS = {"get": "fmi2GetFMUstate", "set": "fmi2SetFMUstate", "free": "fmi2FreeFMUstate",
                       "size": "fmi2SerializedFMUstateSize", "serialize": "fmi2SerializeFMUstate",
                       "deserialize": "fmi2DeSerializeFMUstate"}

    def fmu_state(self):
        n = self.STATE_FUNCTIONS
        r = self.rng.random()
        if r < 0.35 or not self.saved:
            s = ctypes.c_void_p()
            status = self.f[n["get"]](self.c, ctypes.byref(s))
            self.check(n["get"], "fmu_state", status, True)
            if status <= WARNING:
                self.saved.append((s, self.state, self.time))
        elif r < 0.6:
            s, state, time = self.rng.choice(self.saved)
            status = self.f[n["set"]](self.c, s)
            self.check(n["set"], "fmu_state", status, True)
            if status <= WARNING:
                self.state, self.time = state, time
        elif r < 0.7:
            k = self.rng.randrange(len(self.saved))
            s, _, _ = self.saved.pop(k)
            status = self.f[n["free"]](self.c, ctypes.byref(s))
            self.check(n["free"], "fmu_state", status, True)
        else:
            s, state, time = self.rng.choice(self.saved)
            size = ctypes.c_size_t()
            status = self.f[n["size"]](self.c, s, ctypes.byref(size))
            self.check(n["size"], "fmu_state", status, True)
            if status > WARNING:
                return
            buffer = (ctypes.c_char * size.value)()
            status = self.f[n["serialize"]](self.c, s, buffer, size.value)
            self.check(n["serialize"], "fmu_state", status, True)
            data = bytearray(buffer.raw)
            corrupt = self.rng.random() < 0.5 and len(data) > 0
            if corrupt:
                k = self.rng.randrange(len(data))
                data[k] ^= 1 << self.rng.randrange(8)
            if self.rng.random() < 0.1 and len(data) > 0:
                data = data[: self.rng.randrange(len(data))]
                corrupt = True
            raw = (ctypes.c_char * max(len(data), 1)).from_buffer_copy(bytes(data) or b"\0")
            out = ctypes.c_void_p()
            status = self.f[n["deserialize"]](self.c, raw, len(data), ctypes.byref(out))
            self.check(n["deserialize"], "fmu_state", status, True)
            if corrupt and status != ERROR:
                self.violations.append(f"a corrupted serialized state was accepted ({status})")
            if status <= WARNING:
                self.saved.append((out, state, time))

    def actions(self):
        """(weight, call) of every kind of call a sequence makes."""
        return [
            (0.06, self.setup),
            (0.06, lambda: self.lifecycle("enter", "fmi2EnterInitializationMode", "InitializationMode")),
            (0.06, lambda: self.lifecycle("exit", "fmi2ExitInitializationMode", "StepComplete")),
            (0.22, self.step),
            (0.02, lambda: self.lifecycle("terminate", "fmi2Terminate", "Terminated")),
            (0.05, lambda: self.lifecycle("reset", "fmi2Reset", "Instantiated")),
            (0.10, lambda: self.get("Real")), (0.03, lambda: self.get("Integer")),
            (0.02, lambda: self.get("Boolean")), (0.02, lambda: self.get("String")),
            (0.08, lambda: self.set("Real")), (0.02, self.poison), (0.04, lambda: self.set("Integer")),
            (0.03, lambda: self.set("Boolean")), (0.03, lambda: self.set("String")),
            (0.03, self.status),
            (0.15, self.fmu_state),
        ]

    def run(self, calls: int):
        actions = self.actions()
        weights = [w for w, _ in actions]
        for _ in range(calls):
            self.rng.choices(actions, weights)[0][1]()
        for s, _, _ in self.saved:
            self.f[self.STATE_FUNCTIONS["free"]](self.c, ctypes.byref(s))
        panics = [m.message for m in self.fmu.messages if "internal error" in m.message]
        self.violations += [f"caught panic: {m[:300]}" for m in panics]
        self.fmu.slave.freeInstance()
        self.fmu.slave = None
        unroute(self.fmu)


class Sequence3(Sequence):
    """The same sequences through the FMI 3.0 functions of a 3.0 archive (see the module)."""

    STATE_FUNCTIONS = {"get": "fmi3GetFMUState", "set": "fmi3SetFMUState", "free": "fmi3FreeFMUState",
                       "size": "fmi3SerializedFMUStateSize", "serialize": "fmi3SerializeFMUState",
                       "deserialize": "fmi3DeserializeFMUState"}
    #: 3.0 type -> (C type of its values, pool of values to set)
    TYPES = {"Float64": (ctypes.c_double, REALS), "Int32": (ctypes.c_int32, INTEGERS),
             "Int64": (ctypes.c_int64, INTEGERS + [2**40, -(2**63)]), "Boolean": (ctypes.c_uint8, [0, 1, 2, 255]),
             "String": (ctypes.c_char_p, STRINGS)}

    def __init__(self, fmu_path: pathlib.Path, rng: random.Random):
        self.rng = rng
        self.fmu = Fmu(fmu_path, instance_name="fuzz3", logging_on=rng.random() < 0.5)
        self.c = ctypes.c_void_p(self.fmu.slave.component)
        dll = self.fmu.slave.dll
        self.f = {}
        vp, d, b, sz = ctypes.c_void_p, ctypes.c_double, ctypes.c_bool, ctypes.c_size_t
        for name, args in {
            "fmi3EnterInitializationMode": [vp, b, d, d, b, d], "fmi3ExitInitializationMode": [vp],
            "fmi3Terminate": [vp], "fmi3Reset": [vp],
            "fmi3DoStep": [vp, d, d, b, vp, vp, vp, vp],
            **{f"fmi3{kind}{t}": [vp, vp, sz, vp, sz] for kind in ("Get", "Set") for t in self.TYPES},
            "fmi3GetFMUState": [vp, vp], "fmi3SetFMUState": [vp, vp], "fmi3FreeFMUState": [vp, vp],
            "fmi3SerializedFMUStateSize": [vp, vp, vp], "fmi3SerializeFMUState": [vp, vp, vp, sz],
            "fmi3DeserializeFMUState": [vp, vp, sz, vp],
        }.items():
            fn = getattr(dll, name)
            fn.argtypes, fn.restype = args, ctypes.c_int
            self.f[name] = fn
        md = self.fmu.description
        kind = {"Float64": "Float64", "Int32": "Int32", "Enumeration": "Int64", "Boolean": "Boolean", "String": "String"}
        self.by_type = {t: [v.valueReference for v in md.modelVariables if kind.get(v.type) == t] for t in self.TYPES}
        self.time_vr = self.fmu.vr("time")
        self.outputs = {v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"}
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Float64"]
        self.state, self.time = "Instantiated", 0.0
        self.saved = []
        self.violations = []
        self.statuses = {}
        self.visited = {}
        self.steps = 0

    def enter(self):
        """fmi3EnterInitializationMode with an experiment, good or bad."""
        allowed = self.allowed("enter")
        start = self.rng.choice([0.0, 0.0, 1.5, -2.0, math.nan])
        stop_defined = self.rng.random() < 0.3
        stop = start + self.rng.choice([10.0, 0.5, -1.0])
        status = self.f["fmi3EnterInitializationMode"](self.c, self.rng.random() < 0.3, 1e-6, start, stop_defined, stop)
        self.check("fmi3EnterInitializationMode", "enter", status, allowed)
        bad = not math.isfinite(start) or (stop_defined and not stop >= start)
        if allowed and bad and status != ERROR:
            self.violations.append(f"fmi3EnterInitializationMode(start={start}, stop={stop}) returned {status}")
        if allowed and status <= WARNING:
            self.state, self.time = "InitializationMode", start

    def step(self):
        allowed = self.allowed("step")
        h = self.rng.choice(STEPS)
        t = self.time if self.rng.random() < 0.85 else self.time + self.rng.choice([1.0, -0.5, math.nan])
        flags = [ctypes.c_bool(True) for _ in range(3)]
        last = ctypes.c_double(math.nan)
        status = self.f["fmi3DoStep"](self.c, t, h, True, *(ctypes.byref(f) for f in flags), ctypes.byref(last))
        bad = not (math.isfinite(h) and h > 0.0 and math.isfinite(t) and abs(t - self.time) <= 1e-9 * (1 + abs(t)))
        self.check("fmi3DoStep", "step", status, allowed)
        if allowed and bad and status != ERROR:
            self.violations.append(f"fmi3DoStep(t={t}, h={h}) at time {self.time} returned {status}, not fmi3Error")
        if allowed and status <= WARNING:
            if last.value != t + h or flags[0].value or flags[2].value:
                self.violations.append(f"fmi3DoStep(t={t}, h={h}) OK with lastSuccessfulTime {last.value}, "
                                       f"eventHandlingNeeded {flags[0].value}, earlyReturn {flags[2].value}")
            self.time = t + h
        elif allowed and status == DISCARD:
            self.state = "StepFailed"

    def values(self, base: str, n: int, setting: bool):
        ctype, pool = self.TYPES[base]
        if setting:
            return (ctype * max(n, 1))(*[self.rng.choice(pool) for _ in range(n)])
        return (ctype * max(n, 1))()

    def call_values(self, kind: str, base: str, vrs: list[int]):
        n = len(vrs)
        vr = (ctypes.c_uint32 * max(n, 1))(*vrs)
        values = self.values(base, n, kind == "Set")
        n_values = n if self.rng.random() < 0.95 else n + 1  # a wrong nValues must be refused
        name = f"fmi3{kind}{base}"
        status = self.f[name](self.c, ctypes.cast(vr, ctypes.c_void_p), n, ctypes.cast(values, ctypes.c_void_p), n_values)
        self.check(name, kind.lower(), status, self.allowed(kind.lower()))
        if n_values != n and status != ERROR:
            self.violations.append(f"{name} with nValues {n_values} for {n} value references returned {status}")
        return status, values

    def get(self, base: str):
        base = {"Real": "Float64", "Integer": self.rng.choice(["Int32", "Int64"])}.get(base, base)
        vrs = self.vrs(base)
        if base == "Float64" and self.rng.random() < 0.2:
            vrs.append(self.time_vr)
        status, values = self.call_values("Get", base, vrs)
        if base == "Float64" and status == OK:
            for r, v in zip(vrs, values[: len(vrs)]):
                if r in self.outputs and self.state in self.RUNNING and not math.isfinite(v):
                    self.violations.append(f"fmi3GetFloat64: output vr {r} = {v} with fmi3OK")
                if r == self.time_vr and v != self.time:
                    self.violations.append(f"fmi3GetFloat64(time) = {v} in {self.state}, the shadow's time {self.time}")

    def set(self, base: str):
        base = {"Real": "Float64", "Integer": self.rng.choice(["Int32", "Int64"])}.get(base, base)
        vrs = self.vrs(base)
        if base == "Float64" and self.rng.random() < 0.05:
            vrs.append(self.time_vr)  # never settable
        status, values = self.call_values("Set", base, vrs)
        if status != ERROR and base == "Float64" and any(not math.isfinite(v) for v in values[: len(vrs)]):
            self.violations.append(f"fmi3SetFloat64 of a non-finite value returned {status}, not fmi3Error")
        if status != ERROR and self.time_vr in vrs:
            self.violations.append(f"fmi3SetFloat64 of time returned {status}, not fmi3Error")

    def poison(self):
        if not self.inputs:
            return self.set("Real")
        vr = (ctypes.c_uint32 * 1)(self.rng.choice(self.inputs))
        value = (ctypes.c_double * 1)(self.rng.choice([1e308, -1e308, 1e300, -1e300, 1e30]))
        status = self.f["fmi3SetFloat64"](self.c, ctypes.cast(vr, ctypes.c_void_p), 1, ctypes.cast(value, ctypes.c_void_p), 1)
        self.check("fmi3SetFloat64", "set", status, self.allowed("set"))

    def status(self):
        """FMI 3.0 has no status functions: `time`, read, must be the shadow's time."""
        self.get("Float64")

    def actions(self):
        return [
            (0.12, self.enter),
            (0.06, lambda: self.lifecycle("exit", "fmi3ExitInitializationMode", "StepComplete")),
            (0.22, self.step),
            (0.02, lambda: self.lifecycle("terminate", "fmi3Terminate", "Terminated")),
            (0.05, lambda: self.lifecycle("reset", "fmi3Reset", "Instantiated")),
            (0.10, lambda: self.get("Real")), (0.03, lambda: self.get("Integer")),
            (0.02, lambda: self.get("Boolean")), (0.02, lambda: self.get("String")),
            (0.08, lambda: self.set("Real")), (0.02, self.poison), (0.04, lambda: self.set("Integer")),
            (0.03, lambda: self.set("Boolean")), (0.03, lambda: self.set("String")),
            (0.03, self.status),
            (0.15, self.fmu_state),
        ]


class MeFmu:
    """A Model Exchange instance of a packaged FMU through fmpy's `FMU2Model` or `FMU3Model`, with
    what the sequences use of `Fmu` (`description`, `slave`, `messages`, `vr`), its log collected
    through the package's logger routing."""

    def __init__(self, fmu_path: pathlib.Path, instance_name: str, logging_on: bool):
        from tracked_fmus.cosim.fmu import model_exchange_model

        self.messages = []
        md, self.slave = model_exchange_model(self, fmu_path, instance_name, logging_on)
        self.description = md
        self.variables = {v.name: v for v in md.modelVariables}

    _log = Fmu._log
    vr = Fmu.vr


#: Plausible continuous states of the plant (x, y, theta, v, v_lat, omega), and values that must
#: be refused or that strain the right-hand side.
PLAUSIBLE_STATES = [(-1.0, -2.0, 0.0, 1.0, 0.0, 0.1), (3.0, 4.0, 0.5, 6.0, 0.1, -0.6), (0.0,) * 6,
                    (1e3, -1e3, 40.0, 15.0, -2.0, 3.0)]
STRAINED = [1e300, -1e308, 1e6, -1e6, 5e-324]
NON_FINITE = [math.nan, math.inf, -math.inf]


class MeCalls:
    """The Model Exchange calls of a sequence, for both versions (`NAMES`: the C names)."""

    NAMES: dict[str, str] = {}
    RUNNING = {"EventMode", "ContinuousTimeMode"}

    def me_setup(self):
        """What both ME sequences add to their instance after `Sequence.__init__`'s bookkeeping."""
        md = self.fmu.description
        self.states_of = [d.variable.derivative.valueReference for d in md.derivatives]
        self.nx = len(self.states_of)
        self.x = None  # the states last set, while the shadow knows them
        self.me_checks = {"set_states": 0, "read_back": 0, "derivatives": 0}

    def allowed(self, kind: str) -> bool:
        states = ALLOWED_ME[kind]
        return states is None or self.state in states

    def plain(self, kind: str, to: str | None = None):
        """A call with the instance as its only argument (Event Mode, Continuous-Time Mode)."""
        name = self.NAMES[kind]
        allowed = self.allowed(kind)
        status = self.f[name](self.c)
        self.check(name, kind, status, allowed)
        if allowed and status <= WARNING and to is not None:
            self.state = to

    def set_time(self):
        allowed = self.allowed("time")
        t = self.rng.choice([self.time, self.time + 1e-3, self.time + 0.37, self.time - 0.1, 1e9, math.nan, math.inf])
        name = self.NAMES["time"]
        status = self.f[name](self.c, t)
        self.check(name, "time", status, allowed)
        if not math.isfinite(t) and status != ERROR:
            self.violations.append(f"{name}({t}) returned {status}, not Error")
        if allowed and status <= WARNING:
            self.time = t

    def set_states(self):
        allowed = self.allowed("set_states")
        x = list(self.rng.choice(PLAUSIBLE_STATES))
        r = self.rng.random()
        if r < 0.3:
            x = [v + self.rng.gauss(0.0, 0.5) for v in x]
        elif r < 0.45:
            x[self.rng.randrange(self.nx)] = self.rng.choice(NON_FINITE)
        elif r < 0.55:
            x[self.rng.randrange(self.nx)] = self.rng.choice(STRAINED)
        n = self.nx if self.rng.random() < 0.9 else self.rng.choice([0, 1, self.nx - 1, self.nx + 1])
        null = self.rng.random() < 0.03 and n > 0
        values = (ctypes.c_double * max(len(x), n, 1))(*x)
        name = self.NAMES["set_states"]
        status = self.f[name](self.c, None if null else ctypes.cast(values, ctypes.c_void_p), n)
        self.check(name, "set_states", status, allowed)
        bad = null or n != self.nx or not all(math.isfinite(v) for v in x)
        if bad and status != ERROR:
            self.violations.append(f"{name}(n={n}, null={null}, x={x}) returned {status}, not Error")
        if allowed and not bad and status <= WARNING:
            self.x = x
            self.me_checks["set_states"] += 1

    def continuous(self, what: str):
        """The derivatives, the states or the nominals (`what`), with a right or wrong nx."""
        kind = "nominals" if what == "nominals" else "continuous"
        allowed = self.allowed(kind)
        n = self.nx if self.rng.random() < 0.9 else self.rng.choice([0, 1, self.nx + 1])
        null = self.rng.random() < 0.03 and n > 0
        out = (ctypes.c_double * max(n, 1))(*[math.nan] * max(n, 1))
        name = self.NAMES[what]
        status = self.f[name](self.c, None if null else ctypes.cast(out, ctypes.c_void_p), n)
        self.check(name, kind, status, allowed)
        if (null or n != self.nx) and status != ERROR:
            self.violations.append(f"{name}(n={n}, null={null}) returned {status}, not Error")
        if status != OK or null or n != self.nx:
            return
        values = list(out[:n])
        if not all(math.isfinite(v) for v in values):
            self.violations.append(f"{name} returned {values} with OK in {self.state}")
        if what == "nominals" and not all(v > 0 for v in values):
            self.violations.append(f"{name} returned {values}: nominals must be positive")
        if what == "states" and self.x is not None:
            self.me_checks["read_back"] += 1
            if values != self.x:
                self.violations.append(f"{name} returned {values} after the states {self.x} were set")
        if what == "derivatives":
            self.me_checks["derivatives"] += 1

    def event_indicators(self):
        allowed = self.allowed("continuous")
        n = self.rng.choice([0, 0, 0, 1, 3])
        out = (ctypes.c_double * max(n, 1))()
        name = self.NAMES["indicators"]
        status = self.f[name](self.c, ctypes.cast(out, ctypes.c_void_p), n)
        self.check(name, "continuous", status, allowed)
        if n != 0 and status != ERROR:
            self.violations.append(f"{name}(n={n}) returned {status}: the model has no event indicators")

    def completed(self):
        allowed = self.allowed("completed")
        flags = [ctypes.c_int(7), ctypes.c_int(7)] if self.NAMES["completed"].startswith("fmi2") else \
            [ctypes.c_bool(True), ctypes.c_bool(True)]
        null = self.rng.random() < 0.05
        name = self.NAMES["completed"]
        status = self.f[name](self.c, True, None if null else ctypes.byref(flags[0]), ctypes.byref(flags[1]))
        self.check(name, "completed", status, allowed)
        if null and status != ERROR:
            self.violations.append(f"{name} with a NULL enterEventMode returned {status}")
        if status <= WARNING and not null and (flags[0].value or flags[1].value):
            self.violations.append(f"{name} asks for an event or the end ({flags[0].value}, {flags[1].value})")

    def me_actions(self, exit_name: str):
        return [
            (0.07, lambda: self.lifecycle("exit", exit_name, "EventMode")),
            (0.01, lambda: self.lifecycle("terminate", self.NAMES["terminate"], "Terminated")),
            (0.015, lambda: self.lifecycle("reset", self.NAMES["reset"], "Instantiated")),
            (0.05, self.update),
            (0.08, lambda: self.plain("ct", "ContinuousTimeMode")),
            (0.03, lambda: self.plain("event", "EventMode")),
            (0.08, self.set_time),
            (0.12, self.set_states),
            (0.10, lambda: self.continuous("derivatives")),
            (0.05, lambda: self.continuous("states")),
            (0.02, lambda: self.continuous("nominals")),
            (0.02, self.event_indicators),
            (0.04, self.completed),
            (0.02, self.step),
            (0.08, lambda: self.get("Real")), (0.02, lambda: self.get("Integer")),
            (0.01, lambda: self.get("Boolean")), (0.01, lambda: self.get("String")),
            (0.05, lambda: self.set("Real")), (0.01, self.poison), (0.02, lambda: self.set("Integer")),
            (0.01, lambda: self.set("Boolean")), (0.01, lambda: self.set("String")),
            (0.08, self.fmu_state),
        ]

    def fmu_state(self):
        super().fmu_state()
        self.x = None  # a state set may have brought other continuous states


class SequenceME(MeCalls, Sequence):
    """Model Exchange of a 2.0 archive through the fmi2 functions (see the module)."""

    NAMES = {"ct": "fmi2EnterContinuousTimeMode", "event": "fmi2EnterEventMode", "time": "fmi2SetTime",
             "set_states": "fmi2SetContinuousStates", "derivatives": "fmi2GetDerivatives",
             "states": "fmi2GetContinuousStates", "nominals": "fmi2GetNominalsOfContinuousStates",
             "indicators": "fmi2GetEventIndicators", "completed": "fmi2CompletedIntegratorStep",
             "update": "fmi2NewDiscreteStates", "terminate": "fmi2Terminate", "reset": "fmi2Reset"}

    def __init__(self, fmu_path: pathlib.Path, rng: random.Random):
        self.rng = rng
        self.fmu = MeFmu(fmu_path, "fuzzme", rng.random() < 0.5)
        self.c = ctypes.c_void_p(self.fmu.slave.component)
        dll = self.fmu.slave.dll
        self.f = {}
        vp, u, d, i, sz = ctypes.c_void_p, ctypes.c_uint, ctypes.c_double, ctypes.c_int, ctypes.c_size_t
        for name, args in {
            "fmi2SetupExperiment": [vp, i, d, d, i, d],
            "fmi2EnterInitializationMode": [vp], "fmi2ExitInitializationMode": [vp],
            "fmi2Terminate": [vp], "fmi2Reset": [vp], "fmi2DoStep": [vp, d, d, i],
            **{f"fmi2{k}{t}": [vp, vp, sz, vp] for k in ("Get", "Set") for t in ("Real", "Integer", "Boolean", "String")},
            "fmi2GetRealStatus": [vp, i, vp],
            "fmi2GetFMUstate": [vp, vp], "fmi2SetFMUstate": [vp, vp], "fmi2FreeFMUstate": [vp, vp],
            "fmi2SerializedFMUstateSize": [vp, vp, vp], "fmi2SerializeFMUstate": [vp, vp, vp, sz],
            "fmi2DeSerializeFMUstate": [vp, vp, sz, vp],
            "fmi2EnterEventMode": [vp], "fmi2NewDiscreteStates": [vp, vp], "fmi2EnterContinuousTimeMode": [vp],
            "fmi2CompletedIntegratorStep": [vp, i, vp, vp], "fmi2SetTime": [vp, d],
            "fmi2SetContinuousStates": [vp, vp, sz], "fmi2GetDerivatives": [vp, vp, sz],
            "fmi2GetEventIndicators": [vp, vp, sz], "fmi2GetContinuousStates": [vp, vp, sz],
            "fmi2GetNominalsOfContinuousStates": [vp, vp, sz],
        }.items():
            fn = getattr(dll, name)
            fn.argtypes, fn.restype = args, ctypes.c_int
            self.f[name] = fn
        md = self.fmu.description
        self.by_type = {t: [v.valueReference for v in md.modelVariables if v.type == t or
                            (t == "Integer" and v.type == "Enumeration")]
                        for t in ("Real", "Integer", "Boolean", "String")}
        self.outputs = {v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"}
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        self.state, self.time = "Instantiated", 0.0
        self.saved, self.violations, self.statuses, self.visited, self.steps = [], [], {}, {}, 0
        self.me_setup()

    def update(self):
        allowed = self.allowed("update")
        info = (ctypes.c_int * 8)(*[7] * 8)  # fmi2EventInfo: five fmi2Booleans, then a double at byte 24
        null = self.rng.random() < 0.05
        status = self.f["fmi2NewDiscreteStates"](self.c, None if null else ctypes.cast(info, ctypes.c_void_p))
        self.check("fmi2NewDiscreteStates", "update", status, allowed)
        if null and status != ERROR:
            self.violations.append(f"fmi2NewDiscreteStates(NULL) returned {status}")
        if status <= WARNING and not null and any(info[:5]):
            self.violations.append(f"fmi2NewDiscreteStates asks for {list(info[:5])}: the plant has no events")

    def lifecycle(self, kind, name, to):
        super().lifecycle(kind, name, to)
        if kind in ("reset", "exit"):
            self.x = None

    def actions(self):
        return [(0.04, self.setup),
                (0.07, lambda: self.lifecycle("enter", "fmi2EnterInitializationMode", "InitializationMode")),
                *self.me_actions("fmi2ExitInitializationMode")]


class SequenceME3(MeCalls, Sequence3):
    """Model Exchange of a 3.0 archive through the fmi3 functions (see the module)."""

    NAMES = {"ct": "fmi3EnterContinuousTimeMode", "event": "fmi3EnterEventMode", "time": "fmi3SetTime",
             "set_states": "fmi3SetContinuousStates", "derivatives": "fmi3GetContinuousStateDerivatives",
             "states": "fmi3GetContinuousStates", "nominals": "fmi3GetNominalsOfContinuousStates",
             "indicators": "fmi3GetEventIndicators", "completed": "fmi3CompletedIntegratorStep",
             "update": "fmi3UpdateDiscreteStates", "terminate": "fmi3Terminate", "reset": "fmi3Reset"}

    def __init__(self, fmu_path: pathlib.Path, rng: random.Random):
        self.rng = rng
        self.fmu = MeFmu(fmu_path, "fuzzme3", rng.random() < 0.5)
        self.c = ctypes.c_void_p(self.fmu.slave.component)
        dll = self.fmu.slave.dll
        self.f = {}
        vp, d, b, sz = ctypes.c_void_p, ctypes.c_double, ctypes.c_bool, ctypes.c_size_t
        for name, args in {
            "fmi3EnterInitializationMode": [vp, b, d, d, b, d], "fmi3ExitInitializationMode": [vp],
            "fmi3Terminate": [vp], "fmi3Reset": [vp],
            "fmi3DoStep": [vp, d, d, b, vp, vp, vp, vp],
            **{f"fmi3{kind}{t}": [vp, vp, sz, vp, sz] for kind in ("Get", "Set") for t in self.TYPES},
            "fmi3GetFMUState": [vp, vp], "fmi3SetFMUState": [vp, vp], "fmi3FreeFMUState": [vp, vp],
            "fmi3SerializedFMUStateSize": [vp, vp, vp], "fmi3SerializeFMUState": [vp, vp, vp, sz],
            "fmi3DeserializeFMUState": [vp, vp, sz, vp],
            "fmi3EnterEventMode": [vp], "fmi3UpdateDiscreteStates": [vp] * 7, "fmi3EnterContinuousTimeMode": [vp],
            "fmi3CompletedIntegratorStep": [vp, b, vp, vp], "fmi3SetTime": [vp, d],
            "fmi3SetContinuousStates": [vp, vp, sz], "fmi3GetContinuousStateDerivatives": [vp, vp, sz],
            "fmi3GetEventIndicators": [vp, vp, sz], "fmi3GetContinuousStates": [vp, vp, sz],
            "fmi3GetNominalsOfContinuousStates": [vp, vp, sz],
            "fmi3GetNumberOfContinuousStates": [vp, vp], "fmi3GetNumberOfEventIndicators": [vp, vp],
        }.items():
            fn = getattr(dll, name)
            fn.argtypes, fn.restype = args, ctypes.c_int
            self.f[name] = fn
        md = self.fmu.description
        kind = {"Float64": "Float64", "Int32": "Int32", "Enumeration": "Int64", "Boolean": "Boolean", "String": "String"}
        self.by_type = {t: [v.valueReference for v in md.modelVariables if kind.get(v.type) == t] for t in self.TYPES}
        self.time_vr = self.fmu.vr("time")
        self.outputs = {v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"}
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Float64"]
        self.state, self.time = "Instantiated", 0.0
        self.saved, self.violations, self.statuses, self.visited, self.steps = [], [], {}, {}, 0
        self.me_setup()

    def update(self):
        allowed = self.allowed("update")
        flags = [ctypes.c_bool(True) for _ in range(5)]
        when = ctypes.c_double(math.nan)
        pointers = [ctypes.byref(f) for f in flags] + [ctypes.byref(when)]
        null = self.rng.random() < 0.05
        if null:
            pointers[self.rng.randrange(6)] = None
        status = self.f["fmi3UpdateDiscreteStates"](self.c, *pointers)
        self.check("fmi3UpdateDiscreteStates", "update", status, allowed)
        if null and status != ERROR:
            self.violations.append(f"fmi3UpdateDiscreteStates with a NULL argument returned {status}")
        if status <= WARNING and not null and any(f.value for f in flags):
            self.violations.append(f"fmi3UpdateDiscreteStates asks for {[f.value for f in flags]}: the plant has no events")

    def count(self, states: bool):
        name = "fmi3GetNumberOfContinuousStates" if states else "fmi3GetNumberOfEventIndicators"
        n = ctypes.c_size_t(12345)
        null = self.rng.random() < 0.1
        status = self.f[name](self.c, None if null else ctypes.byref(n))
        self.check(name, "count", status, True)
        if null and status != ERROR:
            self.violations.append(f"{name}(NULL) returned {status}")
        if not null and (status != OK or n.value != (self.nx if states else 0)):
            self.violations.append(f"{name} returned {status}, {n.value}")

    def lifecycle(self, kind, name, to):
        super().lifecycle(kind, name, to)
        if kind in ("reset", "exit"):
            self.x = None

    def actions(self):
        return [(0.09, self.enter), (0.01, lambda: self.count(True)), (0.01, lambda: self.count(False)),
                *self.me_actions("fmi3ExitInitializationMode")]


def fuzz(fmu_path: pathlib.Path, seeds, calls: int, me: bool = False) -> dict:
    """The summary of `calls` random calls per seed on `fmu_path` (`me`: on its Model Exchange
    interface)."""
    summary = {"fmu": fmu_path.name, "interface": "ModelExchange" if me else "CoSimulation", "sequences": 0,
               "calls": 0, "statuses": {}, "states": {}, "steps": 0, "violations": []}
    if me:
        summary["me_checks"] = {}
    three = read_model_description(str(fmu_path)).fmiVersion.startswith("3")
    kind = {(False, False): Sequence, (True, False): Sequence3, (False, True): SequenceME, (True, True): SequenceME3}
    for seed in seeds:
        sequence = kind[three, me](fmu_path, random.Random(seed))
        sequence.run(calls)
        for k, v in getattr(sequence, "me_checks", {}).items():
            summary["me_checks"][k] = summary["me_checks"].get(k, 0) + v
        summary["sequences"] += 1
        summary["calls"] += calls
        for k, v in sequence.statuses.items():
            summary["statuses"][k] = summary["statuses"].get(k, 0) + v
        for k, v in sequence.visited.items():
            summary["states"][k] = summary["states"].get(k, 0) + v
        summary["steps"] += sequence.steps
        summary["violations"] += [f"seed {seed}: {v}" for v in sequence.violations[:5]]
    return summary


def seed_range(text: str) -> range:
    a, _, b = text.partition("-")
    return range(int(a), int(b or a) + 1)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmus", type=pathlib.Path, default=pathlib.Path("dist"))
    p.add_argument("--seeds", type=seed_range, default=seed_range("0-19"))
    p.add_argument("--calls", type=int, default=400)
    p.add_argument("--models", nargs="*", default=None,
                   help="default: the three FMUs, or with --me the plant (the one that offers Model Exchange)")
    p.add_argument("--me", action="store_true", help="the Model Exchange interface")
    args = p.parse_args(argv)
    for model in args.models or (["TrackedVehiclePlant"] if args.me else MODELS):
        print(json.dumps(fuzz(args.fmus / f"{model}.fmu", args.seeds, args.calls, args.me)), flush=True)


if __name__ == "__main__":
    main()
