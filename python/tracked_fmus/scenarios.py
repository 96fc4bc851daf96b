"""The closed-loop scenarios of the paper and of a drill rig, shared by the
main job (which writes CSV files and plots) and the regression tests (which
assert their metrics).

Each scenario connects plant -> controller -> plant (perfect state feedback)
or plant -> estimator -> controller -> plant through `cosim.System` and
returns every recorded output.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from importlib import resources
from dataclasses import dataclass, field

import numpy as np

from tracked_fmus import consistency
from tracked_fmus.cosim import Fmu, System

#: The wiring of the shipped systems, declared once in the Rust system table
#: (packaging/src/systems.rs) and generated from it into wiring.json: the
#: signal groups, and each system's connections [from, output, to, input].
WIRING = json.loads(resources.files("tracked_fmus").joinpath("wiring.json").read_text())
#: The state the plant outputs and the estimator estimates: the controller's inputs.
STATE = WIRING["groups"]["STATE"]
#: The plant's sensor readings: the estimator's measurement inputs.
SENSORS = WIRING["groups"]["SENSORS"]
#: The plant's count of GPS fixes (an Integer), wired into the estimator's
#: input of the same name after the sensors: how the estimator tells a fresh
#: fix from one held (unwired, it rebuilds the plant's GPS clock).
GPS_FIXES = WIRING["groups"]["GPS_FIXES"]
#: What the estimator learns of the ground, wired into the controller's input
#: of the same name (unwired, the controller takes its own mu_t parameter).
TERRAIN = WIRING["groups"]["TERRAIN"]
#: How long before the communication point the estimate stands (0 up to the
#: estimator's h_design, the step beyond it), wired into the controller's input
#: of the same name, which then carries the estimate to the step's end.
STATE_AGE = WIRING["groups"]["STATE_AGE"]
ESTIMATOR_RECORD = STATE + ["theta_ddot", "std_x", "std_y", "std_theta", "std_v", "std_omega", "cov_x_y",
                            "cov_x_theta", "cov_y_theta", "slip_l", "slip_r", "nis_gps", "nis_enc", "acc_nis", "health",
                    "mu_t_est", "mu_t_std", "nis_aid", "mu_t_drift"]

#: The noise figures of the estimator issue's test (also set in the estimator).
NOISY = {"acc_noise_std": 0.02, "gps_noise_std": 0.02, "gps_period": 0.1, "enc_noise_std": 0.01, "seed": 1}
#: The controller's commands: the plant's inputs.
COMMANDS = WIRING["groups"]["COMMANDS"]
PLANT_RECORD = STATE + ["alpha", "beta", "u_icr", "sigma_l", "sigma_r", "F_l", "F_r"]
CONTROLLER_RECORD = COMMANDS + ["x_ref", "y_ref", "theta_ref", "v_ref_t", "omega_ref_t", "e1", "e2", "e3", "v_c", "omega_c",
                                "e_v1", "e_v2", "lyapunov_V", "F_l_demand", "F_r_demand",
                                "traction_limited", "sprocket_limited", "twist_limited"]

#: The rig does not know its heading at start: the estimator's initial heading
#: 20 deg off the plant's (0), with a standard deviation of 0.6 rad.
HEADING_UNKNOWN = {"theta0": math.radians(20.0), "theta0_std": 0.6}

#: The paper's start (section 4): vehicle at [-1, -2, 0] at rest.
PAPER_START = {"x0": -1.0, "y0": -2.0, "theta0": 0.0}

#: Every engineering addition switched off: eq. (42) verbatim.
PAPER_LAW = {"limit_traction": False, "limit_sprocket_speed": False, "anti_windup": False,
             "filter_derivative": False, "limit_twist": False, "limit_gains": False,
             "predict_track_speed": False, "filter_track_speed": False, "course_speed": False,
             "friction_at_command": False, "slip_preview": False, "weigh_slip": False,
             "observe_deficit": False}


@dataclass
class Scenario:
    name: str
    title: str
    plant: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    t_end: float = 10.0
    h: float = 1e-3
    #: metrics are taken over t >= t_metrics
    t_metrics: float = 2.0
    #: circle (centre x, centre y, radius) of the reference, or None for a path
    circle: tuple | None = (0.0, -10.0, 10.0)
    #: None: perfect state feedback; else the estimator's parameters (the
    #: loop is then plant -> estimator -> controller -> plant)
    estimator: dict | None = None
    #: sensor noise figures, set in the plant and (but the seed) in the estimator
    sensors: dict = field(default_factory=dict)
    #: variables changed during the run, (time s, instance, variable, value):
    #: each set at the first communication point t >= time, e.g. the ground
    #: under the plant, [(10.0, "plant", "mu_l", 0.3)] (see `cosim.System.run`)
    changes: list = field(default_factory=list)


SCENARIOS = {
    s.name: s
    for s in [
        Scenario("A_ideal_loop_no_slip", "A: paper's ideal loop on the model the law was designed on (forces as commanded, no lateral slip, eq. 42 verbatim)",
                 plant={**PAPER_START, "actuation": 1, "lateral_slip": False}, controller=dict(PAPER_LAW)),
        Scenario("A_ideal_loop", "A: paper's ideal loop on the sliding plant (forces as commanded, eq. 42 verbatim)",
                 plant={**PAPER_START, "actuation": 1}, controller=dict(PAPER_LAW)),
        Scenario("B_paper_law_real_plant", "B: paper's law verbatim on the real plant (sprocket speeds, slip)",
                 plant=dict(PAPER_START), controller=dict(PAPER_LAW), t_metrics=5.0),
        Scenario("B_engineered_real_plant", "B: engineered controller (limits, anti-windup, filtered derivative) on the real plant",
                 plant=dict(PAPER_START), controller={}, t_metrics=5.0),
        Scenario("C_tramming_circle", "C: drill-rig tramming, 1 m/s on a 10 m circle",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "omega_ref": -0.1}, t_end=20.0, t_metrics=5.0),
        Scenario("C_tramming_waypoints", "C: drill-rig tramming, 1 m/s along a waypoint path (bench pattern)",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "trajectory": 1}, t_end=90.0, t_metrics=5.0,
                 circle=None),
        Scenario("D_estimated_paper_exact", "D: paper's scenario, engineered controller, estimator in the loop, exact sensors",
                 plant=dict(PAPER_START), controller={}, t_metrics=5.0, estimator={}),
        Scenario("D_estimated_paper_noisy", "D: paper's scenario, estimator in the loop, noisy sensors (acc 0.02, GPS 0.02 at 10 Hz, enc 0.01)",
                 plant=dict(PAPER_START), controller={}, t_metrics=5.0, estimator={}, sensors=dict(NOISY)),
        Scenario("D_estimated_tramming_exact", "D: tramming 1 m/s on a 10 m circle, estimator in the loop, exact sensors",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "omega_ref": -0.1}, t_end=20.0, t_metrics=5.0,
                 estimator={}),
        Scenario("D_estimated_tramming_noisy", "D: tramming 1 m/s on a 10 m circle, estimator in the loop, noisy sensors",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "omega_ref": -0.1}, t_end=20.0, t_metrics=5.0,
                 estimator={}, sensors=dict(NOISY)),
        Scenario("D_estimated_waypoints_exact", "D: tramming 1 m/s along the waypoint path, estimator in the loop, exact sensors",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "trajectory": 1}, t_end=90.0, t_metrics=5.0,
                 circle=None, estimator={}),
        Scenario("D_estimated_waypoints_noisy", "D: tramming 1 m/s along the waypoint path, estimator in the loop, noisy sensors",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "trajectory": 1}, t_end=90.0, t_metrics=5.0,
                 circle=None, estimator={}, sensors=dict(NOISY)),
        Scenario("D_estimated_paper_heading_unknown", "D: paper's scenario, noisy sensors, the estimator's initial heading 20 deg off (theta0_std 0.6 rad)",
                 plant=dict(PAPER_START), controller={}, t_metrics=6.0, estimator=dict(HEADING_UNKNOWN),
                 sensors=dict(NOISY)),
        Scenario("E_unknown_ground_paper", "E: paper's turn on ground the loop was not told (plant mu_t 0.70, estimator and controller 0.80): the estimator learns it, the controller takes it",
                 plant={**PAPER_START, "mu_t": 0.70}, controller={}, t_metrics=8.0, estimator={}, sensors=dict(NOISY)),
        Scenario("E_unknown_ground_tramming", "E: tramming circle on ground the loop was not told (plant mu_t 0.60)",
                 plant={**PAPER_START, "mu_t": 0.60}, controller={"v_ref": 1.0, "omega_ref": -0.1}, t_end=20.0,
                 t_metrics=10.0, estimator={}, sensors=dict(NOISY)),
        Scenario("E_unknown_ground_waypoints", "E: the waypoint path on ground the loop was not told (plant mu_t 0.60)",
                 plant={**PAPER_START, "mu_t": 0.60}, controller={"v_ref": 1.0, "trajectory": 1}, t_end=90.0,
                 t_metrics=10.0, circle=None, estimator={}, sensors=dict(NOISY)),
        Scenario("E_ground_change_paper", "E: paper's turn, the plant's mu_t steps from 0.80 to 0.74 at t = 8 s",
                 plant=dict(PAPER_START), controller={}, t_end=14.0, t_metrics=12.0, estimator={}, sensors=dict(NOISY),
                 changes=[(8.0, "plant", "mu_t", 0.74)]),
        Scenario("E_slippery_turn", "E: paper's turn on ground that cannot carry it (plant mu_t 0.60: 6.4 m/s^2 asked, 5.9 given): slowed, not lost",
                 plant={**PAPER_START, "mu_t": 0.60}, controller={}, t_metrics=8.0, estimator={}, sensors=dict(NOISY)),
        Scenario("D_estimated_tramming_heading_unknown", "D: tramming circle, noisy sensors, the estimator's initial heading 20 deg off (theta0_std 0.6 rad)",
                 plant=dict(PAPER_START), controller={"v_ref": 1.0, "omega_ref": -0.1}, t_end=20.0, t_metrics=10.0,
                 estimator=dict(HEADING_UNKNOWN), sensors=dict(NOISY)),
    ]
}


#: Each SSD of each archive and the driver's scenario it stands for (the
#: loop has no noisy scenario of its own: the paper's with the sensor noise).
SSP_VARIANTS = {
    ("TrackedVehicleLoop", "SystemStructure.ssd"): SCENARIOS["B_engineered_real_plant"],
    ("TrackedVehicleLoop", "tramming.ssd"): SCENARIOS["C_tramming_circle"],
    ("TrackedVehicleLoop", "noisy.ssd"): dataclasses.replace(SCENARIOS["B_engineered_real_plant"],
                                                             sensors=dict(NOISY)),
    ("TrackedVehicleSystem", "SystemStructure.ssd"): SCENARIOS["D_estimated_paper_exact"],
    ("TrackedVehicleSystem", "tramming.ssd"): SCENARIOS["D_estimated_tramming_exact"],
    ("TrackedVehicleSystem", "noisy.ssd"): SCENARIOS["D_estimated_paper_noisy"],
}


def connections(system: str, gps_fix_count: bool = True) -> list[tuple[str, str, str, str]]:
    """The connections of a shipped system, `TrackedVehicleLoop` (perfect
    state feedback) or `TrackedVehicleSystem` (with the estimator), as
    (from, output, to, input); `gps_fix_count=False` leaves the estimator's
    input of that name unwired."""
    links = [tuple(c) for c in WIRING["systems"][system]]
    return links if gps_fix_count else [c for c in links if c[3] not in GPS_FIXES]


def build(fmus: pathlib.Path, scenario: Scenario, plant_overrides=None, controller_overrides=None,
          estimator_overrides=None, master="ordered", gps_fix_count=True):
    """The scenario's instances with their parameters set (not initialised)
    and connected: (system, record), `record` the outputs `simulate` records
    per instance. `gps_fix_count=False` leaves the estimator's input of that
    name unwired (it then rebuilds the plant's GPS clock). Free with
    `system.free()`."""
    fmus_by_name = {}
    try:
        plant = fmus_by_name["plant"] = Fmu(fmus / "TrackedVehiclePlant.fmu", instance_name="plant")
        controller = fmus_by_name["controller"] = Fmu(fmus / "TrackedVehicleController.fmu", instance_name="controller")
        plant.setup(**{**scenario.plant, **scenario.sensors, **(plant_overrides or {})})
        controller.setup(**{**scenario.controller, **(controller_overrides or {})})
        record = {"plant": PLANT_RECORD, "controller": CONTROLLER_RECORD}
        if scenario.estimator is None:
            links = connections("TrackedVehicleLoop")
        else:
            estimator = fmus_by_name["estimator"] = Fmu(fmus / "TrackedVehicleEstimator.fmu", instance_name="estimator")
            noise = {k: v for k, v in scenario.sensors.items() if k != "seed"}
            estimator.setup(**{"theta0": scenario.plant.get("theta0", 0.0), **noise, **scenario.estimator,
                               **(estimator_overrides or {})})
            record["estimator"] = ESTIMATOR_RECORD
            links = connections("TrackedVehicleSystem", gps_fix_count)
        return System(fmus_by_name, links, master=master), record
    except BaseException:
        for fmu in fmus_by_name.values():
            fmu.free()
        raise


def simulate(fmus: pathlib.Path, scenario: Scenario, progress=None, plant_overrides=None, controller_overrides=None,
             estimator_overrides=None, before_step=None, master="ordered", gps_fix_count=True, record_more=None):
    """Runs one scenario; returns {'time', 'plant.x', ..., 'controller.e1', ...,
    'failure'}. The instances get their parameters, then the system
    initialises them together (enter, propagate, exit) and steps them with
    `master` ("ordered" or "jacobi", see `cosim.System`), making the
    scenario's `changes` on the way. `gps_fix_count`:
    see `build`; `record_more`: {instance: [variable, ...]} recorded besides."""
    system, record = build(fmus, scenario, plant_overrides, controller_overrides, estimator_overrides, master,
                           gps_fix_count)
    record = {name: variables + (record_more or {}).get(name, []) for name, variables in record.items()}
    try:
        system.initialize()
        data = system.run(scenario.t_end, scenario.h, record, progress=progress, before_step=before_step,
                          changes=scenario.changes)
        data["failure"] = system.failure
        return data
    finally:
        system.free()


def nearest_on_polyline(px, py, qx, qy):
    """Distance of each point (px, py) to the polyline through (qx, qy), and
    the direction of the polyline there (rad)."""
    ax, ay, bx, by = qx[:-1], qy[:-1], qx[1:], qy[1:]
    dx, dy = bx - ax, by - ay
    keep = dx * dx + dy * dy > 1e-18
    ax, ay, dx, dy = ax[keep], ay[keep], dx[keep], dy[keep]
    seg2 = dx * dx + dy * dy
    distance = np.empty_like(px)
    direction = np.empty_like(px)
    for k, (x, y) in enumerate(zip(px, py)):
        s = np.clip(((x - ax) * dx + (y - ay) * dy) / seg2, 0.0, 1.0)
        d2 = (ax + s * dx - x) ** 2 + (ay + s * dy - y) ** 2
        j = int(np.argmin(d2))
        distance[k] = math.sqrt(d2[j])
        direction[k] = math.atan2(dy[j], dx[j])
    return distance, direction


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def ten_ms(scenario: Scenario) -> int:
    """Samples in 10 ms: the spacing at which C is checked against a
    polyline reference, and at which that polyline is drawn (1 cm apart at
    1 m/s: the chord error on a 5 m radius is 3 um)."""
    return max(1, int(round(0.01 / scenario.h)))


def path_points(scenario: Scenario, t, t_from=-math.inf):
    """Indices of the samples at which C is checked against the path: every
    one from `t_from` on against a circle, every 10 ms against a polyline."""
    idx = np.nonzero(t >= t_from - 1e-9)[0]
    return idx if scenario.circle is not None else idx[::ten_ms(scenario)]


def distance_from(scenario: Scenario, data, t_from: float) -> float:
    """The largest distance of C to the reference path from t = `t_from` on, m
    (at the samples `path_points` checks)."""
    idx = path_points(scenario, data["time"], t_from)
    return float(path_errors(scenario, data, idx)[0].max())


def path_errors(scenario: Scenario, data, idx):
    """At the samples `idx`: distance of C to the reference path and the
    course error, the direction of C's velocity (beta = theta + alpha)
    against the path's tangent at the nearest point, rad. Independent of the
    time-indexing of the reference (an along-track lag is not a path error)."""
    x, y, beta = data["plant.x"][idx], data["plant.y"][idx], data["plant.beta"][idx]
    if scenario.circle is not None:
        cx, cy, radius = scenario.circle
        clockwise = scenario.controller.get("omega_ref", -0.8) < 0
        distance = np.abs(np.hypot(x - cx, y - cy) - radius)
        tangent = np.arctan2(y - cy, x - cx) + (-np.pi / 2 if clockwise else np.pi / 2)
    else:
        step = ten_ms(scenario)
        distance, tangent = nearest_on_polyline(x, y, data["controller.x_ref"][::step], data["controller.y_ref"][::step])
    return distance, wrap(beta - tangent)


def metrics(scenario: Scenario, data) -> dict:
    """The figures each scenario reports, over t >= scenario.t_metrics."""
    t = data["time"]
    if data.get("failure") is not None or t[-1] < scenario.t_metrics:
        t_fail, why = data.get("failure") or (t[-1], "")
        return {"failed_at_s": float(t_fail), "failure": why, "spin_out": True,
                "max_abs_yaw_rate_rad_s": float(np.abs(data["plant.omega"]).max()),
                "max_abs_force_N": float(np.abs(data["controller.F_l_cmd"]).max())}
    idx = path_points(scenario, t, scenario.t_metrics)
    part = {k: v[idx] for k, v in data.items() if isinstance(v, np.ndarray)}
    distance, course = path_errors(scenario, data, idx)
    v = np.hypot(data["plant.v"], data["plant.v_lat"])  # speed of C along its path
    v_ref = scenario.controller.get("v_ref", 8.0)
    outside = np.nonzero(np.abs(v - v_ref) > 0.01 * abs(v_ref))[0]
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] + 1 < len(t):
        settle = float(t[outside[-1] + 1])
    else:
        settle = math.inf
    e3 = np.abs(part["controller.e3"])
    estimation = estimation_metrics(data) if scenario.estimator is not None else {}
    return {
        **estimation,
        "speed_within_1pct_from_s": settle,
        "distance_max_m": float(distance.max()),
        "distance_rms_m": float(np.sqrt(np.mean(distance**2))),
        "course_error_max_deg": float(np.degrees(np.abs(course).max())),
        "course_error_rms_deg": float(np.degrees(np.sqrt(np.mean(course**2)))),
        "e3_max_deg": float(np.degrees(e3.max())),
        "along_track_lag_final_m": float(data["controller.e1"][-1]),
        "max_abs_yaw_rate_rad_s": float(np.abs(data["plant.omega"]).max()),
        "spin_out": bool(np.abs(part["plant.omega"]).max() > 3.0 or np.abs(course).max() > np.pi / 2),
        "t_metrics_s": scenario.t_metrics,
    }


def pose_errors(data):
    """The estimate's pose error [x, y, theta] (heading wrapped) at every
    sample, and the pose covariance the estimator reports (`std_*`, `cov_*`)."""
    dx, dy = data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"]
    dth = wrap(data["estimator.theta"] - data["plant.theta"])
    sxx, syy, stt = data["estimator.std_x"] ** 2, data["estimator.std_y"] ** 2, data["estimator.std_theta"] ** 2
    sxy, sxt, syt = data["estimator.cov_x_y"], data["estimator.cov_x_theta"], data["estimator.cov_y_theta"]
    cov = np.stack([np.stack([sxx, sxy, sxt], -1), np.stack([sxy, syy, syt], -1), np.stack([sxt, syt, stt], -1)], -2)
    return np.stack([dx, dy, dth], -1), cov


#: The plant's lateral friction mu_t when a scenario does not set it (Table 1).
TABLE1_MU_T = 0.8


def parameter_at(scenario: Scenario, unit: str, name: str, t, start: float):
    """The value of the parameter `unit.name` at the times `t`: `start`, then
    each of the scenario's `changes` of it from the first point t >= its time
    (changes due at the same time in their list order, the last one standing,
    as `cosim.System.run` makes them)."""
    value = np.full(np.shape(t), float(start))
    for when, _, _, v in sorted((c for c in scenario.changes if c[1:3] == (unit, name)), key=lambda c: c[0]):
        value[np.asarray(t) >= when - 1e-9] = v
    return value


def plant_mu_t(scenario: Scenario, t):
    """The plant's mu_t at the times `t`: the scenario's (else Table 1's),
    with its `changes` of the plant's mu_t from the first point t >= their time."""
    return parameter_at(scenario, "plant", "mu_t", t, scenario.plant.get("mu_t", TABLE1_MU_T))


#: How often wandering ground takes its next mu_t, s (`wandering_ground`).
WANDER_PERIOD_S = 0.1


def wander(scenario: Scenario, unit: str, name: str, rate_std: float, seed, period: float = WANDER_PERIOD_S,
           start: float | None = None) -> Scenario:
    """`scenario` with the Real parameter `unit.name` on a random walk: its
    value at time t is what the scenario gives it then (`start`, else the
    scenario's `unit` section, from t = 0; its own `changes` of the
    parameter from their time on) plus a walk with a standard deviation of
    `rate_std` over one second, 1/sqrt(s), that takes a step every `period`
    s from t = `period` on (increments normal, variance `rate_std^2 period`,
    drawn from `seed`, an integer or a `numpy.random.Generator`). The walk is
    made of changes of the parameter (at every step and at the scenario's
    own changes of it, which it replaces), so the parameter must be tunable
    in its FMU."""
    if not (math.isfinite(rate_std) and rate_std >= 0.0):
        raise ValueError(f"wander: rate_std must be finite and >= 0, got {rate_std!r}")
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f"wander: period must be finite and > 0 s, got {period!r}")
    if start is None:
        start = getattr(scenario, unit).get(name)
        if start is None:
            raise ValueError(f"wander: {unit}.{name} has no value in the scenario: give its start")
    times = period * np.arange(1, math.ceil(scenario.t_end / period - 1e-9))
    walk = np.cumsum(np.random.default_rng(seed).normal(0.0, rate_std * math.sqrt(period), len(times)))
    own = [c for c in scenario.changes if c[1:3] == (unit, name)]
    others = [c for c in scenario.changes if c[1:3] != (unit, name)]
    points = np.array(sorted({float(t) for t in times} | {float(c[0]) for c in own}))
    # at each point: the scenario's value then, plus the walk as its last step by then left it
    steps = np.searchsorted(times, points + 1e-9)
    values = parameter_at(scenario, unit, name, points, start) + np.concatenate(([0.0], walk))[steps]
    changes = [(float(t), unit, name, float(v)) for t, v in zip(points, values)]
    return dataclasses.replace(scenario, changes=others + changes)


def wandering_ground(scenario: Scenario, rate_std: float, seed, period: float = WANDER_PERIOD_S) -> Scenario:
    """`scenario` on ground whose mu_t wanders: `wander` of the plant's mu_t
    (from the scenario's, else Table 1's). With `rate_std` the estimator's
    `mu_t_rate_std` the ground is what the filter's random walk of mu_t
    assumes: the ground its covariance of mu_t is to be consistent on."""
    return wander(scenario, "plant", "mu_t", rate_std, seed, period, float(scenario.plant.get("mu_t", TABLE1_MU_T)))


def nees_series(scenario: Scenario, data, t_from=2.0, t_to=math.inf, every=10):
    """Per-time NEES of one run, every `every` samples over [t_from, t_to]:
    {'time', 'pose' (3 dof, [x, y, theta]), 'mu_t' (1 dof, the terrain
    state against the plant's mu_t; None where the estimator does not learn
    it, mu_t_std 0)}. The series of several runs are the rows of the
    consistency test (`tracked_fmus.consistency.evaluate`)."""
    t = data["time"]
    idx = np.nonzero((t >= t_from - 1e-9) & (t <= t_to + 1e-9))[0][::every]
    err, cov = pose_errors({k: v[idx] for k, v in data.items() if isinstance(v, np.ndarray)})
    std = data["estimator.mu_t_std"][idx]
    mu_t = None
    if np.all(std > 0):
        mu_t = ((data["estimator.mu_t_est"][idx] - plant_mu_t(scenario, t[idx])) / std) ** 2
    return {"time": t[idx], "pose": consistency.nees(err, cov), "mu_t": mu_t}


def estimation_metrics(data, t_from=2.0) -> dict:
    """Estimation errors against the plant's truth over [t_from, T]: RMS of
    the position, heading and yaw-rate errors, their maxima over the whole
    run, the run's time-average NEES of the pose [x, y, theta] from the
    estimator's own covariance outputs (3 for a consistent filter; one
    run's figure: the consistency test over runs is `nees_series` and
    `tracked_fmus.consistency`), and the largest value of its health output
    over the run (< 1 when consistent)."""
    t = data["time"]
    err, cov = pose_errors(data)
    ex, dth = np.hypot(err[:, 0], err[:, 1]), err[:, 2]
    ew = np.abs(data["estimator.omega"] - data["plant.omega"])
    window = t >= t_from - 1e-9
    rms = lambda a: float(np.sqrt(np.mean(a[window] ** 2)))  # noqa: E731
    nees = consistency.nees(err[window], cov[window])
    return {
        "est_position_max_m": float(ex.max()),
        "est_heading_max_rad": float(np.abs(dth).max()),
        "est_position_rms_m": rms(ex),
        "est_heading_rms_deg": float(np.degrees(rms(dth))),
        "est_yaw_rate_rms_rad_s": rms(ew),
        "est_nees_pose": float(np.mean(nees)),
        "est_health_max": float(np.max(data["estimator.health"])),
    }


def chi2_band(dof: int, runs: int, coverage=0.95) -> tuple[float, float]:
    """The two-sided `coverage` band of the mean of `runs` independent
    chi-square samples of `dof` degrees of freedom (the per-time average NEES
    over runs): exact quantiles, `tracked_fmus.consistency.chi2_band`."""
    return consistency.chi2_band(dof, runs, coverage)
