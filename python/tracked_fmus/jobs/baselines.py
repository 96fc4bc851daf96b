"""Stored regression baselines: per scenario, its metrics and its recorded
trajectory sampled every `EVERY_S`, as the FMUs of a known version computed
them, so that a later build is compared against numbers, not against
itself.

The runs are deterministic (fixed noise seeds, fixed steps, both masters
give the same loop), so a build that computes what the baseline's build
computed matches it exactly, and any difference is a change of behaviour:
`compare` reports it. Writing the baselines again is deliberate
(`tracked-fmus baselines --write`), and the CHANGELOG says why.

Each baseline is one JSON file, `<scenario>.json`: the FMUs' version, the
scenario's simulated time, the metrics, and the trajectory (every recorded
variable at `t = 0, EVERY_S, 2 EVERY_S, ...`), numbers written as the
shortest decimal that reads back to the same double.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np
from fmpy import read_model_description

from tracked_fmus import scenarios as S
from tracked_fmus.jobs import one_of

#: Sampling of the stored trajectory, s.
EVERY_S = 0.25
#: The variables stored, of the instances the scenario has: the loop's state, commands and
#: errors, and what the estimator makes of it.
STORED = {"plant": ["x", "y", "theta", "v", "v_lat", "omega", "F_l", "F_r"],
          "controller": ["omega_l_cmd", "omega_r_cmd", "e1", "e2", "e3"],
          "estimator": ["x", "y", "theta", "v", "v_lat", "omega", "mu_t_est", "health"]}
#: The longest simulated time a baseline covers, s (the waypoint paths run 90 s: their first
#: 30 s hold the start, a straight edge and a turn).
LONGEST_S = 30.0


def scenario_for(name: str) -> S.Scenario:
    """The scenario `name` as its baseline runs it (at most LONGEST_S)."""
    scenario = S.SCENARIOS[name]
    if scenario.t_end > LONGEST_S:
        scenario = dataclasses.replace(scenario, t_end=LONGEST_S)
    return scenario


def _number(x):
    """A JSON-safe number: floats as such, non-finite ones as strings."""
    x = float(x)
    return x if math.isfinite(x) else repr(x)


def record(fmus: pathlib.Path, name: str, plant_overrides=None, controller_overrides=None,
           estimator_overrides=None, master: str = "ordered") -> dict:
    """The baseline of scenario `name` as the FMUs in `fmus` compute it
    (with the given overrides: how a test changes a parameter)."""
    scenario = scenario_for(name)
    data = S.simulate(fmus, scenario, plant_overrides=plant_overrides, controller_overrides=controller_overrides,
                      estimator_overrides=estimator_overrides, master=master)
    metrics = S.metrics(scenario, data)
    stride = int(round(EVERY_S / scenario.h))
    keys = ["time"] + [f"{unit}.{v}" for unit, names in STORED.items() for v in names if f"{unit}.{v}" in data]
    trajectory = {key: [_number(x) for x in np.asarray(data[key])[::stride]] for key in keys}
    version = read_model_description(str(fmus / "TrackedVehiclePlant.fmu")).version
    return {
        "scenario": name,
        "fmu_version": version,
        "t_end_s": scenario.t_end,
        "every_s": EVERY_S,
        # (as JSON keeps it: a list, or null)
        "failure": None if data.get("failure") is None else list(data["failure"]),
        "metrics": {k: (_number(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
                    for k, v in metrics.items()},
        "trajectory": trajectory,
    }


def compare(expected: dict, got: dict) -> list[str]:
    """What differs between two baselines of one scenario, one line per
    metric or variable (empty: the same numbers)."""
    lines = []
    if expected.get("failure") != got.get("failure"):
        lines.append(f"failure: {expected.get('failure')!r} -> {got.get('failure')!r}")
    for key in sorted(set(expected["metrics"]) | set(got["metrics"])):
        a, b = expected["metrics"].get(key), got["metrics"].get(key)
        if a != b:
            lines.append(f"metric {key}: {a!r} -> {b!r}")
    for key in sorted(set(expected["trajectory"]) | set(got["trajectory"])):
        a, b = expected["trajectory"].get(key), got["trajectory"].get(key)
        if a == b:
            continue
        if a is None or b is None or len(a) != len(b):
            lines.append(f"{key}: recorded in one run only, or over another time")
            continue
        x, y = np.array(a, dtype=float), np.array(b, dtype=float)
        k = int(np.argmax((x != y) & ~(np.isnan(x) & np.isnan(y))))
        worst = float(np.nanmax(np.abs(x - y)))
        lines.append(f"{key}: first differs at t = {k * expected['every_s']:g} s ({x[k]!r} -> {y[k]!r}), "
                     f"largest difference {worst:.3g}")
    return lines


def path(folder: pathlib.Path, name: str) -> pathlib.Path:
    return pathlib.Path(folder) / f"{name}.json"


def write(fmus: pathlib.Path, folder: pathlib.Path, names=None) -> None:
    """Records and writes the baselines of `names` (default: every scenario)."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name in names or list(S.SCENARIOS):
        path(folder, name).write_text(dumps(record(fmus, name)))
        print(f"wrote {path(folder, name)}")


def dumps(baseline: dict) -> str:
    """The baseline as JSON text, one line per metric and per stored variable."""
    head = {k: v for k, v in baseline.items() if k not in ("metrics", "trajectory")}
    lines = ["{"] + [f" {json.dumps(k)}: {json.dumps(v)}," for k, v in head.items()]
    for section in ("metrics", "trajectory"):
        items = [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in baseline[section].items()]
        lines += [f" {json.dumps(section)}: {{", ",\n".join(items), " }" + ("," if section == "metrics" else "")]
    return "\n".join(lines + ["}"]) + "\n"


def load(folder: pathlib.Path, name: str) -> dict:
    return json.loads(path(folder, name).read_text())


def add_arguments(p):
    p.add_argument("--baselines", type=pathlib.Path, default=pathlib.Path("tests/baselines"),
                   help="folder of the baselines (default tests/baselines)")
    p.add_argument("--write", action="store_true",
                   help="record the baselines anew from these FMUs (deliberate: say why in the CHANGELOG)")
    p.add_argument("scenarios", nargs="*", type=one_of(list(S.SCENARIOS), "scenario"), metavar="SCENARIO",
                   help="which (default: every scenario)")


def run(args) -> int:
    names = args.scenarios or list(S.SCENARIOS)
    if args.write:
        write(args.fmus, args.baselines, names)
        return 0
    changed = 0
    for name in names:
        differences = compare(load(args.baselines, name), record(args.fmus, name))
        changed += bool(differences)
        print(f"{name}: {'the same numbers' if not differences else f'{len(differences)} differences'}")
        for line in differences[:10]:
            print(f"    {line}")
    print(f"{len(names) - changed} of {len(names)} scenarios compute what their baselines hold")
    return 1 if changed else 0
