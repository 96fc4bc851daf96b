"""One FMU instance driven through fmpy's `FMU2Slave` (an FMI 2.0 archive) or
`FMU3Slave` (an FMI 3.0 archive, `dist/fmi3/`), with a logger of its own, and the
single-FMU helpers (`run`, `status_of`)."""

from __future__ import annotations

import atexit
import ctypes
import pathlib
import shutil
from dataclasses import dataclass, field

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

try:  # formats the variadic message natively, as C importers do
    from fmpy.logging import addLoggerProxy
except Exception:  # pragma: no cover - fmpy without its native helper
    addLoggerProxy = None

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]

_extracted: dict[str, str] = {}
_by_id: dict[int, "Fmu"] = {}
_next_id = 0


def _route_message(env, instance, status, category, message):
    fmu = _by_id.get(env or 0)
    if fmu is not None:
        fmu._log(env, instance, status, category, message)


_route = fmi2CallbackLoggerTYPE(_route_message)
_descriptions: dict[str, object] = {}

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def routed_callbacks(owner) -> fmi2CallbackFunctions:
    """fmi2 callbacks whose logger hands each message to `owner._log(env, instance, status,
    category, message)`: fmpy's native printf proxy keeps one Python logger for the whole
    process, so every instance logs through the same function, which routes each message by the
    componentEnvironment we hand the FMU. `owner` keeps the callbacks alive (`_callbacks`,
    `_alloc`, `_free`) and its routing id in `_id`; `unroute(owner)` removes it once its instance
    is freed."""
    global _next_id
    _next_id += 1
    owner._id = _next_id
    _by_id[owner._id] = owner
    cb = owner._callbacks = fmi2CallbackFunctions()
    cb.componentEnvironment = ctypes.c_void_p(owner._id)
    cb.logger = _route
    owner._alloc = fmi2CallbackAllocateMemoryTYPE(lambda n, size: _libc.calloc(n, size))
    owner._free = fmi2CallbackFreeMemoryTYPE(lambda p: _libc.free(p))
    cb.allocateMemory, cb.freeMemory = owner._alloc, owner._free
    if addLoggerProxy is not None:
        addLoggerProxy(ctypes.byref(cb))
    return cb


def unroute(owner) -> None:
    """Removes `owner` from the logger routing of `routed_callbacks` (after its instance is
    freed: the table would keep it alive, and nothing is left to log for it)."""
    _by_id.pop(getattr(owner, "_id", None), None)


def model_exchange_model(owner, fmu_path, instance_name: str, logging_on: bool = False):
    """An instantiated Model Exchange model of the archive `fmu_path` (fmpy's `FMU2Model` or
    `FMU3Model`, by the archive's version) whose log goes to `owner._log` as an `Fmu`'s does;
    returns (its model description, the model)."""
    md, unzipdir = unpacked(fmu_path)
    args = dict(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.modelExchange.modelIdentifier,
                instanceName=instance_name)
    if md.fmiVersion.startswith("3"):
        owner._id = None
        model = FMU3Model(**args)
        model.instantiate(loggingOn=logging_on, logMessage=lambda env, status, category, message: owner._log(
            env, instance_name.encode(), status, category, message))
    else:
        callbacks = routed_callbacks(owner)
        model = FMU2Model(**args)
        model.instantiate(callbacks=callbacks, loggingOn=logging_on)
    return md, model


def unpacked(fmu_path) -> tuple[object, str]:
    """The model description and the extraction folder of an .fmu (cached
    for the process; the folders are removed when it exits)."""
    key = str(pathlib.Path(fmu_path).resolve())
    if key not in _extracted:
        if not _extracted:
            atexit.register(_remove_extracted)
        _descriptions[key] = read_model_description(key)
        _extracted[key] = extract(key)
    return _descriptions[key], _extracted[key]


def _remove_extracted():
    """Removes the extraction folders (a loaded library's file may go on
    Linux and macOS; where the system refuses, the folder stays)."""
    for folder in _extracted.values():
        shutil.rmtree(folder, ignore_errors=True)


@dataclass
class LogMessage:
    instance: str
    status: int
    category: str
    message: str

    def __str__(self):
        return f"[{STATUS[self.status] if self.status < 6 else self.status}] {self.category}: {self.message}"


class Fmu:
    """One instance of an FMU, stepped by the caller. The FMI version is the
    archive's (`version`: 2 or 3); the methods are the same for both (FMI 3.0 has
    no fmi3SetupExperiment: `setup` keeps the experiment for
    fmi3EnterInitializationMode)."""

    def __init__(self, fmu_path, instance_name="instance", logging_on=False, guid=None, messages=None):
        """`messages`: a list to collect this instance's log into (default: a
        new one), so that a refused instantiation can still be inspected."""
        self.description, self.unzipdir = unpacked(fmu_path)
        self.instance_name = instance_name
        md = self.description
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages: list[LogMessage] = [] if messages is None else messages
        self.version = 3 if md.fmiVersion.startswith("3") else 2
        self._experiment = (None, 0.0, None)
        if self.version == 3:
            # fmi3LogMessageCallback carries no instance name and no printf format: each
            # instance gets its own callback (fmpy keeps it alive on the slave).
            self._id = None
            self.slave = FMU3Slave(
                guid=md.guid if guid is None else guid,
                unzipDirectory=self.unzipdir,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=instance_name,
            )
            self.slave.instantiate(loggingOn=logging_on, logMessage=self._log3)
            self.time = 0.0
            self.state = "instantiated"
            return
        callbacks = routed_callbacks(self)
        self.slave = FMU2Slave(
            guid=md.guid if guid is None else guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(callbacks=callbacks, loggingOn=logging_on)
        self.time = 0.0
        self.state = "instantiated"

    def _log3(self, env, status, category, message):
        self._log(env, self.instance_name.encode(), status, category, message)

    def _log(self, env, instance, status, category, message):
        self.messages.append(
            LogMessage(
                (instance or b"").decode(errors="replace"),
                status,
                (category or b"").decode(errors="replace"),
                (message or b"").decode(errors="replace"),
            )
        )

    # -- values by name ----------------------------------------------------

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def set(self, **values):
        """Set variables by name; the type comes from the description. A
        refused value raises `FMICallException` naming the instance, the
        variable and the FMU's logged reason (`.instance` holds the name)."""
        for name, value in values.items():
            try:
                self._set_one(name, value)
            except FMICallException as e:
                reason = self.errors()[-1] if self.errors() else str(e)
                refused = FMICallException(function=e.function, status=e.status)
                refused.args = (f"{self.instance_name}: {e.function}({name} = {value!r}): {reason}",)
                refused.instance = self.instance_name
                raise refused from e

    def _set_one(self, name, value):
        v = self.variables[name]
        if self.version == 3:
            if v.type == "Float64":
                self.slave.setFloat64([v.valueReference], [float(value)])
            elif v.type == "Int32":
                self.slave.setInt32([v.valueReference], [int(value)])
            elif v.type == "Enumeration":  # set with fmi3SetInt64, by item value or item name
                self.slave.setInt64([v.valueReference], [enumeration_value(v, value)])
            elif v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            else:
                self.slave.setString([v.valueReference], [str(value)])
            return
        if v.type == "Real":
            self.slave.setReal([v.valueReference], [float(value)])
        elif v.type == "Integer":
            self.slave.setInteger([v.valueReference], [int(value)])
        elif v.type == "Enumeration":  # set with fmi2SetInteger, by item value or item name
            self.slave.setInteger([v.valueReference], [enumeration_value(v, value)])
        elif v.type == "Boolean":
            self.slave.setBoolean([v.valueReference], [bool(value)])
        else:
            self.slave.setString([v.valueReference], [str(value)])

    def get(self, *names):
        """Real values by name: one float for one name, else a list."""
        values = self.get_reals([self.vr(n) for n in names])
        return values[0] if len(names) == 1 else values

    def get_reals(self, vrs):
        """Real (FMI 3.0: Float64) values by value reference."""
        return self.slave.getFloat64(vrs) if self.version == 3 else self.slave.getReal(vrs)

    # -- life cycle --------------------------------------------------------

    # `state` follows the calls made through these methods (not calls made
    # on `slave` directly): "instantiated", "setup" (experiment set up,
    # parameters set), "initialization" (in initialization mode), "stepping".

    def setup(self, start_time=0.0, stop_time=None, tolerance=None, **parameters):
        """Everything before initialization mode: fmi2SetupExperiment, then
        the parameters (and any start values) by name."""
        if self.version == 3:  # the experiment goes to fmi3EnterInitializationMode
            self._experiment = (tolerance, start_time, stop_time)
        else:
            self.slave.setupExperiment(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
        self.set(**parameters)
        self.time = start_time
        self.state = "setup"

    def enter_initialization(self):
        if self.version == 3:
            tolerance, start_time, stop_time = self._experiment
            self.slave.enterInitializationMode(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
        else:
            self.slave.enterInitializationMode()
        self.state = "initialization"

    def exit_initialization(self):
        self.slave.exitInitializationMode()
        self.state = "stepping"

    def initialize(self, start_time=0.0, **parameters):
        """This instance alone: setup, parameters, enter and exit
        initialization mode (a connected system lets `System.initialize`
        do the last two, with the connections propagated in between)."""
        self.setup(start_time, **parameters)
        self.enter_initialization()
        self.exit_initialization()

    def step(self, h: float):
        self.slave.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def free(self):
        if self.slave is not None:
            try:
                self.slave.terminate()
            except FMICallException:
                pass  # e.g. after an fmi2Error: freeing is still allowed
            self.slave.freeInstance()
            self.slave = None
        unroute(self)

    def errors(self) -> list[str]:
        return [m.message for m in self.messages if m.status >= 2]


def enumeration_value(variable, value) -> int:
    """The integer of an Enumeration variable's item, given its value or its name."""
    if isinstance(value, str):
        for item in variable.declaredType.items:
            if item.name == value:
                return int(item.value)
        names = ", ".join(item.name for item in variable.declaredType.items)
        raise ValueError(f"{variable.name}: {value!r} is not one of its items ({names})")
    return int(value)


def status_of(call, *args) -> int:
    """The FMI status a call through fmpy returned (fmpy raises above Warning)."""
    try:
        call(*args)
        return 0
    except FMICallException as e:
        return e.status


def run(fmu: Fmu, t_end: float, h: float, outputs, inputs=None, record_every=1):
    """Step `fmu` to `t_end` by `h`; `inputs(t)` (a dict) is applied before
    each step. Returns a dict of numpy arrays: 'time' and each output."""
    n = int(round((t_end - fmu.time) / h))
    vrs = [fmu.vr(o) for o in outputs]
    rows = [[fmu.time] + list(fmu.get_reals(vrs))]
    t0 = fmu.time
    for k in range(n):
        if inputs is not None:
            fmu.set(**inputs(fmu.time))
        fmu.slave.doStep(currentCommunicationPoint=fmu.time, communicationStepSize=h)
        fmu.time = t0 + (k + 1) * h
        if (k + 1) % record_every == 0 or k == n - 1:
            rows.append([fmu.time] + list(fmu.get_reals(vrs)))
    data = np.array(rows)
    result = {"time": data[:, 0]}
    for i, o in enumerate(outputs):
        result[o] = data[:, i + 1]
    return result
