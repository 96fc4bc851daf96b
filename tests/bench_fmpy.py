"""Times 10 s of the plant at 1 ms driven from fmpy's low-level API, and
how much of that is spent inside the FMU.

    python tests/bench_fmpy.py dist/TrackedVehiclePlant.fmu

Figures, not assertions. The time inside fmi2DoStep is measured around each
call (it includes ctypes' own call overhead, so it is an upper bound of the
native time); compare with bench-fmu's native ns/step.
"""

import pathlib
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from cosim import Fmu  # noqa: E402


def once(path):
    fmu = Fmu(path, instance_name="bench")
    fmu.initialize()
    slave = fmu.slave
    vr_in = [fmu.vr("omega_l_cmd"), fmu.vr("omega_r_cmd")]
    vr_out = [fmu.vr(n) for n in ["x", "y", "theta", "v", "v_lat", "omega"]]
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
    return total, in_step


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "dist/TrackedVehiclePlant.fmu"
    runs = [once(path) for _ in range(5)]
    total = statistics.median(r[0] for r in runs)
    in_step = statistics.median(r[1] for r in runs)
    print("plant, 10 s at h = 1 ms from fmpy's low-level API (setReal, doStep, getReal per step), median of 5 runs")
    print(f"  wall time {total * 1e3:.1f} ms; inside doStep (incl. ctypes) {in_step * 1e3:.1f} ms = {100 * in_step / total:.0f} %")


if __name__ == "__main__":
    main()
