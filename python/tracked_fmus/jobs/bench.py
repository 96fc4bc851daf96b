"""Times runs driven from Python through fmpy, and how much of that is spent
inside the FMUs (figures, not assertions).

    tracked-fmus bench [--fmus dist] [--quick]

- the plant alone, 10 s at 1 ms, through fmpy's wrappers (setReal, doStep,
  getReal per step);
- the three-FMU loop (scenario D_estimated_paper_exact: plant -> estimator
  -> controller -> plant) and plant + controller (B_engineered_real_plant),
  10 s at 1 ms, every output of `scenarios.simulate` recorded at every step:
  - the former driver (fmpy's `getReal`/`setReal` per connection, fmpy's
    `doStep`, rows collected in lists), for comparison;
  - `cosim.System` with the ordered and the Jacobi master: wall time per run
    (instantiation, parameters, initialisation, run, free) and microseconds
    per communication step (the stepping loop alone);
  - the split between the FMUs' C code and Python, measured two ways:
    (1) no-op substitution: the same run with every FMU function replaced by
    a C function that returns at once (`pthread_mutexattr_destroy` of glibc,
    called through ctypes exactly like the FMU's), whose time is Python +
    ctypes; inside the FMUs = real - no-op. (2) instrumented: a separate run
    with `time.perf_counter_ns()` summed around every C call, per FMU; this
    includes ctypes' call overhead (~0.3 us per call) and the timer's.

Compare the time inside the FMUs with bench-fmu's native ns/step (the Rust
benchmark that calls the C ABI without Python).
"""

import ctypes
import dataclasses
import pathlib
import statistics
import time

from tracked_fmus import scenarios as S
from tracked_fmus.cosim import FMICallException, Fmu
from tracked_fmus.cosim.capi import c_function

RUNS = 5


def plant_alone(dist, steps=10_000):
    fmu = Fmu(dist / "TrackedVehiclePlant.fmu", instance_name="bench")
    fmu.initialize()
    slave = fmu.slave
    vr_in = [fmu.vr("omega_l_cmd"), fmu.vr("omega_r_cmd")]
    vr_out = [fmu.vr(n) for n in S.STATE]
    h, t, in_step = 1e-3, 0.0, 0.0
    start = time.perf_counter()
    for k in range(steps):
        slave.setReal(vr_in, [16.88, 15.12])
        s = time.perf_counter()
        slave.doStep(t, h)
        in_step += time.perf_counter() - s
        t = (k + 1) * h
        slave.getReal(vr_out)
    total = time.perf_counter() - start
    fmu.free()
    return total, in_step


def former_run(system, t_end, h, record):
    """The driver as it was before the batched one: per connection one
    fmpy getReal and one setReal, fmpy's doStep, rows in Python lists."""
    import numpy as np

    def accessors(slave, kind):  # fmpy's typed getter and setter of a connection's base type
        return getattr(slave, f"get{kind}"), getattr(slave, f"set{kind}")

    conns = [(accessors(system.fmus[c.source].slave, c.type)[0], system.fmus[c.source].vr(c.output),
              accessors(system.fmus[c.target].slave, c.type)[1], system.fmus[c.target].vr(c.input))
             for c in system.connections]
    vrs = {name: [system.fmus[name].vr(v) for v in names] for name, names in record.items()}
    rows, t0 = [], system.time
    n = int(round((t_end - t0) / h))
    for k in range(n + 1):
        for get, vr_out, set_, vr_in in conns:
            set_([vr_in], get([vr_out]))
        row = [system.time]
        for name, vr in vrs.items():
            row.extend(system.fmus[name].slave.getReal(vr))
        rows.append(row)
        if k == n:
            break
        try:
            for fmu in system.fmus.values():
                fmu.slave.doStep(currentCommunicationPoint=system.time, communicationStepSize=h)
        except FMICallException:
            break
        system.time = t0 + (k + 1) * h
    return np.array(rows)


_noop_source = ctypes.CDLL(None)


class _NoopSlave:  # c_function() binds by name from `.dll`
    dll = _noop_source


def noop_function():
    """A C function that ignores its arguments and returns 0 (fmi2OK), bound
    the way the FMUs' functions are; None if the C library lacks it."""
    try:
        return c_function(_NoopSlave, "pthread_mutexattr_destroy")
    except AttributeError:
        return None


class Timed:
    """A bound C function with perf_counter_ns() summed around each call."""

    def __init__(self, function, totals, key):
        self.function, self.totals, self.key = function, totals, key
        totals.setdefault(key, [0, 0])

    def __call__(self, *args):
        s = time.perf_counter_ns()
        status = self.function(*args)
        entry = self.totals[self.key]
        entry[0] += time.perf_counter_ns() - s
        entry[1] += 1
        return status


def one_run(dist, sc, driver, master="ordered"):
    """(wall s of the whole run, s of the stepping loop, C-call totals)."""
    start = time.perf_counter()
    system, record = S.build(dist, sc, master=master)
    totals = {}
    try:
        system.initialize()
        if driver == "noop":
            noop = noop_function()
            system.instrument(lambda f, name, instance: noop)
        elif driver == "timed":
            system.instrument(lambda f, name, instance: Timed(f, totals, instance))
        loop = time.perf_counter()
        if driver == "former":
            former_run(system, sc.t_end, sc.h, record)
        else:
            system.run(sc.t_end, sc.h, record)
        loop = time.perf_counter() - loop
    finally:
        system.free()
    return time.perf_counter() - start, loop, totals


def median_run(dist, sc, driver, master="ordered", repeats=RUNS):
    runs = [one_run(dist, sc, driver, master) for _ in range(repeats)]
    wall = statistics.median(r[0] for r in runs)
    loop = statistics.median(r[1] for r in runs)
    totals = {k: [statistics.median(r[2][k][i] for r in runs) for i in range(2)] for k in runs[0][2]}
    return wall, loop, totals


def scenario(dist, name, title, t_end=None, repeats=RUNS):
    sc = S.SCENARIOS[name]
    if t_end is not None:
        sc = dataclasses.replace(sc, t_end=t_end)
    steps = int(round(sc.t_end / sc.h))
    us = lambda seconds: seconds / steps * 1e6  # noqa: E731
    print(f"{name} ({title}), {sc.t_end:g} s at h = {sc.h * 1e3:g} ms = {steps} steps, median of {repeats} runs")
    wall, loop, _ = median_run(dist, sc, "former", repeats=repeats)
    print(f"  former driver (fmpy getReal/setReal per connection): wall {wall * 1e3:.0f} ms, {us(loop):.1f} us/step")
    fast = {}
    for master in ["ordered", "jacobi"]:
        wall, loop, _ = fast[master] = median_run(dist, sc, "fast", master, repeats)
        print(f"  System(master={master!r}): wall {wall * 1e3:.0f} ms, {us(loop):.1f} us/step")
    _, real, _ = fast["ordered"]
    noop = noop_function()
    if noop is None:
        print("  (1) no-op substitution: no no-op C function in this C library, skipped")
    else:
        _, python, _ = median_run(dist, sc, "noop", repeats=repeats)
        fmu = max(real - python, 0.0)
        print(f"  (1) no-op substitution, ordered: Python + ctypes {us(python):.1f} us/step "
              f"({100 * python / real:.0f} %), inside the FMUs {us(fmu):.1f} us/step ({100 * fmu / real:.0f} %)")
    _, timed_loop, totals = median_run(dist, sc, "timed", repeats=repeats)
    in_c = sum(t[0] for t in totals.values()) * 1e-9
    calls = sum(t[1] for t in totals.values()) / steps
    per = ", ".join(f"{k} {t[0] * 1e-3 / steps:.1f}" for k, t in totals.items())
    print(f"  (2) perf_counter_ns around each C call, ordered ({calls:.1f} calls/step): in C calls "
          f"{us(in_c):.1f} us/step ({per}), the rest {us(timed_loop - in_c):.1f} us/step "
          f"(of the instrumented loop's {us(timed_loop):.1f})")


def add_arguments(p):
    p.add_argument("--quick", action="store_true",
                   help="a smoke run: one run of each, 1 s of simulated time (the figures are then rough)")


def run(args) -> int:
    dist = args.fmus
    # a smoke run: one run of each, 1 s; else the scenarios' own time, RUNS runs each
    repeats, t_end = (1, 1.0) if args.quick else (RUNS, None)
    steps = int(round((t_end or 10.0) / 1e-3))
    print(f"plant alone through fmpy's wrappers, {steps * 1e-3:g} s at h = 1 ms, median of {repeats} runs")
    runs = [plant_alone(dist, steps) for _ in range(repeats)]
    total, in_step = statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)
    print(f"  setReal, doStep, getReal: wall {total * 1e3:.0f} ms, {total / steps * 1e6:.1f} us/step; "
          f"doStep {in_step * 1e3:.0f} ms ({100 * in_step / total:.0f} %)")
    scenario(dist, "D_estimated_paper_exact", "plant + estimator + controller", t_end, repeats)
    scenario(dist, "B_engineered_real_plant", "plant + controller", t_end, repeats)
    return 0
