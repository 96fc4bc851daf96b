"""The main job: runs the scenarios through fmpy and writes one CSV per
scenario and the plots into the output folder.

    python tests/main_job.py --fmus dist --out results
"""

from __future__ import annotations

import argparse
import csv
import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from cosim import Fmu, run  # noqa: E402

PLANT_OUTPUTS = ["x", "y", "theta", "v", "v_lat", "omega", "alpha", "u_icr",
                 "sigma_l", "sigma_r", "F_l", "F_r"]


def write_csv(path: pathlib.Path, data: dict[str, np.ndarray]):
    names = list(data)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*(data[n] for n in names)):
            w.writerow([f"{x:.10g}" for x in row])


def progress(label: str, t: float, t_end: float):
    print(f"\r  {label}: t = {t:5.2f} / {t_end:.2f} s", end="", flush=True)


def plant_open_loop(fmus: pathlib.Path, out: pathlib.Path):
    """The paper's vehicle driven by fixed sprocket speeds from the paper's
    start pose: 8 m/s straight for 2 s, then left faster (counter-clockwise
    turn, about 10 m radius), then right faster."""
    fmu = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
    fmu.initialize(x0=-1.0, y0=-2.0)

    def commands(t):
        if t < 2.0:
            return {"omega_l_cmd": 16.0, "omega_r_cmd": 16.0}
        if t < 6.0:
            return {"omega_l_cmd": 16.88, "omega_r_cmd": 15.12}
        return {"omega_l_cmd": 15.12, "omega_r_cmd": 16.88}

    chunks = []
    for t_end in np.arange(1.0, 10.0 + 1e-9, 1.0):
        chunks.append(run(fmu, t_end, 1e-3, PLANT_OUTPUTS, inputs=commands, record_every=10))
        progress("plant_open_loop", fmu.time, 10.0)
    print()
    fmu.free()
    data = {k: np.concatenate([c[k][1:] if i else c[k] for i, c in enumerate(chunks)]) for k in chunks[0]}
    write_csv(out / "plant_open_loop.csv", data)

    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    ax[0, 0].plot(data["x"], data["y"])
    ax[0, 0].plot(data["x"][0], data["y"][0], "o", label="start")
    ax[0, 0].set(xlabel="x [m]", ylabel="y [m]", title="Path of C", aspect="equal")
    ax[0, 0].legend()
    ax[0, 1].plot(data["time"], data["v"], label="v")
    ax[0, 1].plot(data["time"], data["v_lat"], label="v_lat")
    ax[0, 1].plot(data["time"], data["omega"], label="omega [rad/s]")
    ax[0, 1].set(xlabel="t [s]", title="Twist [m/s, rad/s]")
    ax[0, 1].legend()
    ax[1, 0].plot(data["time"], data["sigma_l"], label="sigma_l")
    ax[1, 0].plot(data["time"], data["sigma_r"], label="sigma_r")
    ax[1, 0].set(xlabel="t [s]", title="Track slips", yscale="symlog", ylim=(-1, 1))
    ax[1, 0].set_yscale("symlog", linthresh=1e-3)
    ax[1, 0].legend()
    ax[1, 1].plot(data["time"], data["u_icr"], label="u_icr [m]")
    ax[1, 1].plot(data["time"], np.degrees(data["alpha"]), label="alpha [deg]")
    ax[1, 1].set(xlabel="t [s]", title="ICR offset and slip angle", ylim=(-20, 20))
    ax[1, 1].legend()
    fig.suptitle("TrackedVehiclePlant, open loop: fixed sprocket speeds")
    fig.tight_layout()
    fig.savefig(out / "plant_open_loop.png", dpi=110)
    plt.close(fig)
    steady = data["time"] > 5.0
    print(f"    steady left turn: v = {data['v'][steady][0]:.3f} m/s, omega = {data['omega'][steady][0]:.4f} rad/s, "
          f"u = {data['u_icr'][steady][0]:.3f} m")


SCENARIOS = {
    "plant_open_loop": plant_open_loop,
}


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--fmus", default="dist", type=pathlib.Path)
    p.add_argument("--out", default="results", type=pathlib.Path)
    p.add_argument("scenarios", nargs="*", default=list(SCENARIOS), help="which scenarios (default: all)")
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.scenarios:
        start = time.perf_counter()
        SCENARIOS[name](args.fmus, args.out)
        print(f"  {name}: {time.perf_counter() - start:.1f} s wall time -> {args.out}/{name}.csv, .png")


if __name__ == "__main__":
    main()
