"""Reference results in the layout of the FMI cross-check for each FMU and
for each scenario of the SSP archives, so that a user's regression suite can
compare its own runs of the packaged FMUs against them.

    tracked-fmus reference-results [--fmus dist] [--out dist/reference-results]

writes `fmi2/cs/<platform>/TrackedVehicleFMUs/<version>/<Model>/` with

- `<Model>.fmu`, the FMU the results belong to;
- `<Model>_in.csv`, the inputs at every communication point;
- `<Model>_ref.csv`, every output at every communication point;
- `<Model>.opt`, `StartTime`, `StopTime`, `StepSize` (the communication
  step) and `RelTol` (the tolerance of the comparison);
- `ReadMe.txt`, what the run is and how to reproduce it;

and `ssp/<Archive>/<variant>_ref.csv` beside a `ReadMe.txt` for each system
structure of the two SSP archives.

How the FMU references are made: the three units run together with their
default parameters (the paper's circle, exact sensors, the vehicle starting
on the reference at rest) over 10 s at the 1 ms design step, and every input
each unit received is recorded. No unit has direct feedthrough, so each one
replayed alone with those inputs through `fmpy.simulate_fmu` must give what
it gave in the loop; the `_ref.csv` is that replay (the path a user takes),
and the script refuses to write references whose replay leaves the loop's
outputs by more than `LOOP_AGREEMENT`. The SSP references are the project's
driver running each system structure's scenario (OSP libcosim reproduces
them to 1e-11 m, see the tests), sampled every 10 ms.
"""

from __future__ import annotations

import pathlib
import platform
import shutil
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.util import write_csv

from tracked_fmus import scenarios as S
from tracked_fmus.cosim import Fmu, System

MODELS = {"plant": "TrackedVehiclePlant", "estimator": "TrackedVehicleEstimator",
          "controller": "TrackedVehicleController"}

#: The loop whose signals the FMU references replay: defaults everywhere.
T_END, STEP = 10.0, 1e-3

#: Tolerance a run must meet against the references (the `.opt` file's
#: RelTol): each output within RelTol * max(1, its largest magnitude in the
#: reference) at every row. The same binary with the same calls reproduces
#: them to the last bit; a start from another rounding (another libm, another
#: step-size arithmetic in the master) moves them by about 1e-9 (see
#: LOOP_AGREEMENT).
REL_TOL = 1e-6

#: How far the replay of each unit alone may leave its outputs in the loop
#: (measured as REL_TOL), or the references are not written. They are not
#: bit-identical: fmpy steps from n h to (n + 1) h, a step that differs from
#: h in the last bits, where the loop steps exactly h; the stiff slip
#: dynamics carry that rounding to 6e-10 in the plant's accelerometer
#: readings, 5e-11 in the controller's commands (measured).
LOOP_AGREEMENT = 1e-8

#: The SSP references: the driver's scenario of each system structure (the
#: table the tests checks the archives against) and what is recorded.
SSP_EVERY = 10
SSP_RECORD = {"plant": S.STATE + ["F_l", "F_r"], "controller": ["omega_l_cmd", "omega_r_cmd", "e1", "e2", "e3"]}


def platform_folder() -> str:
    bits = "64" if sys.maxsize > 2**32 else "32"
    return {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}[platform.system()] + bits


def variables(fmu: pathlib.Path, causality: str) -> list[str]:
    md = read_model_description(str(fmu))
    return [v.name for v in md.modelVariables if v.causality == causality and v.type in ("Real", "Integer", "Boolean")]


def loop_signals(fmus: pathlib.Path):
    """Runs the default three-unit loop; returns {unit: (inputs, outputs)},
    each a structured array with a `time` column."""
    units = {name: Fmu(fmus / f"{model}.fmu", instance_name=name) for name, model in MODELS.items()}
    try:
        for fmu in units.values():
            fmu.setup()
        system = System(units, S.connections("TrackedVehicleSystem"))
        names = {u: (variables(fmus / f"{m}.fmu", "input"), variables(fmus / f"{m}.fmu", "output"))
                 for u, m in MODELS.items()}
        system.initialize()
        data = system.run(T_END, STEP, {u: ins + outs for u, (ins, outs) in names.items()})
        if system.failure is not None:
            raise RuntimeError(f"the default loop failed: {system.failure}")
    finally:
        for fmu in units.values():
            fmu.free()
    return {u: (structured(data, u, ins), structured(data, u, outs)) for u, (ins, outs) in names.items()}


def structured(data, unit, names):
    columns = [("time", data["time"])] + [(n, data[f"{unit}.{n}"]) for n in names]
    out = np.zeros(len(data["time"]), dtype=[(n, np.float64) for n, _ in columns])
    for n, values in columns:
        out[n] = values
    return out


def replay(fmu: pathlib.Path, inputs):
    """The unit alone through fmpy, as a user's regression test runs it
    (the outputs in the model description's order, Boolean ones as 0 and 1,
    as the cross-check CSV files write them)."""
    names = ["time"] + variables(fmu, "output")
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=T_END, output_interval=STEP, input=inputs,
                          output=names[1:], validate=False)
    # in the model description's order (fmpy groups the outputs by type)
    out = np.zeros(len(result), dtype=[(n, np.float64 if result.dtype[n] == np.bool_ else result.dtype[n])
                                       for n in names])
    for n in names:
        out[n] = result[n]
    return out


def feedthrough(fmu: pathlib.Path) -> list[str]:
    """Outputs the model structure says depend directly on inputs (under Model Exchange the
    plant's outputs also list the continuous states they read: those are no feedthrough)."""
    return [u.variable.name for u in read_model_description(str(fmu)).outputs
            if u.dependencies is None or any(d.causality == "input" for d in u.dependencies)]


def scale(column) -> float:
    """What a difference in a column is relative to: its largest magnitude over the run, at least 1."""
    return max(1.0, float(np.max(np.abs(column))))


def worst_relative(result, reference, skip=()) -> tuple[float, str]:
    worst, where = 0.0, ""
    for name in reference.dtype.names[1:]:
        if name in skip:
            continue
        d = float(np.max(np.abs(result[name] - reference[name]))) / scale(reference[name])
        if d > worst:
            worst, where = d, name
    return worst, where


def write_fmu_references(fmus: pathlib.Path, out: pathlib.Path, version: str) -> dict:
    signals = loop_signals(fmus)
    root = out / "fmi2" / "cs" / platform_folder() / "TrackedVehicleFMUs" / version
    agreement = {}
    for unit, model in MODELS.items():
        fmu = fmus / f"{model}.fmu"
        inputs, loop_outputs = signals[unit]
        result = replay(fmu, inputs)
        if len(result) != len(loop_outputs) or np.max(np.abs(result["time"] - loop_outputs["time"])) > 1e-9:
            raise RuntimeError(f"{model}: the replay's communication points are not the loop's")
        # An output with direct feedthrough reacts to the inputs of t at once: the loop samples
        # it after they are set, fmpy before (its recorder runs right after each step).
        direct = feedthrough(fmu)
        worst, where = worst_relative(result, loop_outputs, skip=direct)
        if worst > LOOP_AGREEMENT:
            raise RuntimeError(f"{model} alone leaves its outputs in the loop by {worst:.3g} ({where})")
        agreement[model] = worst
        folder = root / model
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy(fmu, folder / fmu.name)
        write_csv(folder / f"{model}_in.csv", inputs)
        write_csv(folder / f"{model}_ref.csv", result)
        (folder / f"{model}.opt").write_text(
            f"StartTime, 0.0\nStopTime, {T_END}\nStepSize, {STEP}\nRelTol, {REL_TOL}\n")
        (folder / "ReadMe.txt").write_text(fmu_readme(model, worst, direct))
    return agreement


def fmu_readme(model: str, worst: float, direct: list[str]) -> str:
    if direct:
        sampled = (f"{', '.join(direct)} depend directly on the inputs (the model structure says\n"
                   "so); they are sampled as fmpy samples them, after fmi2DoStep(t - h, h) and\n"
                   "before the inputs of t are set. Every other output depends only on inputs\n"
                   "set before t. ")
    else:
        sampled = "No output depends directly on an input: the outputs at t depend only on\ninputs set before t. "
    return f"""{model} reference results (FMI 2.0 Co-Simulation)

What: {model}.fmu with its default parameters, driven by {model}_in.csv (the
inputs it received at every 1 ms communication point of the three-unit loop
TrackedVehiclePlant -> TrackedVehicleEstimator -> TrackedVehicleController ->
TrackedVehiclePlant, all with default parameters: the paper's 8 m/s circle
turning at -0.8 rad/s, exact sensors, the vehicle starting at rest on the
reference). {model}_ref.csv holds every output at every communication point.

Reproduce with fmpy:

    from fmpy import simulate_fmu
    from fmpy.util import read_csv
    result = simulate_fmu("{model}.fmu", stop_time={T_END}, output_interval={STEP},
                          input=read_csv("{model}_in.csv"))

Inputs are set at each communication point t before fmi2DoStep(t, {STEP}).
{sampled}

Compare: every output within RelTol * max(1, its largest magnitude in
{model}_ref.csv) of the reference at every row (RelTol in {model}.opt).
Alone, this FMU reproduced its outputs in the loop to {worst:.1e} of that
scale (outputs with direct feedthrough aside).
"""


def write_ssp_references(fmus: pathlib.Path, out: pathlib.Path) -> None:
    for (archive, ssd), scenario in S.SSP_VARIANTS.items():
        record = {k: v for k, v in SSP_RECORD.items()}
        if scenario.estimator is not None:
            record["estimator"] = S.STATE
        system, _ = S.build(fmus, scenario)
        try:
            system.initialize()
            data = system.run(scenario.t_end, scenario.h, record, record_every=SSP_EVERY)
        finally:
            system.free()
        names = [c for c in data if c != "time"]
        table = np.zeros(len(data["time"]), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
        table["time"] = data["time"]
        for n in names:
            table[n] = data[n]
        folder = out / "ssp" / archive
        folder.mkdir(parents=True, exist_ok=True)
        write_csv(folder / f"{ssd.removesuffix('.ssd')}_ref.csv", table)
    for archive in {a for a, _ in S.SSP_VARIANTS}:
        (out / "ssp" / archive / "ReadMe.txt").write_text(f"""{archive}.ssp reference results

One <structure>_ref.csv per system structure of the archive
(SystemStructure.ssd is the default), columns <instance>.<variable>, every
{SSP_EVERY * STEP * 1000:.0f} ms of a run at the 1 ms communication step with the structure's
parameter set. Every unit of the system is free of direct feedthrough, so any
master algorithm (Jacobi or ordered) gives the same run; a run in another
importer should match the positions to 1e-6 m (OSP libcosim agrees to 1e-11 m).
""")


def write_all(fmus: pathlib.Path, out: pathlib.Path) -> None:
    """The FMU and the SSP references of the FMUs in `fmus` into `out`."""
    version = read_model_description(str(fmus / "TrackedVehiclePlant.fmu")).version or "unversioned"
    agreement = write_fmu_references(fmus, out, version)
    write_ssp_references(fmus, out)
    for model, worst in agreement.items():
        print(f"{model}: alone reproduces the loop to {worst:.1e}")
    print(f"wrote {out}")


def add_arguments(p):
    p.add_argument("--out", type=pathlib.Path,
                   help="output folder (default: reference-results/ in the FMUs' folder)")


def run(args) -> int:
    write_all(args.fmus, args.out or args.fmus / "reference-results")
    return 0
