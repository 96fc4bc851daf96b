"""The full loop: plant -> estimator -> controller -> plant, with noisy
sensors (the plant's noise figures, and the same figures set in the
estimator: it assumes them). The paper's turn at 8 m/s from [-1, -2].
Watch the estimator's health output: below 1 the readings agree with its
model.

    python examples/three_unit_loop.py [--fmus dist]
"""

import argparse
import math
import pathlib

from _loop import STATE, Unit, feedback_loop, run

p = argparse.ArgumentParser()
p.add_argument("--fmus", default="dist", type=pathlib.Path)
p.add_argument("--t-end", default=10.0, type=float)
args = p.parse_args()

noise = {"acc_noise_std": 0.02, "gps_noise_std": 0.02, "gps_period": 0.1, "enc_noise_std": 0.01}
units = {
    "plant": Unit(args.fmus / "TrackedVehiclePlant.fmu", "plant", {"x0": -1.0, "y0": -2.0, **noise, "seed": 7}),
    "estimator": Unit(args.fmus / "TrackedVehicleEstimator.fmu", "estimator", noise),
    "controller": Unit(args.fmus / "TrackedVehicleController.fmu", "controller", {}),
}
data = run(units, feedback_loop(estimator=True), args.t_end, 1e-3,
           {"plant": STATE, "estimator": STATE + ["health"]})
for u in units.values():
    u.free()
late = [k for k, t in enumerate(data["time"]) if t >= 2.0]
pos = math.sqrt(sum((data["estimator.x"][k] - data["plant.x"][k]) ** 2
                    + (data["estimator.y"][k] - data["plant.y"][k]) ** 2 for k in late) / len(late))
print(f"position error RMS after 2 s: {100 * pos:.2f} cm; estimator health at most {max(data['estimator.health']):.2f}")
