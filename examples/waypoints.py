"""Tramming along waypoints: trajectory = 1, straight edges between the
points 'x1,y1; x2,y2; ...' joined by smooth turns (smallest radius
turn_radius), at v_ref with accelerations of path_accel, ending at rest on the
last point.

    python examples/waypoints.py [--fmus dist]
"""

import argparse
import math
import pathlib

from _loop import Unit, feedback_loop, run

p = argparse.ArgumentParser()
p.add_argument("--fmus", default="dist", type=pathlib.Path)
p.add_argument("--t-end", default=40.0, type=float)
args = p.parse_args()

waypoints = "0,0; 10,0; 15,5; 15,12"
units = {
    "plant": Unit(args.fmus / "TrackedVehiclePlant.fmu", "plant", {}),
    "controller": Unit(args.fmus / "TrackedVehicleController.fmu", "controller",
                       {"trajectory": 1, "waypoints": waypoints, "v_ref": 1.0, "path_accel": 0.5}),
}
data = run(units, feedback_loop(estimator=False), args.t_end, 1e-3, {"plant": ["x", "y", "v"],
                                                                    "controller": ["x_ref", "y_ref"]})
for u in units.values():
    u.free()
off = max(math.hypot(x - xr, y - yr) for x, y, xr, yr in
          zip(data["plant.x"], data["plant.y"], data["controller.x_ref"], data["controller.y_ref"]))
print(f"after {args.t_end:g} s at ({data['plant.x'][-1]:.2f}, {data['plant.y'][-1]:.2f}) m, "
      f"speed {data['plant.v'][-1]:.3f} m/s; largest distance to the reference point {100 * off:.1f} cm")
