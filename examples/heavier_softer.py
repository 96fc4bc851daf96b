"""A plant that differs from the controller's model: 20 % heavier and on
softer ground (cohesion and friction angle lower), set in the plant only;
the controller keeps Table 1. The paper's turn from [-1, -2].

    python examples/heavier_softer.py [--fmus dist]
"""

import argparse
import math
import pathlib

from _loop import Unit, feedback_loop, run

p = argparse.ArgumentParser()
p.add_argument("--fmus", default="dist", type=pathlib.Path)
p.add_argument("--t-end", default=10.0, type=float)
args = p.parse_args()

m = 3700.0 * 1.2
inertia = m * (5.0**2 + 1.1**2) / 12.0  # the same box shape: a heavier vehicle turns harder
plant = {"x0": -1.0, "y0": -2.0, "m": m, "I": inertia, "c": 56000.0, "phi": 0.6}
units = {
    "plant": Unit(args.fmus / "TrackedVehiclePlant.fmu", "plant", plant),
    "controller": Unit(args.fmus / "TrackedVehicleController.fmu", "controller", {}),
}
data = run(units, feedback_loop(estimator=False), args.t_end, 1e-3, {"plant": ["x", "y"]})
for u in units.values():
    u.free()
late = [k for k, t in enumerate(data["time"]) if t >= 5.0]
worst = max(abs(math.hypot(data["plant.x"][k], data["plant.y"][k] + 10.0) - 10.0) for k in late) if late else math.nan
print(f"distance to the paper's circle after 5 s at most {100 * worst:.2f} cm (Table 1 plant: 2.1 cm)")
