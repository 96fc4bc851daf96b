"""The full loop: plant -> estimator -> controller -> plant, with noisy
sensors. The paper's turn (8 m/s on a 10 m circle, clockwise) from [-1, -2]
at rest: the scenario D_estimated_paper_noisy of tracked_fmus.scenarios.

The estimator cannot learn what the plant was told, so the loop copies it
(the block of `setup` calls below): the start heading and twist, the sensor
noise figures with the GPS period, and the terrain's lateral friction mu_t,
told to all three FMUs. The rest of the estimator's copies of the plant's
parameters (the vehicle r, b, l, g; the sensor mounting acc1_px ... gps_py;
acc_point_sample) are Table 1 in both by default: copy them too when you
change them in the plant. The estimator's health output stays below 1 while
the readings agree with its model.

    python three_unit_loop.py [--fmus DIR]

FMUs: --fmus DIR, else ../dist beside this file's folder, else $TRACKED_FMUS_DIST.
"""

import argparse

import numpy as np

from tracked_fmus import find_fmus
from tracked_fmus.cosim import Fmu, System


p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--fmus", metavar="DIR", help="folder of the three FMUs")
fmus = find_fmus(p.parse_args().fmus, near=__file__)

# --- the loop (the README quotes this block) ---
start = {"theta0": 0.0, "v0": 0.0, "omega0": 0.0}  # heading and twist at t = 0: plant and estimator
sensors = {"acc_noise_std": 0.02, "gps_noise_std": 0.02, "gps_period": 0.1, "enc_noise_std": 0.01}  # both
ground = {"mu_t": 0.8}  # the terrain's lateral friction: all three (the estimator's is its prior of mu_t_est)
plant = Fmu(fmus / "TrackedVehiclePlant.fmu", "plant")
estimator = Fmu(fmus / "TrackedVehicleEstimator.fmu", "estimator")
controller = Fmu(fmus / "TrackedVehicleController.fmu", "controller")
# What the estimator cannot learn is copied (also r, b, l, g, the sensor mounting, acc_point_sample if changed):
plant.setup(x0=-1.0, y0=-2.0, **start, **sensors, **ground, seed=1)  # x0, y0, seed: the plant's only
estimator.setup(**start, **sensors, **ground)  # its x, y start at the plant's first GPS fix
controller.setup(**ground)  # its reference by default: the paper's turn, 8 m/s at -0.8 rad/s from (0, 0)
readings = "acc1_x acc1_y acc2_x acc2_y acc3_x acc3_y gps_x gps_y enc_l enc_r gps_fix_count".split()
estimate = "x y theta v v_lat omega mu_t_est state_age".split()
loop = System({"plant": plant, "estimator": estimator, "controller": controller},
              [("plant", r, "estimator", r) for r in readings] + [("estimator", e, "controller", e) for e in estimate]
              + [("controller", c, "plant", c) for c in ("omega_l_cmd", "omega_r_cmd")])
loop.initialize()  # enter initialization mode, propagate the connections, exit
data = loop.run(10.0, 1e-3, {"plant": ["x", "y"], "estimator": ["x", "y", "health"]})  # 10 s by 1 ms steps
loop.free()
# --- end of the loop ---

t = data["time"]
error = np.hypot(data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"])[t >= 2.0 - 1e-9]
off_circle = np.abs(np.hypot(data["plant.x"], data["plant.y"] + 10.0) - 10.0)[t >= 5.0 - 1e-9]  # centre (0, -10)
print(f"figure: estimated position error RMS after 2 s = {100 * np.sqrt(np.mean(error**2)):.2f} cm")
print(f"figure: estimator health at most = {data['estimator.health'].max():.2f}")
print(f"figure: distance to the path after 5 s = {100 * off_circle.max():.2f} cm")
