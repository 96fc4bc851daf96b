"""A plant that differs from the controller's model: 20 % heavier and on
softer ground (cohesion c and friction angle phi lower), set in the plant
only; the controller keeps Table 1. Perfect state feedback, the paper's turn
(8 m/s on a 10 m circle, clockwise) from [-1, -2]. The same loop runs twice,
on the Table 1 plant and on the changed one, and prints both distances to
the circle: what the mismatch costs.

    python heavier_softer.py [--fmus DIR]

FMUs: --fmus DIR, else ../dist beside this file's folder, else $TRACKED_FMUS_DIST.
"""

import argparse

import numpy as np

from tracked_fmus import find_fmus
from tracked_fmus.cosim import Fmu, System


def distance_after_5s(fmus, **plant_parameters):
    """The paper's turn with the controller at Table 1: the largest distance
    of C to the reference circle (centre (0, -10), radius 10 m) for t >= 5 s."""
    plant = Fmu(fmus / "TrackedVehiclePlant.fmu", "plant")
    controller = Fmu(fmus / "TrackedVehicleController.fmu", "controller")
    plant.setup(x0=-1.0, y0=-2.0, **plant_parameters)
    controller.setup()
    state = ["x", "y", "theta", "v", "v_lat", "omega"]
    loop = System({"plant": plant, "controller": controller},
                  [("plant", s, "controller", s) for s in state]
                  + [("controller", c, "plant", c) for c in ("omega_l_cmd", "omega_r_cmd")])
    loop.initialize()
    data = loop.run(10.0, 1e-3, {"plant": ["x", "y"]})
    loop.free()
    late = data["time"] >= 5.0 - 1e-9
    return np.abs(np.hypot(data["plant.x"], data["plant.y"] + 10.0) - 10.0)[late].max()


p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--fmus", metavar="DIR", help="folder of the FMUs")
fmus = find_fmus(p.parse_args().fmus, near=__file__)

# Table 1: m = 3700 kg, c = 70000 Pa, phi = 0.67 rad. The plant's yaw inertia I follows m (its default
# I = 0 takes the uniform box m (l^2 + b^2) / 12): the same shape, heavier.
changed = {"m": 3700.0 * 1.2, "c": 70000.0 * 0.8, "phi": 0.6}  # m +20 %, c -20 %, phi -10 %
table1 = distance_after_5s(fmus)
mismatched = distance_after_5s(fmus, **changed)
print("plant: " + ", ".join(f"{k} = {v:g}" for k, v in changed.items()) + "; the controller at Table 1")
print(f"figure: distance to the path after 5 s, Table 1 plant = {100 * table1:.2f} cm")
print(f"figure: distance to the path after 5 s, heavier softer plant = {100 * mismatched:.2f} cm")
