"""Plant + controller on a circle of your own.

The reference is eq. (35): it starts at (x_ref0, y_ref0) heading theta_ref0
at t = 0 and moves at v_ref turning at omega_ref (radius v_ref/|omega_ref|;
omega_ref > 0 turns counter-clockwise). Here: 4 m/s on a 10 m circle,
counter-clockwise, starting at the origin heading +y; the vehicle starts 1 m
to the side of it, at rest.

    python examples/own_circle.py [--fmus dist]
"""

import argparse
import math
import pathlib

from _loop import Unit, feedback_loop, run

p = argparse.ArgumentParser()
p.add_argument("--fmus", default="dist", type=pathlib.Path)
p.add_argument("--t-end", default=20.0, type=float)
args = p.parse_args()

v_ref, omega_ref, theta0 = 4.0, 0.4, math.pi / 2
units = {
    "plant": Unit(args.fmus / "TrackedVehiclePlant.fmu", "plant", {"x0": 1.0, "y0": 0.0, "theta0": theta0}),
    "controller": Unit(args.fmus / "TrackedVehicleController.fmu", "controller",
                       {"v_ref": v_ref, "omega_ref": omega_ref, "x_ref0": 0.0, "y_ref0": 0.0, "theta_ref0": theta0}),
}
data = run(units, feedback_loop(estimator=False), args.t_end, 1e-3, {"plant": ["x", "y"]})
for u in units.values():
    u.free()

radius = v_ref / omega_ref
cx, cy = 0.0 - radius * math.sin(theta0), 0.0 + radius * math.cos(theta0)  # centre, left of the start
late = [k for k, t in enumerate(data["time"]) if t >= 10.0]
worst = max(abs(math.hypot(data["plant.x"][k] - cx, data["plant.y"][k] - cy) - radius) for k in late)
print(f"circle of {radius:g} m about ({cx:g}, {cy:g}): distance to it after 10 s at most {100 * worst:.2f} cm")
