"""A minimal co-simulation master on fmpy's FMU2Slave, shared by the examples.

The call order per communication step is the whole contract: read every
connected output, set every connected input, then step every unit. None of
the three FMUs has direct feedthrough, so the order in which units are read
and set does not change the result.
"""

from __future__ import annotations

import pathlib
import shutil

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class Unit:
    """One FMU instance: its value references by name and the slave."""

    def __init__(self, path: pathlib.Path, name: str, parameters: dict):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.set(**parameters)

    def set(self, **values):
        for name, value in values.items():
            kind = self.types[name]
            if kind == "Real":
                self.slave.setReal([self.vr[name]], [float(value)])
            elif kind == "Boolean":
                self.slave.setBoolean([self.vr[name]], [bool(value)])
            elif kind == "String":
                self.slave.setString([self.vr[name]], [str(value)])
            else:
                self.slave.setInteger([self.vr[name]], [int(value)])

    def get(self, *names):
        if all(self.types[n] == "Real" for n in names):
            return self.slave.getReal([self.vr[n] for n in names])
        getters = {"Real": self.slave.getReal, "Integer": self.slave.getInteger, "Boolean": self.slave.getBoolean}
        return [getters[self.types[n]]([self.vr[n]])[0] for n in names]

    def free(self):
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run(units: dict, connections, t_end: float, h: float, record: dict):
    """Initialises the units (connections propagated in initialization mode,
    as many times as there are units, so chains settle), then steps them to
    `t_end` at `h`. `connections` are (source, output, target, input);
    `record` maps a unit to the outputs to keep. Returns {name: [values]}."""
    for u in units.values():
        u.slave.enterInitializationMode()
    for _ in units:
        propagate(units, connections)
    for u in units.values():
        u.slave.exitInitializationMode()
    out = {f"{unit}.{name}": [] for unit, names in record.items() for name in names}
    out["time"] = []
    n = int(round(t_end / h))
    for k in range(n + 1):
        t = k * h
        propagate(units, connections)
        out["time"].append(t)
        for unit, names in record.items():
            for name, value in zip(names, units[unit].get(*names)):
                out[f"{unit}.{name}"].append(value)
        if k < n:
            for u in units.values():
                u.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    return out


def propagate(units, connections):
    values = [units[s].get(o)[0] for s, o, _, _ in connections]
    for (_, _, target, name), value in zip(connections, values):
        units[target].set(**{name: value})


STATE = ["x", "y", "theta", "v", "v_lat", "omega"]
SENSORS = ["acc1_x", "acc1_y", "acc2_x", "acc2_y", "acc3_x", "acc3_y", "gps_x", "gps_y", "enc_l", "enc_r"]
#: The plant's count of GPS fixes (an Integer): tells the estimator which GPS
#: readings are new fixes.
GPS_FIXES = ["gps_fix_count"]
#: What the estimator learns of the ground's lateral friction: the controller
#: takes it in place of its own mu_t.
TERRAIN = ["mu_t_est"]
COMMANDS = ["omega_l_cmd", "omega_r_cmd"]


def feedback_loop(estimator: bool):
    """The wiring: plant -> controller -> plant, or plant -> estimator ->
    controller -> plant."""
    if estimator:
        fb = [("plant", s, "estimator", s) for s in SENSORS + GPS_FIXES]
        fb += [("estimator", s, "controller", s) for s in STATE + TERRAIN]
    else:
        fb = [("plant", s, "controller", s) for s in STATE]
    return fb + [("controller", c, "plant", c) for c in COMMANDS]
