"""Tramming along waypoints (plant + controller, perfect state feedback):
trajectory = 1, straight edges between the points 'x1,y1; x2,y2; ...' joined
by smooth turns (smallest radius turn_radius), at v_ref with accelerations of
path_accel, ending at rest on the last point. The figures: how far the
vehicle ever is from the moving reference point, and where and how fast it
ends.

    python waypoints.py [--fmus DIR] [--t-end 30]

FMUs: --fmus DIR, else ../dist beside this file's folder, else $TRACKED_FMUS_DIST.
"""

import argparse

import numpy as np

from tracked_fmus import find_fmus
from tracked_fmus.cosim import Fmu, System


p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--fmus", metavar="DIR", help="folder of the FMUs")
p.add_argument("--t-end", default=30.0, type=float, help="simulated time, s (enough to end the path)")
args = p.parse_args()
fmus = find_fmus(args.fmus, near=__file__)

waypoints = [(0.0, 0.0), (10.0, 0.0), (15.0, 5.0), (15.0, 12.0)]
plant = Fmu(fmus / "TrackedVehiclePlant.fmu", "plant")
controller = Fmu(fmus / "TrackedVehicleController.fmu", "controller")
plant.setup(x0=waypoints[0][0], y0=waypoints[0][1])  # on the first waypoint, heading +x, at rest
controller.setup(trajectory="waypoints", waypoints="; ".join(f"{x:g},{y:g}" for x, y in waypoints),
                 v_ref=1.0, path_accel=0.5)
state = ["x", "y", "theta", "v", "v_lat", "omega"]
loop = System({"plant": plant, "controller": controller},
              [("plant", s, "controller", s) for s in state]
              + [("controller", c, "plant", c) for c in ("omega_l_cmd", "omega_r_cmd")])
loop.initialize()
data = loop.run(args.t_end, 1e-3, {"plant": ["x", "y", "v"], "controller": ["x_ref", "y_ref"]})
loop.free()

off = np.hypot(data["plant.x"] - data["controller.x_ref"], data["plant.y"] - data["controller.y_ref"])
x, y, (xn, yn) = data["plant.x"][-1], data["plant.y"][-1], waypoints[-1]
print(f"after {args.t_end:g} s at ({x:.3f}, {y:.3f}) m; the last waypoint ({xn:g}, {yn:g}) m")
print(f"figure: largest distance to the reference point = {100 * off.max():.2f} cm")
print(f"figure: distance to the last waypoint at the end = {1000 * np.hypot(x - xn, y - yn):.3f} mm")
print(f"figure: speed at the end = {abs(data['plant.v'][-1]):.4f} m/s")
