"""Ground the loop was not told about: the plant's lateral friction mu_t is
0.70, the estimator and the controller keep their default 0.80. The estimator
learns the ground (mu_t_est), the controller takes what it learns (the input
mu_t_est, wired from the estimator), and the paper's turn at 8 m/s from
[-1, -2] stays on its circle. Noisy sensors, as in three_unit_loop.py.

    python examples/unknown_ground.py [--fmus dist] [--mu-t 0.70]
"""

import argparse
import math
import pathlib

from _loop import STATE, Unit, feedback_loop, run

p = argparse.ArgumentParser()
p.add_argument("--fmus", default="dist", type=pathlib.Path)
p.add_argument("--t-end", default=10.0, type=float)
p.add_argument("--mu-t", default=0.70, type=float, help="the plant's lateral friction")
args = p.parse_args()

noise = {"acc_noise_std": 0.02, "gps_noise_std": 0.02, "gps_period": 0.1, "enc_noise_std": 0.01}
units = {
    "plant": Unit(args.fmus / "TrackedVehiclePlant.fmu", "plant",
                  {"x0": -1.0, "y0": -2.0, "mu_t": args.mu_t, **noise, "seed": 7}),
    "estimator": Unit(args.fmus / "TrackedVehicleEstimator.fmu", "estimator", {"theta0": 0.0, **noise}),
    "controller": Unit(args.fmus / "TrackedVehicleController.fmu", "controller", {}),
}
data = run(units, feedback_loop(estimator=True), args.t_end, 1e-3,
           {"plant": ["x", "y"], "estimator": ["mu_t_est", "mu_t_std"]})
for u in units.values():
    u.free()
at6 = min(range(len(data["time"])), key=lambda k: abs(data["time"][k] - 6.0))
late = [k for k, t in enumerate(data["time"]) if t >= 8.0]
worst = max(abs(math.hypot(data["plant.x"][k], data["plant.y"][k] + 10.0) - 10.0) for k in late)
print(f"mu_t_est at 6 s: {data['estimator.mu_t_est'][at6]:.4f} +- {data['estimator.mu_t_std'][at6]:.4f} "
      f"(plant {args.mu_t:.2f}); distance to the circle after 8 s at most {100 * worst:.2f} cm")
