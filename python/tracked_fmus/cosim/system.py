"""FMU instances connected output -> input, initialised and stepped together
by a master algorithm of the caller's choice, with batched direct C calls."""

from __future__ import annotations

import ctypes
import math
from typing import NamedTuple

import numpy as np

from .capi import DISCARD, WARNING, FMICallException, Unit, failed, pointer, run_calls

MASTERS = ("ordered", "jacobi")
#: A communication point short of a scheduled change's time by at most this
#: fraction of the communication step has reached it (the rounding of
#: t0 + k h), as the plant's GPS clock does with its sample instants.
CHANGE_TIME_TOL = 1e-6


class Change(NamedTuple):
    """A scheduled change of a variable of one instance during a run (a
    tunable parameter, such as the plant's terrain): `fmi2Set<type>` of
    `value` at the first communication point t >= `time`."""

    time: float
    unit: str
    name: str
    value: object


class Connection(NamedTuple):
    source: str
    output: str
    target: str
    input: str
    #: base type, the same at both ends: "Real", "Integer" or "Boolean"
    type: str


def _grouped(items, key):
    """{key: [items with that key]} in order of first appearance."""
    groups: dict = {}
    for item in items:
        groups.setdefault(key(item), []).append(item)
    return groups


class System:
    """FMU instances connected output -> input by name, stepped together.

    `instances` maps names to `Fmu`s; `connections` are `(source, output,
    target, input)` tuples of instance names and variable names, Real,
    Integer or Boolean (the same type at both ends). At every communication
    point the master moves the connected values, then `before_step` runs (if
    given), the recorded outputs are read, and every FMU steps (`fmi2DoStep`,
    in the order of `instances`). The master is one of:

    - ``"ordered"`` (default), the Gauss-Seidel-like propagation of fmpy's
      own drivers and of OMSimulator: the connections are applied in the
      order given; consecutive connections into the same target make one
      batch, for which each of their sources' outputs are read (one
      `fmi2Get<type>` per source and type) just before the target's inputs
      are set (one `fmi2Set<type>` per type). An output with direct
      feedthrough therefore reflects the inputs set earlier at the same
      point: list plant -> controller before controller -> plant and the
      plant gets the command computed from its present state. (A connection
      out of the batch's own target starts a new batch, so that it too reads
      the inputs just set.)
    - ``"jacobi"``, the master of OSP libcosim and PyFMI's master algorithm:
      every connected output of every FMU is read first (one get per source
      and type), then every input is set (one set per target and type). The
      order of `connections` does not matter; a unit with direct feedthrough
      answers its inputs of the previous point, a delay of one communication
      step around every loop.

    `initialize()` initialises the instances as such importers do: every
    instance enters initialization mode, the connections are propagated once
    with the same master (so each unit sees the others' initial outputs), and
    every instance exits initialization mode. Set the parameters before
    (`Fmu.setup(**parameters)`). Instances initialised one by one
    (`Fmu.initialize`) may be connected too; they then see each other's
    outputs first at the first communication point.

    `run(..., changes=[(time, instance, variable, value), ...])` sets
    variables during the run (a tunable parameter: the ground under the
    plant), each at the first communication point t >= time, before anything
    else happens at that point: the values then moved, recorded and stepped
    from are those after the change, the same under both masters. Changes
    due at the same point are made in the order given.

    The C functions are called directly (see `capi`): per communication point
    one get per source FMU and type, one set per target FMU and type, one
    `fmi2DoStep` per FMU and one `fmi2GetReal` per recorded FMU, written
    straight into a preallocated numpy array. A status above fmi2Warning
    raises `FMICallException` (with the instance's name in `.instance`),
    except fmi2Discard from `fmi2DoStep`, which ends `run` gracefully (see
    there).
    """

    def __init__(self, instances: dict, connections, master: str = "ordered"):
        if master not in MASTERS:
            raise ValueError(f"master {master!r}: expected one of {MASTERS}")
        self.fmus = instances
        self.master = master
        self._units = {name: Unit(name, fmu) for name, fmu in instances.items()}
        versions = {unit.version for unit in self._units.values()}
        if len(versions) > 1:  # the buffers between them would hold other C types
            raise ValueError("the instances mix FMI 2.0 and FMI 3.0 archives: connect FMUs of one version")
        #: Base type -> numpy dtype of its C type in the instances' FMI version.
        self._dtypes = next(iter(self._units.values())).dtypes if self._units else {}
        self.connections: list[Connection] = []
        for src, out, dst, inp in connections:
            s, d = self._units[src], self._units[dst]
            t_out, t_in = s.base_type(out), d.base_type(inp)
            if t_out != t_in:
                raise ValueError(f"{src}.{out} ({t_out}) -> {dst}.{inp} ({t_in}): the types differ")
            self.connections.append(Connection(src, out, dst, inp, t_out))
        self._prepare()
        times = {fmu.time for fmu in instances.values()}
        if len(times) > 1:
            raise ValueError(f"the instances are at different times: {sorted(times)}")
        self.time = times.pop() if times else 0.0
        self.failure = None

    # -- the masters, as lists of prepared C calls -------------------------

    def _vrs(self, name, variables):
        fmu = self.fmus[name]
        return [fmu.vr(v) for v in variables]

    def _ordered_calls(self):
        batches: list[tuple[str, list[Connection]]] = []
        for c in self.connections:
            if batches and batches[-1][0] == c.target and c.source != c.target:
                batches[-1][1].append(c)
            else:
                batches.append((c.target, [c]))
        calls = []
        for target, batch in batches:
            gets, sets = [], []
            for base, conns in _grouped(batch, lambda c: c.type).items():
                # One buffer per batch and type, laid out by source so that
                # each source's get fills a contiguous slice and the target's
                # set reads the whole buffer.
                by_source = _grouped(conns, lambda c: c.source)
                buffer = np.zeros(len(conns), dtype=self._dtypes[base])
                self._units[target].keep.append(buffer)
                offset, inputs = 0, []
                for source, cs in by_source.items():
                    gets.append(self._units[source].call("get", base, self._vrs(source, [c.output for c in cs]),
                                                         pointer(buffer, offset)))
                    inputs += [c.input for c in cs]
                    offset += len(cs)
                sets.append(self._units[target].call("set", base, self._vrs(target, inputs), pointer(buffer)))
            calls += gets + sets
        return calls

    def _jacobi_calls(self):
        gets, copies, sets = [], [], []
        for base, conns in _grouped(self.connections, lambda c: c.type).items():
            # Each connected output read once (one get per source), then
            # copied into the targets' layout if the two differ.
            read = _grouped(dict.fromkeys((c.source, c.output) for c in conns), lambda so: so[0])
            outputs = np.zeros(sum(len(so) for so in read.values()), dtype=self._dtypes[base])
            slot_of_output, slot = {}, 0
            for source, so in read.items():
                gets.append(self._units[source].call("get", base, self._vrs(source, [o for _, o in so]),
                                                     pointer(outputs, slot)))
                for key in so:
                    slot_of_output[key] = slot
                    slot += 1
            by_target = _grouped(conns, lambda c: c.target)
            perm = np.array([slot_of_output[(c.source, c.output)] for cs in by_target.values() for c in cs],
                            dtype=np.intp)
            if np.array_equal(perm, np.arange(len(perm))):
                inputs = outputs  # sources and targets line up: no copy
            else:
                inputs = np.zeros(len(perm), dtype=self._dtypes[base])

                def copy(outputs=outputs, perm=perm, inputs=inputs):
                    np.take(outputs, perm, out=inputs)
                    return 0

                copies.append((copy, (), "copy", ""))
            self._units[conns[0].source].keep += [outputs, inputs]
            slot = 0
            for target, cs in by_target.items():
                sets.append(self._units[target].call("set", base, self._vrs(target, [c.input for c in cs]),
                                                     pointer(inputs, slot)))
                slot += len(cs)
        return gets + copies + sets

    def _prepare(self):
        self._propagation = self._ordered_calls() if self.master == "ordered" else self._jacobi_calls()

    def instrument(self, replace):
        """For benchmarks: every bound C function `f` (fmi2Get*, fmi2Set*,
        fmi2DoStep) of every instance becomes `replace(f, c_name,
        instance_name)`, a callable taking the same ctypes arguments and
        returning a status, in `propagate`, `initialize` and `run` from now
        on (to time the calls, or to stand no-op calls in for them)."""
        for unit in self._units.values():
            unit.get = {t: replace(f, unit.c_names[t].format("Get"), unit.name) for t, f in unit.get.items()}
            unit.set = {t: replace(f, unit.c_names[t].format("Set"), unit.name) for t, f in unit.set.items()}
            unit.do_step = replace(unit.do_step, unit.do_step_name, unit.name)
        self._prepare()

    # -- life cycle ----------------------------------------------------------

    def propagate(self):
        """Moves every connected value once, with the system's master."""
        run_calls(self._propagation)

    def initialize(self, start_time=None, stop_time=None, tolerance=None):
        """Enter initialization mode for every instance, propagate the
        connections, exit initialization mode for every instance. The
        ordered master propagates once, in the order of the connections (so a
        chain plant -> estimator -> controller is crossed in one pass, as
        OMSimulator does by sorting the initial dependencies); the Jacobi
        master propagates once per instance, as an importer iterating its
        initialization does, so that an initial value that depends on another
        unit's initial output (the controller's first command on the
        estimator's prior, which depends on the plant's GPS reading) reaches
        its fixed point whatever the chain's length.
        Instances not yet set up get `fmi2SetupExperiment(start_time,
        stop_time, tolerance)` first (`start_time` default: the system's time,
        0); instances set up already keep their settings, but must all start
        at the same time."""
        for fmu in self.fmus.values():
            if fmu.state == "instantiated":
                fmu.setup(self.time if start_time is None else start_time, stop_time, tolerance)
            elif fmu.state != "setup":
                raise RuntimeError(f"instance {fmu.slave.instanceName!r} is in state {fmu.state!r}: "
                                   "System.initialize needs instances that are not initialised yet")
        times = {fmu.time for fmu in self.fmus.values()}
        if len(times) > 1 or (start_time is not None and times != {start_time}):
            raise ValueError(f"the instances start at different times: {sorted(times)}")
        self.time = times.pop() if times else self.time
        for fmu in self.fmus.values():
            fmu.enter_initialization()
        for _ in range(1 if self.master == "ordered" else max(1, len(self.fmus))):
            self.propagate()
        for fmu in self.fmus.values():
            fmu.exit_initialization()

    def _recorder(self, record: dict, n_rows: int):
        """Where the recorded outputs go, and the prepared calls that read
        one record point: returns (columns, data, tables, calls).

        `data` holds time and every Real output, one row per record point;
        each other base type has a table of its own C type (`tables`:
        (table, its columns in `data`)), converted into `data` after the
        run. Every get writes straight into its row: a call is (function,
        arguments, C name, instance, destination, table address, row bytes,
        offset), and `destination` is moved to the row's address + `offset`
        before the call, so a record point makes no Python copy. `columns`
        maps each "instance.variable" (in the order of `record`) to its
        column in `data`."""
        reals, calls, typed = ["time"], [], []
        for name, variables in record.items():
            variables = list(dict.fromkeys(variables))  # a variable named twice is one column
            unit = self._units[name]
            types = [unit.base_type(v) for v in variables]
            vrs = self._vrs(name, variables)
            for base in dict.fromkeys(types):
                idx = [i for i, t in enumerate(types) if t == base]
                names = [f"{name}.{variables[i]}" for i in idx]
                if base == "Real":
                    calls.append((unit, base, [vrs[i] for i in idx], None, 8 * len(reals)))
                    reals += names
                else:
                    table = np.zeros((n_rows, len(idx)), dtype=self._dtypes[base])
                    unit.keep.append(table)
                    calls.append((unit, base, [vrs[i] for i in idx], table, 0))
                    typed.append((table, names))
        # the other types' columns follow the Real ones, each table's together
        columns = {n: i for i, n in enumerate(reals)}
        tables = []
        for table, names in typed:
            tables.append((table, list(range(len(columns), len(columns) + len(names)))))
            for n in names:
                columns[n] = len(columns)
        data = np.empty((n_rows, len(columns)))
        prepared = []
        for unit, base, vrs, table, offset in calls:
            target = data if table is None else table
            destination = ctypes.c_void_p()
            prepared.append((*unit.call("get", base, vrs, destination), destination, target.ctypes.data,
                             target.strides[0], offset))
        ordered = {c: columns[c] for c in ["time"] + [f"{n}.{v}" for n, vs in record.items() for v in vs]}
        return ordered, data, tables, prepared

    def _schedule(self, changes) -> list[Change]:
        """`changes` as `Change`s in the order they are made (by time, then
        as given), each checked to name an instance and one of its variables
        at a finite time: a `ValueError` before the run starts."""
        out = []
        for change in changes or ():
            c = Change(*change)
            if c.unit not in self.fmus:
                raise ValueError(f"change {tuple(c)}: no instance {c.unit!r} (the system has {', '.join(self.fmus)})")
            if c.name not in self.fmus[c.unit].variables:
                raise ValueError(f"change {tuple(c)}: instance {c.unit!r} has no variable {c.name!r}")
            if not (isinstance(c.time, (int, float)) and math.isfinite(c.time)):
                raise ValueError(f"change {tuple(c)}: the time {c.time!r} is not a finite number")
            out.append(c)
        return sorted(out, key=lambda c: c.time)

    def _change(self, c: Change):
        """Makes one scheduled change; a refusal raises the FMU's
        `FMICallException` with the instance's name in `.instance`."""
        try:
            self.fmus[c.unit].set(**{c.name: c.value})
        except FMICallException as e:
            e.instance = c.unit
            raise

    def run(self, t_end: float, h: float, record: dict[str, list[str]], record_every=1, progress=None, before_step=None,
            changes=None):
        """Steps to `t_end`; returns {'time': ..., 'inst.var': ...} arrays of
        the recorded outputs at every `record_every`-th point. A step that an
        FMU discards ends the run early: `self.failure` is then
        `(time, messages)`, else None. `before_step(system)`, if given, runs
        at every communication point after the connections (to script an
        event, such as a sensor dropout). `changes`: (time, instance,
        variable, value) tuples, each set at the first communication point
        t >= time (within `CHANGE_TIME_TOL` h), first thing at that point
        (see the class)."""
        pending = self._schedule(changes)
        pending.reverse()  # popped from the end, the earliest first
        self.failure = None
        t0 = self.time
        n = int(round((t_end - t0) / h))
        n_rows = n // record_every + 1 + (1 if n % record_every else 0)
        columns, data, tables, recording = self._recorder(record, n_rows)
        propagation = self._propagation
        now, step = ctypes.c_double(), ctypes.c_double(h)
        steps = [(u.do_step, u.step_args(now, step, True), u.name, u.do_step_name) for u in self._units.values()]
        fmus = list(self.fmus.values())
        r = 0
        for k in range(n + 1):
            while pending and self.time >= pending[-1].time - CHANGE_TIME_TOL * h:
                self._change(pending.pop())
            for function, args, name, instance in propagation:
                status = function(*args)
                if status > WARNING:
                    raise failed(name, status, instance)
            if before_step is not None:
                before_step(self)
            if k % record_every == 0 or k == n:
                data[r, 0] = self.time
                for function, args, name, instance, destination, address, row_bytes, offset in recording:
                    destination.value = address + r * row_bytes + offset
                    status = function(*args)
                    if status > WARNING:
                        raise failed(name, status, instance)
                r += 1
            if k == n:
                break
            now.value = self.time
            discarded = None
            for do_step, step_args, instance, step_name in steps:
                status = do_step(*step_args)
                if status > WARNING:
                    if status != DISCARD:  # only a discarded step ends a run gracefully
                        raise failed(step_name, status, instance)
                    discarded = failed(step_name, status, instance)
                    break
            if discarded is not None:
                messages = [f"{name}: {m}" for name, f in self.fmus.items() for m in f.errors()]
                self.failure = (self.time, "; ".join(messages) or str(discarded))
                break
            self.time = t0 + (k + 1) * h
            for fmu in fmus:
                fmu.time = self.time
            if progress is not None and (k + 1) % 1000 == 0:
                progress(self.time, t_end)
        for table, cols in tables:
            data[:r, cols] = table[:r]
        return {c: data[:r, i] for c, i in columns.items()}

    def free(self):
        for fmu in self.fmus.values():
            fmu.free()
