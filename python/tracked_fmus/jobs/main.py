"""The main job: runs every scenario through fmpy and writes one CSV per
scenario, its plots and a summary of the metrics (metrics.json) into the
output folder, plus a small Monte Carlo campaign on a local dask cluster
(campaign.md, campaign/), then the reference results of the FMUs and the
SSP archives (the FMI cross-check layout). The many-seed studies are
`tracked-fmus study`.

    tracked-fmus main [--fmus dist] [--out results] [JOB ...]
"""

from __future__ import annotations

import csv
import json
import math
import os
import pathlib
import time

import numpy as np

from tracked_fmus import campaign_spec
from tracked_fmus import scenarios as S
from tracked_fmus import cosim
from tracked_fmus.cosim import Fmu
from tracked_fmus.jobs import one_of


def _pyplot():
    """matplotlib's pyplot on the file backend, imported when a plot is drawn
    (not when the command line is built: `tracked-fmus --help` stays fast)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

PLANT_OUTPUTS = ["x", "y", "theta", "v", "v_lat", "omega", "alpha", "u_icr",
                 "sigma_l", "sigma_r", "F_l", "F_r"]


def write_csv(path: pathlib.Path, data: dict):
    names = [n for n, v in data.items() if isinstance(v, np.ndarray)]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*(data[n] for n in names)):
            w.writerow([f"{x:.10g}" for x in row])


class Progress:
    def __init__(self, label):
        self.label, self.last = label, 0.0

    def __call__(self, t, t_end):
        now = time.perf_counter()
        if now - self.last > 0.5 or t >= t_end:
            self.last = now
            print(f"\r  {self.label}: t = {t:6.2f} / {t_end:.2f} s", end="", flush=True)


def plant_open_loop(fmus: pathlib.Path, out: pathlib.Path):
    """The paper's vehicle driven by fixed sprocket speeds: 8 m/s straight for
    2 s, then left faster (counter-clockwise, about 10 m radius), then right
    faster. Shows the sliding turn the controller has to live with."""
    fmu = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
    fmu.initialize(x0=-1.0, y0=-2.0)

    def commands(t):
        if t < 2.0:
            return {"omega_l_cmd": 16.0, "omega_r_cmd": 16.0}
        if t < 6.0:
            return {"omega_l_cmd": 16.88, "omega_r_cmd": 15.12}
        return {"omega_l_cmd": 15.12, "omega_r_cmd": 16.88}

    data = cosim.run(fmu, 10.0, 1e-3, PLANT_OUTPUTS, inputs=commands, record_every=10)
    fmu.free()
    write_csv(out / "plant_open_loop.csv", data)
    plt = _pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    ax[0, 0].plot(data["x"], data["y"])
    ax[0, 0].plot(data["x"][0], data["y"][0], "o", label="start")
    ax[0, 0].set(xlabel="x [m]", ylabel="y [m]", title="Path of C", aspect="equal")
    ax[0, 0].legend()
    for name in ["v", "v_lat", "omega"]:
        ax[0, 1].plot(data["time"], data[name], label=name)
    ax[0, 1].set(xlabel="t [s]", title="Twist [m/s, rad/s]")
    ax[0, 1].legend()
    for name in ["sigma_l", "sigma_r"]:
        ax[1, 0].plot(data["time"], data[name], label=name)
    ax[1, 0].set(xlabel="t [s]", title="Track slips")
    ax[1, 0].set_yscale("symlog", linthresh=1e-3)
    ax[1, 0].legend()
    ax[1, 1].plot(data["time"], data["u_icr"], label="u_icr [m]")
    ax[1, 1].plot(data["time"], np.degrees(data["alpha"]), label="alpha [deg]")
    ax[1, 1].set(xlabel="t [s]", title="ICR offset and slip angle", ylim=(-20, 20))
    ax[1, 1].legend()
    fig.suptitle("TrackedVehiclePlant, open loop: fixed sprocket speeds")
    fig.tight_layout()
    fig.savefig(out / "plant_open_loop.png", dpi=110)
    plt.close(fig)
    steady = data["time"] > 5.0
    return {"steady_left_turn": {"v": float(data["v"][steady][0]), "omega": float(data["omega"][steady][0]),
                                 "u_icr": float(data["u_icr"][steady][0])}}


def plot_scenario(scenario: S.Scenario, data, m, path: pathlib.Path):
    """The analogues of the paper's Figs. 5-10 plus the tracking errors."""
    t = data["time"]
    g = lambda name: data[name]  # noqa: E731
    plt = _pyplot()
    fig, ax = plt.subplots(3, 3, figsize=(15, 12))
    speed = np.hypot(g("plant.v"), g("plant.v_lat"))
    ax[0, 0].plot(t, speed, label="|c'| (speed of C)")
    ax[0, 0].plot(t, g("plant.v"), label="v (body forward)", lw=0.8)
    ax[0, 0].plot(t, g("controller.v_c"), "--", label="v_c (eq. 38)", lw=0.8)
    ax[0, 0].plot(t, g("controller.v_ref_t") if "controller.v_ref_t" in data else 0 * t, ":", label="v_ref")
    ax[0, 0].set(xlabel="t [s]", ylabel="m/s", title="Velocity (cf. Fig. 5)", ylim=(-2, 14))
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].plot(t, g("plant.omega"), label="omega")
    ax[0, 1].plot(t, g("controller.omega_c"), "--", label="omega_c (eq. 38)", lw=0.8)
    ax[0, 1].set(xlabel="t [s]", ylabel="rad/s", title="Yaw rate (cf. Fig. 6)", ylim=(-3, 3))
    ax[0, 1].legend(fontsize=8)
    for name, ref, label in [("x", "x_ref", "x [m]"), ("y", "y_ref", "y [m]"), ("theta", "theta_ref", "theta [rad]")]:
        line, = ax[0, 2].plot(t, g(f"plant.{name}"), label=label)
        ax[0, 2].plot(t, g(f"controller.{ref}"), "--", color=line.get_color(), lw=0.8)
    ax[0, 2].set(xlabel="t [s]", title="Pose (cf. Fig. 7), dashed: reference")
    ax[0, 2].legend(fontsize=8)
    ax[1, 0].plot(g("controller.x_ref"), g("controller.y_ref"), "--", color="gray", label="reference")
    ax[1, 0].plot(g("plant.x"), g("plant.y"), label="vehicle (C)")
    ax[1, 0].plot(g("plant.x")[0], g("plant.y")[0], "o", label="start")
    ax[1, 0].set(xlabel="x [m]", ylabel="y [m]", title="Path (cf. Fig. 8)", aspect="equal")
    ax[1, 0].legend(fontsize=8)
    ax[1, 1].plot(t, g("controller.omega_l_cmd"), label="omega_l_cmd")
    ax[1, 1].plot(t, g("controller.omega_r_cmd"), label="omega_r_cmd")
    ax[1, 1].set(xlabel="t [s]", ylabel="rad/s", title="Sprocket speeds (cf. Fig. 9)", ylim=(-45, 45))
    ax[1, 1].legend(fontsize=8)
    ax[1, 2].plot(t, g("plant.sigma_l"), label="sigma_l")
    ax[1, 2].plot(t, g("plant.sigma_r"), label="sigma_r")
    ax[1, 2].set(xlabel="t [s]", title="Track slips (cf. Fig. 10)")
    ax[1, 2].set_yscale("symlog", linthresh=1e-3)
    ax[1, 2].legend(fontsize=8)
    idx = S.path_points(scenario, t)
    distance, course = S.path_errors(scenario, data, idx)
    ts = t[idx]
    ax[2, 0].semilogy(ts, np.maximum(distance, 1e-6))
    ax[2, 0].axvline(scenario.t_metrics, color="gray", ls=":")
    ax[2, 0].set(xlabel="t [s]", ylabel="m", title="Distance of C to the reference path")
    ax[2, 1].plot(ts, np.degrees(course), label="course error (beta vs path tangent)")
    ax[2, 1].plot(t, np.degrees(g("controller.e3")), lw=0.8, label="e3 (theta_ref - beta)")
    ax[2, 1].set(xlabel="t [s]", ylabel="deg", title="Heading errors", ylim=(-30, 30))
    ax[2, 1].legend(fontsize=8)
    ax[2, 2].plot(t, g("controller.e1"), label="e1 (along)")
    ax[2, 2].plot(t, g("controller.e2"), label="e2 (lateral)")
    ax[2, 2].set(xlabel="t [s]", ylabel="m", title="Pose error in the body frame (eq. 36)", ylim=(-3, 3))
    ax[2, 2].legend(fontsize=8)
    summary = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in m.items()
                        if k in ("distance_max_m", "course_error_max_deg", "speed_within_1pct_from_s", "failed_at_s"))
    fig.suptitle(f"{scenario.title}\n{summary}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_estimation(scenario: S.Scenario, data, path: pathlib.Path):
    """Estimated against true pose and twist, and the estimation errors."""
    t = data["time"]
    plt = _pyplot()
    fig, ax = plt.subplots(2, 3, figsize=(15, 8))
    for k, (name, unit) in enumerate([("x", "m"), ("y", "m"), ("theta", "rad"), ("v", "m/s"), ("v_lat", "m/s"), ("omega", "rad/s")]):
        a = ax[k // 3, k % 3]
        a.plot(t, data[f"plant.{name}"], label=f"true {name}")
        a.plot(t, data[f"estimator.{name}"], "--", label=f"estimated {name}")
        err = data[f"estimator.{name}"] - data[f"plant.{name}"]
        b = a.twinx()
        b.plot(t, err, color="red", lw=0.6, label="error")
        b.set_ylabel(f"error [{unit}]", color="red")
        a.set(xlabel="t [s]", ylabel=unit, title=name)
        a.legend(fontsize=8, loc="upper left")
    fig.suptitle(f"{scenario.title}: estimate against truth")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def closed_loop(name: str):
    def job(fmus: pathlib.Path, out: pathlib.Path, master: str = "ordered", progress: bool = True):
        scenario = S.SCENARIOS[name]
        data = S.simulate(fmus, scenario, progress=Progress(name) if progress else None, master=master)
        if progress:
            print()
        m = S.metrics(scenario, data)
        write_csv(out / f"{name}.csv", data)
        plot_scenario(scenario, data, m, out / f"{name}.png")
        if scenario.estimator is not None:
            plot_estimation(scenario, data, out / f"{name}_estimation.png")
        return m
    job.__doc__ = S.SCENARIOS[name].title
    return job


def campaign_job(fmus: pathlib.Path, out: pathlib.Path):
    """A small Monte Carlo campaign on a local dask cluster
    (campaigns/main_job.toml: 40 runs of the tramming loop with the
    estimator, plant friction and mass drawn): runs, plots and summary in
    campaign/, the summary also as campaign.md."""
    from tracked_fmus.campaign.runner import run_campaign

    spec = campaign_spec("main_job")
    result = run_campaign(spec, out / "campaign", fmus, start_over=True, dashboard=None)
    text = (out / "campaign" / "summary.md").read_text()
    (out / "campaign.md").write_text(text.replace("](plots/", "](campaign/plots/"))
    frame = result.frame
    return {"runs": len(frame), "passed": int(frame["passed"].sum()), "failed": int((frame["failure"] != "").sum()),
            "path_max_m_median": float(frame["path_max_m"].median()),
            "path_max_m_worst": float(frame["path_max_m"].max()),
            "runs_per_s": result.execution["executed"] / result.execution["wall_s"],
            "summary": str(out / "campaign.md")}


JOBS = {
    "plant_open_loop": plant_open_loop,
    **{name: closed_loop(name) for name in S.SCENARIOS},
    "campaign": campaign_job,
}


def add_arguments(p):
    p.add_argument("--out", default="results", type=pathlib.Path, help="output folder (default results)")
    p.add_argument("--reference-out", type=pathlib.Path,
                   help="folder of the reference results (default: reference-results/ in the FMUs' folder)")
    p.add_argument("--no-reference-results", action="store_true", help="skip the reference results")
    p.add_argument("--workers", type=int, help="processes running the scenarios side by side (default: one per "
                                               "core; 1: one after the other, with progress)")
    p.add_argument("jobs", nargs="*", type=one_of(list(JOBS), "job"), metavar="JOB",
                   help=f"which (default: all): {', '.join(JOBS)}")


def _timed(name: str, fmus: pathlib.Path, out: pathlib.Path, progress: bool):
    """(metrics, wall time) of one job."""
    start = time.perf_counter()
    job = JOBS[name]
    metrics = job(fmus, out, progress=progress) if name in S.SCENARIOS else job(fmus, out)
    return metrics, time.perf_counter() - start


def run(args) -> int:
    args.jobs = args.jobs or list(JOBS)
    args.out.mkdir(parents=True, exist_ok=True)
    workers = args.workers or os.cpu_count() or 1
    # The scenarios are independent runs: side by side in worker processes
    # (each run is deterministic, so the files are the same either way); the
    # campaign has a cluster of its own and runs after them.
    alone = [name for name in args.jobs if name == "campaign"]
    side_by_side = [name for name in args.jobs if name not in alone]
    results = {}
    if workers > 1 and len(side_by_side) > 1:
        from concurrent.futures import ProcessPoolExecutor

        print(f"  {len(side_by_side)} jobs on {workers} processes ...", flush=True)
        with ProcessPoolExecutor(workers) as pool:
            longest_first = sorted(side_by_side, key=lambda n: -S.SCENARIOS[n].t_end if n in S.SCENARIOS else 0.0)
            futures = {name: pool.submit(_timed, name, args.fmus, args.out, False) for name in longest_first}
            results = {name: f.result() for name, f in futures.items()}
    summary = {}
    for name in args.jobs:
        summary[name], wall = results[name] if name in results else _timed(name, args.fmus, args.out, True)
        print(f"  {name}: {wall:.1f} s wall time -> {args.out}/{name}.csv, {name}.png")
        for k, v in summary[name].items():
            print(f"      {k}: {v:.4g}" if isinstance(v, float) and math.isfinite(v) else f"      {k}: {v}")
    (args.out / "metrics.json").write_text(json.dumps(summary, indent=2, default=str))
    print(f"metrics of every job: {args.out}/metrics.json")
    if not args.no_reference_results:
        from tracked_fmus.jobs import reference_results

        reference_results.write_all(args.fmus, args.reference_out or args.fmus / "reference-results")
    return 0
