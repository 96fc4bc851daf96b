"""The plant alone, driven by a time-varying input through fmpy's simulate_fmu.

The sprockets spin up over 2 s to 16 rad/s (8 m/s of track speed), then the
left one runs faster and the vehicle turns left (theta grows: the paper's
sign convention). For a co-simulation FMU, simulate_fmu's communication step
is output_interval (step_size is for model exchange and ignored here). Pass
it: by default fmpy doubles the experiment's 1 ms step until the run has at
most 1000 steps (16 ms over 10 s), and the input is held over each step (a
ramp becomes a staircase).

    python examples/plant_alone.py [--fmus dist]
"""

import argparse
import pathlib

import numpy as np
from fmpy import simulate_fmu

p = argparse.ArgumentParser()
p.add_argument("--fmus", default="dist", type=pathlib.Path)
p.add_argument("--t-end", default=10.0, type=float)
args = p.parse_args()

t = np.arange(0.0, args.t_end + 1e-9, 0.01)
spin_up = np.clip(t / 2.0, 0.0, 1.0) * 16.0
turn = np.where(t > 4.0, 1.0, 0.0)  # rad/s more on the left sprocket from t = 4 s
signal = np.array(list(zip(t, spin_up + turn, spin_up - turn)),
                  dtype=[("time", float), ("omega_l_cmd", float), ("omega_r_cmd", float)])
result = simulate_fmu(str(args.fmus / "TrackedVehiclePlant.fmu"), stop_time=args.t_end,
                      output_interval=1e-3, input=signal, output=["x", "y", "theta", "v", "sigma_l", "sigma_r"])
last = result[-1]
print(f"after {args.t_end:g} s: x = {last['x']:.2f} m, y = {last['y']:.2f} m, theta = {last['theta']:.3f} rad, "
      f"v = {last['v']:.3f} m/s, slips {last['sigma_l']:.4f} / {last['sigma_r']:.4f}")
