"""Times runs driven from fmpy's low-level API, and how much of that is spent
inside the FMUs (figures, not assertions).

    python tests/bench_fmpy.py dist

- the plant alone, 10 s at 1 ms (setReal, doStep, getReal per step);
- the paper's scenario A (ideal loop on the no-slip model, 10 s at 1 ms)
  and B (engineered controller on the real plant) through the co-simulation
  driver of the main job.

The time inside fmi2DoStep is measured around each call, so it includes
ctypes' call overhead; compare with bench-fmu's native ns/step.
"""

import pathlib
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import scenarios as S  # noqa: E402
from cosim import Fmu  # noqa: E402


def plant_alone(dist):
    fmu = Fmu(dist / "TrackedVehiclePlant.fmu", instance_name="bench")
    fmu.initialize()
    slave = fmu.slave
    vr_in = [fmu.vr("omega_l_cmd"), fmu.vr("omega_r_cmd")]
    vr_out = [fmu.vr(n) for n in S.STATE]
    h, t, in_step = 1e-3, 0.0, 0.0
    start = time.perf_counter()
    for k in range(10_000):
        slave.setReal(vr_in, [16.88, 15.12])
        s = time.perf_counter()
        slave.doStep(t, h)
        in_step += time.perf_counter() - s
        t = (k + 1) * h
        slave.getReal(vr_out)
    total = time.perf_counter() - start
    fmu.free()
    return total, {"plant": in_step}


class Timed:
    """Wraps a slave's doStep to add up the time spent in it."""

    def __init__(self, slave):
        self.slave, self.seconds = slave, 0.0
        self.inner = slave.doStep
        slave.doStep = self

    def __call__(self, *args, **kwargs):
        s = time.perf_counter()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - s


def scenario(dist, name):
    sc = S.SCENARIOS[name]
    timers = {}
    original = S.Fmu

    class TimedFmu(original):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            timers[self.slave.instanceName] = Timed(self.slave)

    S.Fmu = TimedFmu
    try:
        start = time.perf_counter()
        S.simulate(dist, sc)
        total = time.perf_counter() - start
    finally:
        S.Fmu = original
    return total, {k: t.seconds for k, t in timers.items()}


def report(label, runs):
    total = statistics.median(r[0] for r in runs)
    parts = {k: statistics.median(r[1][k] for r in runs) for k in runs[0][1]}
    shares = ", ".join(f"{k} doStep {v * 1e3:.0f} ms ({100 * v / total:.0f} %)" for k, v in parts.items())
    print(f"  {label}: wall {total * 1e3:.0f} ms; {shares}")


def main():
    dist = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "dist")
    print("fmpy low-level API, 10 s at h = 1 ms, median of 5 runs")
    report("plant alone (setReal, doStep, getReal)", [plant_alone(dist) for _ in range(5)])
    for name in ["A_ideal_loop_no_slip", "B_engineered_real_plant"]:
        report(f"{name} (plant + controller, all outputs recorded)", [scenario(dist, name) for _ in range(5)])


if __name__ == "__main__":
    main()
