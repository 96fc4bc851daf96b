"""The plant alone, driven by a time-varying input through fmpy's simulate_fmu.

The sprockets spin up over 2 s to 16 rad/s (8 m/s of track speed with
Table 1's r = 0.5 m), then the left one runs 1 rad/s faster and the right
one 1 rad/s slower from t = 4 s, and the vehicle turns left (theta grows:
the paper's sign convention), a little slower than the tracks' speed
difference alone would turn it (they slip). For a co-simulation FMU,
simulate_fmu's communication step is output_interval (step_size is for
model exchange and ignored here). Pass it: by default fmpy doubles the
experiment's 1 ms step until the run has at most 1000 steps (16 ms over
10 s), and the input is held over each step (a ramp becomes a staircase).

    python plant_alone.py [--fmus DIR] [--t-end 10]

FMUs: --fmus DIR, else ../dist beside this file's folder, else $TRACKED_FMUS_DIST.
"""

import argparse

import numpy as np

from fmpy import read_model_description, simulate_fmu

from tracked_fmus import find_fmus


p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--fmus", metavar="DIR", help="folder of the FMUs")
p.add_argument("--t-end", default=10.0, type=float, help="simulated time, s (more than 4 s: the turn starts then)")
args = p.parse_args()
plant_fmu = find_fmus(args.fmus, near=__file__) / "TrackedVehiclePlant.fmu"

t = np.arange(0.0, args.t_end + 1e-9, 0.01)
spin_up = np.clip(t / 2.0, 0.0, 1.0) * 16.0  # rad/s
turn = np.where(t > 4.0, 1.0, 0.0)  # rad/s more on the left sprocket, less on the right, from t = 4 s
zero = np.zeros_like(t)  # the force commands: unused with the default actuation (sprocket speeds)
signal = np.array(list(zip(t, spin_up + turn, spin_up - turn, zero, zero)),
                  dtype=[("time", float), ("omega_l_cmd", float), ("omega_r_cmd", float),
                         ("F_l_cmd", float), ("F_r_cmd", float)])
result = simulate_fmu(str(plant_fmu), stop_time=args.t_end, output_interval=1e-3, input=signal,
                      output=["x", "y", "theta", "v", "sigma_l", "sigma_r"])
last = result[-1]

# What the tracks' speeds alone would give, without slip: v = r omega, the yaw rate r (omega_l - omega_r) / b.
table1 = {v.name: float(v.start) for v in read_model_description(str(plant_fmu)).modelVariables if v.name in ("r", "b")}
no_slip_heading = table1["r"] * 2.0 * max(args.t_end - 4.0, 0.0) / table1["b"]
print(f"after {args.t_end:g} s: x = {last['x']:.2f} m, y = {last['y']:.2f} m, "
      f"slips {last['sigma_l']:.4f} / {last['sigma_r']:.4f}; without slip: "
      f"{table1['r'] * 16.0:g} m/s, heading {no_slip_heading:.3f} rad")
print(f"figure: forward speed after {args.t_end:g} s = {last['v']:.3f} m/s")
print(f"figure: heading after {args.t_end:g} s = {last['theta']:.3f} rad")
