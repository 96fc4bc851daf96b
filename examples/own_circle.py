"""Plant + controller (perfect state feedback) on a circle of your own.

The reference is eq. (35): it starts at (x_ref0, y_ref0) heading theta_ref0
at t = 0 and moves at v_ref turning at omega_ref (radius v_ref/|omega_ref|;
omega_ref > 0 turns counter-clockwise). Here: 4 m/s on a 10 m circle,
counter-clockwise, starting at the origin heading +y; the vehicle starts 1 m
to the side of it, at rest. The figure: how far the vehicle is from that
circle (its centre and radius computed from the reference) once it has
caught up.

    python own_circle.py [--fmus DIR] [--t-end 20]

FMUs: --fmus DIR, else ../dist beside this file's folder, else $TRACKED_FMUS_DIST.
"""

import argparse
import math

import numpy as np

from tracked_fmus import find_fmus
from tracked_fmus.cosim import Fmu, System


p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--fmus", metavar="DIR", help="folder of the FMUs")
p.add_argument("--t-end", default=20.0, type=float, help="simulated time, s (the figure is taken from 10 s)")
args = p.parse_args()
if args.t_end <= 10.0:
    p.error("--t-end: the figure is taken from 10 s on")
fmus = find_fmus(args.fmus, near=__file__)

v_ref, omega_ref, x_ref0, y_ref0, theta_ref0 = 4.0, 0.4, 0.0, 0.0, math.pi / 2
plant = Fmu(fmus / "TrackedVehiclePlant.fmu", "plant")
controller = Fmu(fmus / "TrackedVehicleController.fmu", "controller")
plant.setup(x0=x_ref0 + 1.0, y0=y_ref0, theta0=theta_ref0)  # 1 m to the right of the reference's start
controller.setup(v_ref=v_ref, omega_ref=omega_ref, x_ref0=x_ref0, y_ref0=y_ref0, theta_ref0=theta_ref0)
state = ["x", "y", "theta", "v", "v_lat", "omega"]
loop = System({"plant": plant, "controller": controller},
              [("plant", s, "controller", s) for s in state]
              + [("controller", c, "plant", c) for c in ("omega_l_cmd", "omega_r_cmd")])
loop.initialize()
data = loop.run(args.t_end, 1e-3, {"plant": ["x", "y"]})
loop.free()

radius = v_ref / abs(omega_ref)
turn = math.copysign(1.0, omega_ref)  # the centre lies to the left of the start for a counter-clockwise turn
cx, cy = x_ref0 - turn * radius * math.sin(theta_ref0), y_ref0 + turn * radius * math.cos(theta_ref0)
late = data["time"] >= 10.0 - 1e-9
off = np.abs(np.hypot(data["plant.x"] - cx, data["plant.y"] - cy) - radius)[late]
print(f"the reference: a circle of {radius:g} m about ({cx:.2f}, {cy:.2f}) m, "
      f"{'counter-clockwise' if omega_ref > 0 else 'clockwise'}")
print(f"figure: distance to the circle after 10 s = {100 * off.max():.2f} cm")
