"""Ground the loop was not told about: the plant's lateral friction mu_t is
0.70, the estimator and the controller keep their default 0.80 (the prior).
The estimator learns the ground (its output mu_t_est), the controller takes
what it learns (its input mu_t_est, wired from the estimator), and the
paper's turn at 8 m/s from [-1, -2] stays on its circle. Noisy sensors and
the wiring of three_unit_loop.py, which tells all three the same mu_t
instead: the scenario E_unknown_ground_paper of tracked_fmus.scenarios.

    python unknown_ground.py [--fmus DIR] [--mu-t 0.70]

FMUs: --fmus DIR, else ../dist beside this file's folder, else $TRACKED_FMUS_DIST.
"""

import argparse

import numpy as np

from tracked_fmus import find_fmus
from tracked_fmus.cosim import Fmu, System


p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--fmus", metavar="DIR", help="folder of the three FMUs")
p.add_argument("--mu-t", default=0.70, type=float,
               help="the plant's lateral friction (the estimator and the controller keep their default)")
args = p.parse_args()
fmus = find_fmus(args.fmus, near=__file__)

start = {"theta0": 0.0, "v0": 0.0, "omega0": 0.0}  # plant and estimator
sensors = {"acc_noise_std": 0.02, "gps_noise_std": 0.02, "gps_period": 0.1, "enc_noise_std": 0.01}  # both
plant = Fmu(fmus / "TrackedVehiclePlant.fmu", "plant")
estimator = Fmu(fmus / "TrackedVehicleEstimator.fmu", "estimator")
controller = Fmu(fmus / "TrackedVehicleController.fmu", "controller")
plant.setup(x0=-1.0, y0=-2.0, **start, **sensors, mu_t=args.mu_t, seed=1)
estimator.setup(**start, **sensors)  # mu_t not told: its default (Table 1) is the prior of mu_t_est
controller.setup()                   # its mu_t, the same default, gives way to the input mu_t_est
readings = "acc1_x acc1_y acc2_x acc2_y acc3_x acc3_y gps_x gps_y enc_l enc_r gps_fix_count".split()
estimate = "x y theta v v_lat omega mu_t_est state_age".split()
loop = System({"plant": plant, "estimator": estimator, "controller": controller},
              [("plant", r, "estimator", r) for r in readings] + [("estimator", e, "controller", e) for e in estimate]
              + [("controller", c, "plant", c) for c in ("omega_l_cmd", "omega_r_cmd")])
prior = float(estimator.variables["mu_t"].start)
loop.initialize()
data = loop.run(10.0, 1e-3, {"plant": ["x", "y"], "estimator": ["mu_t_est", "mu_t_std"]})
loop.free()

t = data["time"]
at6 = np.searchsorted(t, 6.0 - 1e-9)
learnt, std = data["estimator.mu_t_est"][at6], data["estimator.mu_t_std"][at6]
off_circle = np.abs(np.hypot(data["plant.x"], data["plant.y"] + 10.0) - 10.0)[t >= 8.0 - 1e-9]  # centre (0, -10)
print(f"mu_t_est at 6 s: {learnt:.4f} +- {std:.4f} (the plant's {args.mu_t:g}, the prior {prior:g})")
print(f"figure: mu_t_est error at 6 s = {100 * (learnt / args.mu_t - 1.0):+.2f} %")
print(f"figure: distance to the path after 8 s = {100 * off_circle.max():.2f} cm")
