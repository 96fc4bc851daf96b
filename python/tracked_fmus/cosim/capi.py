"""An FMU's C functions called directly through ctypes, for the stepping loop.

fmpy's `FMU2Slave.getReal([...])` builds two ctypes arrays from Python lists
on every call and goes through `FMU2Slave.fmi2GetReal`, a Python method
(`_FMU._call`) that looks the C function up, logs the call if an
`fmiCallLogger` is set and raises `FMICallException` for a status above
fmi2Warning: about 2.6 us per call, of which the FMU's own work is a small
part. Here each C function is bound once from its address in the loaded
library (`slave.dll`, the library fmpy loaded) as a ctypes function without
argument conversion, and every argument is a ctypes object built once (the
component, value-reference arrays, sizes, pointers into preallocated numpy
buffers), so a call costs ctypes' bare overhead (~0.3 us). The caller checks
the status (`check`); fmpy's call logger is not invoked.
"""

from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException

#: Return type fmi2Status (int); no argtypes: arguments go as the ctypes
#: objects they are, unconverted and unchecked.
_PROTOTYPE = ctypes.CFUNCTYPE(ctypes.c_int)

#: Base type -> numpy dtype of its C type (fmi2Real = double, fmi2Integer =
#: int, fmi2Boolean = int).
DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}
#: The same for FMI 3.0 (fmi3Float64 = double, fmi3Int32 = int32_t, fmi3Boolean =
#: bool, one byte), by the base type's 2.0 name.
DTYPES3 = {"Real": np.float64, "Integer": np.int32, "Boolean": np.uint8}
#: The FMI 3.0 C name of each base type (fmi3GetFloat64, ...).
NAMES3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)


def c_function(slave, name: str):
    """The C function `name` of the library behind an fmpy slave, unwrapped."""
    address = ctypes.cast(getattr(slave.dll, name), ctypes.c_void_p).value
    function = _PROTOTYPE(address)
    function.argtypes = None
    return function


def pointer(array: np.ndarray, offset: int = 0) -> ctypes.c_void_p:
    """Address of `array[offset]` (the array must outlive the pointer)."""
    return ctypes.c_void_p(array.ctypes.data + offset * array.itemsize)


def failed(function: str, status: int, instance: str) -> FMICallException:
    """The exception fmpy would raise, plus the instance's name."""
    e = FMICallException(function=function, status=status)
    e.instance = instance
    return e


class Unit:
    """One FMU instance's C functions, bound once."""

    def __init__(self, name: str, fmu):
        self.name, self.fmu = name, fmu
        slave = fmu.slave
        component = slave.component
        if isinstance(component, ctypes.c_void_p):
            component = component.value
        self.component = ctypes.c_void_p(component)
        self.version = getattr(fmu, "version", 2)  # anything without one drives FMI 2.0 functions
        self.dtypes = DTYPES3 if self.version == 3 else DTYPES
        self.c_names = {t: f"fmi3{{}}{NAMES3[t]}" if self.version == 3 else f"fmi2{{}}{t}" for t in DTYPES}
        self.get = {t: c_function(slave, self.c_names[t].format("Get")) for t in DTYPES}
        self.set = {t: c_function(slave, self.c_names[t].format("Set")) for t in DTYPES}
        self.do_step_name = "fmi3DoStep" if self.version == 3 else "fmi2DoStep"
        self.do_step = c_function(slave, self.do_step_name)
        if self.version == 3:  # the outputs of fmi3DoStep, written at every step, never read
            self._step_flags = [ctypes.c_bool() for _ in range(3)] + [ctypes.c_double()]
        #: Arrays that pointers in prepared calls point into.
        self.keep: list[np.ndarray] = []

    def base_type(self, variable: str) -> str:
        """The variable's base type by its FMI 2.0 name (Real, Integer, Boolean)."""
        t = self.fmu.variables[variable].type
        if self.version == 3:
            t = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}.get(t, t)
        elif t == "Enumeration":  # read and written as an fmi2Integer
            t = "Integer"
        if t not in DTYPES:
            raise ValueError(f"{self.name}.{variable}: {t} variables cannot be connected or recorded")
        return t

    def call(self, kind: str, base: str, vrs, values: ctypes.c_void_p):
        """A prepared fmi2Get<base> (kind 'get') or fmi2Set<base> ('set') of
        the value references `vrs` from/into the buffer at `values`: a tuple
        (function, arguments, C name, instance name)."""
        vr = np.array(vrs, dtype=np.uint32)
        self.keep.append(vr)
        function = (self.get if kind == "get" else self.set)[base]
        args = (self.component, pointer(vr), ctypes.c_size_t(len(vr)), values)
        if self.version == 3:  # nValues: every variable is a scalar
            args += (ctypes.c_size_t(len(vr)),)
        return function, args, self.c_names[base].format(kind.capitalize()), self.name

    def step_args(self, now: ctypes.c_double, step: ctypes.c_double, no_set_prior: bool) -> tuple:
        """The arguments of a prepared fmi2DoStep / fmi3DoStep (`now` and `step` are read at each
        call)."""
        if self.version == 3:
            return (self.component, now, step, ctypes.c_bool(no_set_prior),
                    *(ctypes.byref(flag) for flag in self._step_flags))
        return self.component, now, step, ctypes.c_int(int(no_set_prior))


def run_calls(calls):
    """Runs prepared calls in order; raises for a status above fmi2Warning."""
    for function, args, name, instance in calls:
        status = function(*args)
        if status > WARNING:
            raise failed(name, status, instance)
