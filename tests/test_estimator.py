"""The estimator FMU, the plant's sensors, and the full three-FMU loop
plant -> estimator -> controller -> plant.

Claims about noisy runs hold over many seeds: every loop goal below is
asserted for each of eight noise seeds (2 to 9, consecutive, none chosen),
under an ordered and under a Jacobi master. Thresholds are the estimator
issue's goals, not measured values (the figures measured are in docs/results.md,
from the many-seed study `tracked-fmus study estimation_study`)."""

import copy
import dataclasses
import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from tracked_fmus import consistency as C
from tracked_fmus import scenarios as S
from tracked_fmus.cosim import Fmu, System, status_of

OK, DISCARD, ERROR = 0, 2, 3
SEEDS = list(range(2, 10))
MASTERS = ["ordered", "jacobi"]
#: The random walk of mu_t the estimator's filter assumes, 1/sqrt(s): its default mu_t_rate_std.
MU_T_RATE_STD = 0.001
#: (scenario with noisy sensors, the same with exact sensors)
LOOPS = {
    "paper": ("D_estimated_paper_noisy", "D_estimated_paper_exact"),
    "tramming": ("D_estimated_tramming_noisy", "D_estimated_tramming_exact"),
    "waypoints": ("D_estimated_waypoints_noisy", "D_estimated_waypoints_exact"),
}
HEADING_UNKNOWN = {"paper": "D_estimated_paper_heading_unknown", "tramming": "D_estimated_tramming_heading_unknown"}


@pytest.fixture(scope="session")
def estimator_fmu(plant_fmu):
    path = plant_fmu.parent / "TrackedVehicleEstimator.fmu"
    assert path.exists()
    return path


def test_validates(estimator_fmu):
    assert validate_fmu(str(estimator_fmu)) == []
    with zipfile.ZipFile(estimator_fmu) as z:
        assert "binaries/linux64/TrackedVehicleEstimator.so" in z.namelist()


def test_estimate_at_rest_from_exact_readings(estimator_fmu):
    # At rest at (3, 4) heading 0.2: accelerometers read 0, GPS the position.
    fmu = Fmu(estimator_fmu, instance_name="estimator")
    fmu.initialize(theta0=0.2, gps_x=3.0, gps_y=4.0)
    assert fmu.get("x", "y") == pytest.approx([3.0, 4.0], abs=1e-12), "the prior at the GPS inputs"
    for _ in range(100):
        fmu.step(1e-3)
    x, y, th, v, w = fmu.get("x", "y", "theta", "v", "omega")
    assert (x, y) == pytest.approx((3.0, 4.0), abs=1e-6)
    assert th == pytest.approx(0.2, abs=1e-9) and abs(v) < 1e-6 and abs(w) < 1e-6
    fmu.free()


def test_outputs_do_not_depend_on_inputs_set_at_the_same_point(estimator_fmu):
    fmu = Fmu(estimator_fmu, instance_name="estimator")
    fmu.initialize(gps_x=3.0, gps_y=4.0)
    fmu.step(1e-3)
    before = fmu.get("x", "y", "v", "omega")
    fmu.set(gps_x=30.0, gps_y=-4.0, acc1_x=5.0, enc_l=9.0)
    assert fmu.get("x", "y", "v", "omega") == before, "no direct feedthrough"
    fmu.step(1e-3)
    assert fmu.get("x", "y", "v", "omega") != before, "the step consumes them"
    fmu.free()


def test_a_step_beyond_the_budget_is_refused_at_once(estimator_fmu):
    fmu = Fmu(estimator_fmu, instance_name="estimator")
    fmu.initialize()
    assert status_of(fmu.slave.doStep, 0.0, 1e300) == ERROR
    assert any("largest communication step" in m and "10 s" in m for m in fmu.errors()), fmu.errors()
    # refused, nothing changed: the instance steps on normally
    assert status_of(fmu.slave.doStep, 0.0, 1e-3) == OK
    fmu.free()


def test_a_reading_far_out_of_range_is_discarded_by_the_step_that_sees_it(estimator_fmu):
    # extrapolated over the 10 s step (h_design raised to it), the reading blows the estimate up
    fmu = Fmu(estimator_fmu, instance_name="estimator")
    fmu.setup(h_design=10.0)
    fmu.initialize()
    assert status_of(fmu.slave.doStep, 0.0, 1e-3) == OK
    good = fmu.get("x", "y", "theta", "v", "v_lat", "omega")
    fmu.set(acc3_y=1000.0)
    assert status_of(fmu.slave.doStep, 1e-3, 10.0) == DISCARD
    assert fmu.get("x", "y", "theta", "v", "v_lat", "omega") == good, "outputs as before, all finite"
    fmu.free()


@pytest.mark.parametrize("name", S.SENSORS)
def test_non_finite_readings_are_refused(estimator_fmu, name):
    fmu = Fmu(estimator_fmu, instance_name="estimator")
    fmu.initialize()
    assert status_of(fmu.slave.setReal, [fmu.vr(name)], [math.nan]) == ERROR
    assert any(f"'{name}'" in m and "finite" in m for m in fmu.errors())
    fmu.free()


def test_collinear_accelerometers_are_refused(estimator_fmu):
    fmu = Fmu(estimator_fmu, instance_name="estimator")
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.set(acc1_px=0.0, acc1_py=0.0, acc2_px=1.0, acc2_py=0.0, acc3_px=2.0, acc3_py=0.0)
    fmu.slave.enterInitializationMode()
    assert status_of(fmu.slave.exitInitializationMode) == ERROR
    assert any("collinear" in m for m in fmu.errors()), fmu.errors()
    fmu.free()


# ---------------------------------------------------------------------------
# The loop, over seeds and masters.
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs(plant_fmu, controller_fmu, estimator_fmu):
    cache = {}

    def get(name, seed=None, master="ordered", wandering=False, rate=MU_T_RATE_STD):
        """`wandering`: on wandering ground, the plant's mu_t a random walk at `rate` (by default
        the filter's own: `scenarios.wandering_ground`), drawn from the run's seed."""
        key = (name, seed, master, wandering, rate)
        if key not in cache:
            scenario = copy.deepcopy(S.SCENARIOS[name])
            if seed is not None:
                scenario.sensors["seed"] = seed
            if wandering:
                scenario = S.wandering_ground(scenario, rate, seed)
            data = S.simulate(plant_fmu.parent, scenario, master=master)
            cache[key] = (scenario, data, S.metrics(scenario, data))
        return cache[key]

    return get


def assert_estimation_goals(m, label):
    assert not m.get("spin_out", True), f"{label}: {m}"
    assert m["est_position_rms_m"] < 0.02, f"{label}: position RMS {m['est_position_rms_m']}"
    assert m["est_heading_rms_deg"] < 0.5, f"{label}: heading RMS {m['est_heading_rms_deg']}"
    assert m["est_yaw_rate_rms_rad_s"] < 0.02, f"{label}: yaw-rate RMS {m['est_yaw_rate_rms_rad_s']}"
    assert m["distance_max_m"] < 0.05, f"{label}: distance to the path {m['distance_max_m']}"
    # the readings agree with the model: the health output stays below its bound
    assert m["est_health_max"] < 1.0, f"{label}: health {m['est_health_max']}"


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("loop", list(LOOPS))
def test_noisy_loop_meets_the_goals(runs, loop, seed, master):
    # Goals over [2, T] s: position RMS < 2 cm, heading RMS < 0.5 deg, yaw-rate
    # RMS < 0.02 rad/s; distance to the path < 5 cm from t = 5 s.
    _, _, m = runs(LOOPS[loop][0], seed, master)
    assert_estimation_goals(m, f"{loop} seed {seed} {master}")


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("loop", list(LOOPS))
def test_exact_sensors_loop_meets_the_goals_and_tracks_like_perfect_feedback(runs, loop, master):
    _, _, m = runs(LOOPS[loop][1], None, master)
    assert_estimation_goals(m, f"{loop} exact {master}")
    # exact sensors: the estimate within 1 mm and 1 mrad of the truth from t = 2 s
    assert m["est_position_rms_m"] < 1e-3 and m["est_heading_rms_deg"] < math.degrees(1e-3), m


def test_exact_sensors_paper_tracking_is_the_perfect_feedback_one(runs):
    # Ordered master: the estimator's one-step prediction replaces the state
    # of the same communication point; the tracking must not notice.
    _, _, m = runs("D_estimated_paper_exact")
    _, _, perfect = runs("B_engineered_real_plant")
    assert m["est_position_max_m"] < 1e-3 and m["est_heading_max_rad"] < 1e-3, m
    assert abs(m["distance_max_m"] - perfect["distance_max_m"]) < 1e-3
    assert abs(m["course_error_max_deg"] - perfect["course_error_max_deg"]) < 0.1


# ---------------------------------------------------------------------------
# Consistency: Bar-Shalom's NEES test (tracked_fmus.consistency) on the runs
# above, the eight seeds of each loop as its N = 8 independent runs.
# ---------------------------------------------------------------------------

#: Batches of the NEES test's time average: 1 s on the paper's turn, 2.25 s
#: tramming, 11 s on the waypoint path.
NEES_BATCHES = 8


def test_chi_square_and_t_quantiles_match_the_tables():
    # (p, dof, quantile), Abramowitz & Stegun 26.4 and 26.7
    for p, k, q in [(0.025, 1, 9.82069e-4), (0.975, 3, 9.34840), (0.025, 8, 2.17973), (0.975, 24, 39.3641)]:
        assert C.chi2_quantile(p, k) == pytest.approx(q, rel=2e-5)
    for p, k, q in [(0.975, 1, 12.7062), (0.995, 7, 3.49948), (0.995, 19, 2.86093)]:
        assert C.t_quantile(p, k) == pytest.approx(q, rel=2e-5)
    assert S.chi2_band(3, 8) == pytest.approx((12.4011 / 8, 39.3641 / 8), rel=2e-5)


def test_exact_gaussian_errors_pass_and_a_scaled_covariance_fails():
    # 20 runs of 2000 errors drawn from a known 3 x 3 covariance, AR(1) in time
    # (correlation time 10 samples), 20 batches of 100
    rng = np.random.default_rng(5)
    p = np.array([[4e-4, 1e-4, 2e-4], [1e-4, 2.5e-4, -1e-4], [2e-4, -1e-4, 3e-4]])
    chol, a = np.linalg.cholesky(p), 0.9
    e = np.empty((20, 2000, 3))
    e[:, 0] = rng.standard_normal((20, 3)) @ chol.T
    for k in range(1, 2000):
        e[:, k] = a * e[:, k - 1] + math.sqrt(1 - a * a) * rng.standard_normal((20, 3)) @ chol.T
    verdict = {c: C.evaluate([C.nees(r, np.broadcast_to(c * p, (2000, 3, 3))) for r in e], 3, 20) for c in (1.0, 0.8, 1.25)}
    assert verdict[1.0].verdict == C.CONSISTENT, verdict[1.0]
    assert verdict[0.8].verdict == C.OPTIMISTIC, verdict[0.8]
    assert verdict[1.25].verdict == C.CONSERVATIVE, verdict[1.25]


def nees_runs(runs, loop, master, state):
    """The NEES series (`state` "pose" or "mu_t") of the eight noisy runs of `loop`."""
    return np.array([S.nees_series(*runs(LOOPS[loop][0], seed, master)[:2])[state] for seed in SEEDS])


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("loop", list(LOOPS))
def test_nees_of_the_pose_upper_bound_holds_over_the_seeds(runs, loop, master):
    # The filter never reports less uncertainty than its error has: the
    # verdict is not "optimistic". On these eight seeds it is "conservative"
    # on the paper's turn and tramming, "consistent" on the waypoint path
    # (time averages 2.17, 2.14 and 2.48 for 3); over 50
    # seeds (tracked-fmus study estimation_study) the paper's turn and
    # tramming are consistent (3.03, interval [2.51, 3.55]; 2.84 [2.42, 3.27])
    # and the waypoint path conservative by the band's count (2.79 [2.41,
    # 3.18], 85 % of the times in the band). A run's NEES level varies much from run to run
    # (1.3 to 7.8 over 50 seeds of the paper's turn, 1.1 to 2.9 on seeds
    # 2-9), and eight runs do not pin it.
    report = C.evaluate(nees_runs(runs, loop, master, "pose"), 3, NEES_BATCHES)
    assert report.verdict != C.OPTIMISTIC, f"{loop} {master}: {report}"


@pytest.mark.parametrize("loop", list(LOOPS))
def test_the_nees_test_rejects_the_pose_covariance_scaled_by_1_25_on_these_runs(runs, loop):
    # The same runs, the covariance the test reads multiplied by 1.25: the
    # test fails it as conservative. (Multiplied by 0.8, eight runs of an
    # estimator that is conservative on them come out consistent; the Rust
    # test, 64 runs of 40 s, rejects both scalings.)
    pose = nees_runs(runs, loop, "ordered", "pose")
    report = C.evaluate(pose / 1.25, 3, NEES_BATCHES)
    assert report.verdict == C.CONSERVATIVE, f"{loop}: {report}"
    assert C.evaluate(pose / 0.8, 3, NEES_BATCHES).time_mean > C.evaluate(pose, 3, NEES_BATCHES).time_mean


@pytest.mark.parametrize("loop", list(LOOPS))
def test_nees_of_the_terrain_state_is_conservative_by_design(runs, loop):
    # mu_t against the plant's: conservative (NEES 0.42, 0.14 and 0.29 for 1 on
    # these seeds; 0.37 over 50 seeds of the paper's turn): its random walk
    # (mu_t_rate_std) anticipates ground that changes, and a random walk's NEES
    # on constant ground is half what it is where the walk is real (about 0.5
    # at best; docs/model.md §12). The upper bound holds.
    report = C.evaluate(nees_runs(runs, loop, "ordered", "mu_t"), 1, NEES_BATCHES)
    assert report.verdict == C.CONSERVATIVE, f"{loop}: {report}"


def test_the_wandering_ground_is_the_filters_random_walk(estimator_fmu):
    # the estimator's default is the rate the tests walk at
    md = read_model_description(str(estimator_fmu))
    assert next(float(v.start) for v in md.modelVariables if v.name == "mu_t_rate_std") == MU_T_RATE_STD
    # the walk of a 20 s run: a change every 0.1 s, increments of std rate sqrt(0.1) (200 walks)
    walks = [S.wandering_ground(S.SCENARIOS["D_estimated_tramming_noisy"], MU_T_RATE_STD, seed) for seed in range(200)]
    assert [c[0] for c in walks[0].changes] == pytest.approx([0.1 * k for k in range(1, 200)])
    assert all(c[1:3] == ("plant", "mu_t") for c in walks[0].changes)
    steps = np.diff([[0.8] + [c[3] for c in w.changes] for w in walks], axis=1)
    assert np.std(steps) == pytest.approx(MU_T_RATE_STD * math.sqrt(0.1), rel=0.02)
    assert abs(np.mean(steps)) < 4 * MU_T_RATE_STD * math.sqrt(0.1) / math.sqrt(steps.size)
    # bad input is refused, by name
    for rate, period in [(-1e-3, 0.1), (math.nan, 0.1), (1e-3, 0.0), (1e-3, math.inf)]:
        with pytest.raises(ValueError, match="rate_std" if rate != 1e-3 else "period"):
            S.wandering_ground(S.SCENARIOS["D_estimated_tramming_noisy"], rate, 1, period=period)


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("loop", ["paper", "tramming"])
def test_on_wandering_ground_the_loop_meets_the_goals(runs, loop, master):
    for seed in SEEDS:
        _, _, m = runs(LOOPS[loop][0], seed, master, wandering=True)
        assert_estimation_goals(m, f"{loop} wandering seed {seed} {master}")


#: Ground that wanders twenty times faster than the filter's random walk of mu_t, 1/sqrt(s).
FAST_WANDER = 20 * MU_T_RATE_STD
#: The bound of mu_t_drift: chi-square(1) exceeded with probability 1e-9 (tables), as health's
#: other monitors.
DRIFT_BOUND = 37.3245


@pytest.mark.parametrize("master", MASTERS)
def test_on_ground_wandering_faster_than_the_filter_assumes_a_missed_goal_raises_health(runs, master):
    # mu_t_est lags such ground by several of its mu_t_std, and the 5 cm goal fails (5-17 cm from
    # the path on these seeds). The estimator says so: health above 1, from mu_t_drift above its
    # bound, wherever the loop misses by more than the goal for ground it handles less
    # well (10 cm, as on mu_t 0.66-0.72). A detector at health's false-alarm rate (1e-9) cannot
    # flag every miss: seed 7 ends 9.8 cm off with health 0.93 (drift 34.7 against 37.3), and
    # over the 100 runs of campaigns/paper_wandering.toml 37 of 38 misses raise it, the silent
    # one 6.8 cm off (docs/terrain.md).
    missed = 0
    for seed in SEEDS:
        _, data, m = runs(LOOPS["paper"][0], seed, master, wandering=True, rate=FAST_WANDER)
        late = data["time"] >= 2.0
        health, drift = data["estimator.health"][late], data["estimator.mu_t_drift"][late]
        # health is the worse monitor over its bound, the drift's among them
        assert np.all(health >= drift / DRIFT_BOUND * (1 - 1e-4)), seed  # (the FMU's quantile: to 1e-5)
        if m["distance_max_m"] > 0.05 or m["est_position_rms_m"] > 0.02 or m["est_heading_rms_deg"] > 0.5:
            missed += 1
            assert health.max() > 1.0 or m["distance_max_m"] < 0.10, \
                f"seed {seed}: missed silently ({m['distance_max_m']:.3f} m, health {health.max():.2f})"
    assert missed >= len(SEEDS) // 2, "the ground is meant to be more than the filter follows"


@pytest.mark.parametrize("h, reads", [(0.001, True), (0.01, True), (0.02, False), (0.05, False)])
def test_the_drift_monitor_reads_only_where_the_corrections_are_independent(fmus, h, reads):
    # up to the aid's averaging (10 ms) the corrections of mu_t are independent where the model
    # holds; beyond, the aid's error is the same from one reading to the next: mu_t_drift 0 after
    # the first readings (those place the prior, at no interval)
    scenario = dataclasses.replace(S.SCENARIOS["D_estimated_paper_noisy"], h=h, t_end=4.0)
    drift = S.simulate(fmus, scenario)["estimator.mu_t_drift"][2:]
    assert (drift.max() > 0.0) == reads and drift.max() < DRIFT_BOUND, drift.max()


@pytest.mark.parametrize("loop", ["paper", "tramming"])
def test_nees_of_the_terrain_state_is_in_its_band_on_the_ground_its_model_assumes(runs, loop):
    # The seeds of the conservative verdict above, the plant's mu_t now a random walk at the
    # filter's mu_t_rate_std: consistent on these seeds (time averages 0.77 and 0.94 for 1,
    # against 0.42 and 0.14 on constant ground), as over 50 seeds (tracked-fmus study
    # estimation_study: 0.93 [0.67, 1.19] and 1.12 [0.66, 1.57]; docs/model.md §12). The pose,
    # consistent over those 50 (3.26 and 2.81), is not optimistic on these seeds.
    def nees(state):
        return np.array([S.nees_series(*runs(LOOPS[loop][0], seed, wandering=True)[:2])[state] for seed in SEEDS])

    report = C.evaluate(nees("mu_t"), 1, NEES_BATCHES)
    assert report.verdict == C.CONSISTENT, f"{loop}: {report}"
    pose = C.evaluate(nees("pose"), 3, NEES_BATCHES)
    assert pose.verdict != C.OPTIMISTIC, f"{loop}: {pose}"


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("loop", list(HEADING_UNKNOWN))
def test_unknown_initial_heading_aligns_while_moving(runs, loop, seed, master):
    # theta0 20 deg off, theta0_std 0.6 rad: heading error < 1 deg from 6 s;
    # distance to the path < 5 cm from 6 s (paper) or 10 s (tramming).
    scenario, data, m = runs(HEADING_UNKNOWN[loop], seed, master)
    t = data["time"]
    late = t >= 6.0 - 1e-9
    err = np.degrees(np.abs(S.wrap(data["estimator.theta"] - data["plant.theta"])))
    assert err[late].max() < 1.0, f"{loop} seed {seed} {master}: heading error {err[late].max():.3f} deg after 6 s"
    assert scenario.t_metrics == (6.0 if loop == "paper" else 10.0)
    assert not m.get("spin_out", True) and m["distance_max_m"] < 0.05, f"{loop} seed {seed} {master}: {m}"


@pytest.mark.parametrize("fault", [
    # (a parameter that must equal the estimator's, set in the plant only)
    {"gps_px": 1.0},   # GPS antenna mounted 1 m ahead of C
    {"acc1_px": 0.1},  # accelerometer 1 mounted 10 cm off
    {"gps_noise_std": 0.08},  # a GPS four times noisier than the estimator is told
], ids=["gps lever arm", "accelerometer mounting", "gps noise"])
@pytest.mark.parametrize("loop", ["paper", "tramming"])
def test_health_rises_above_its_bound_within_5_s_of_a_mismatch(plant_fmu, loop, fault):
    # Above 1 from 2.0 s (GPS lever arm and noise: the GPS monitor starts
    # after 20 fixes) or within 0.13 s (accelerometer mounting); matched runs
    # stay below 0.91. Terrain the aid was not told is no longer such a
    # fault: the estimator learns it (tests/test_terrain.py).
    scenario = copy.deepcopy(S.SCENARIOS[LOOPS[loop][0]])
    scenario.sensors["seed"] = SEEDS[0]
    data = S.simulate(plant_fmu.parent, scenario, plant_overrides=fault)
    t, health = data["time"], data["estimator.health"]
    above = np.nonzero(health > 1.0)[0]
    assert len(above) and t[above[0]] < 5.0, f"{loop} {fault}: health max {health.max():.3f}"


@pytest.mark.parametrize("loop", list(LOOPS))
def test_the_three_unit_loop_is_bit_identical_under_both_masters(runs, loop):
    # No unit feeds through in step mode, and the initialization crosses the
    # chain plant -> estimator -> controller under both masters, so every
    # recorded value of every unit is the same.
    _, ordered, _ = runs(LOOPS[loop][0], SEEDS[0], "ordered")
    _, jacobi, _ = runs(LOOPS[loop][0], SEEDS[0], "jacobi")
    for column, values in ordered.items():
        if isinstance(values, np.ndarray):
            np.testing.assert_array_equal(values, jacobi[column], err_msg=column)


def test_estimates_are_the_same_under_both_masters_when_nothing_feeds_through(plant_fmu, estimator_fmu):
    # Open loop, plant -> estimator, neither with direct feedthrough: a Jacobi
    # and an ordered master feed the estimator the same readings, so its
    # outputs must agree bit for bit.
    outputs = {}
    for master in MASTERS:
        plant = Fmu(plant_fmu, instance_name="plant")
        estimator = Fmu(estimator_fmu, instance_name="estimator")
        plant.setup(**S.NOISY, x0=1.0, y0=2.0)
        estimator.setup(**{k: v for k, v in S.NOISY.items() if k != "seed"})
        system = System({"plant": plant, "estimator": estimator},
                        [("plant", s, "estimator", s) for s in S.SENSORS + S.GPS_FIXES], master=master)
        system.initialize()

        def drive(system):
            left = 12.0 if system.time < 1.0 else 13.0
            system.fmus["plant"].set(omega_l_cmd=left, omega_r_cmd=11.0)

        outputs[master] = system.run(2.0, 1e-3, {"estimator": S.STATE, "plant": S.STATE}, before_step=drive)
        system.free()
    for name in outputs["ordered"]:
        np.testing.assert_array_equal(outputs["ordered"][name], outputs["jacobi"][name], err_msg=name)
    assert abs(outputs["ordered"]["plant.omega"][-1]) > 0.1, "the vehicle must turn"


@pytest.mark.parametrize("seed", SEEDS[:4])
def test_gps_dropout_degrades_gracefully_and_recovers(plant_fmu, seed):
    # 2 s without GPS at 8 m/s: dead reckoning on the strapdown and encoders.
    scenario = copy.deepcopy(S.SCENARIOS["D_estimated_paper_noisy"])
    scenario.sensors["seed"] = seed

    def dropout(system):
        system.fmus["estimator"].set(gps_valid=0.0 if 4.0 <= system.time < 6.0 else 1.0)

    data = S.simulate(plant_fmu.parent, scenario, before_step=dropout)
    t = data["time"]
    err = np.hypot(data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"])
    during, after = (t >= 4.0) & (t < 6.0), t >= 7.0
    # the filter knows it is dead-reckoning: its std grows (measured: 1.8x), and stays honest
    assert data["estimator.std_x"][during].max() > 1.25 * data["estimator.std_x"][t < 4.0][-1]
    assert np.all(err[during] < 4.0 * np.hypot(data["estimator.std_x"], data["estimator.std_y"])[during])
    assert err[during].max() < 0.1
    assert err[after].max() < 0.05
    assert not S.metrics(scenario, data)["spin_out"]


def test_sensor_noise_is_the_same_whatever_the_communication_step(plant_fmu):
    # The GPS and encoder readings at a time do not depend on the step; the
    # accelerometers' step means do (they average over the step), their point
    # samples do not.
    noisy = {**S.NOISY, "gps_period": 0.05, "acc_point_sample": True}
    readings = {}
    for h in [1e-3, 5e-4]:
        fmu = Fmu(plant_fmu, instance_name=f"plant_{h}")
        fmu.initialize(**noisy)
        fmu.set(omega_l_cmd=10.0, omega_r_cmd=9.0)
        for _ in range(int(round(0.5 / h))):
            fmu.step(h)
        readings[h] = np.array(fmu.get(*S.SENSORS))
        fmu.free()
    np.testing.assert_allclose(readings[5e-4], readings[1e-3], rtol=1e-6, atol=1e-6)
    again = Fmu(plant_fmu, instance_name="again")
    again.initialize(**noisy)
    again.set(omega_l_cmd=10.0, omega_r_cmd=9.0)
    for _ in range(500):
        again.step(1e-3)
    np.testing.assert_array_equal(np.array(again.get(*S.SENSORS)), readings[1e-3])
    again.free()


def test_simulate_fmu_runs_the_default_experiment(estimator_fmu):
    from fmpy import simulate_fmu
    result = simulate_fmu(str(estimator_fmu))
    assert result["time"][-1] == pytest.approx(10.0)
    # All readings zero: the vehicle is at rest at the origin.
    assert np.all(np.abs(result["x"]) < 1e-9) and np.all(np.abs(result["omega"]) < 1e-9)


#: What the GPS protocol tests record besides the scenario's outputs.
FIX_COUNTS = {"plant": ["gps_fix_count"], "estimator": ["gps_fixes_used"]}


def test_the_gps_fix_count_wired_or_not_gives_bit_identical_estimates(plant_fmu):
    # Wired, the plant's gps_fix_count tells the estimator which readings are
    # fresh fixes; unwired (its start value -1), the estimator rebuilds the
    # plant's GPS clock from its own time. Both name the same fixes.
    scenario = dataclasses.replace(S.SCENARIOS["D_estimated_paper_noisy"], t_end=1.0)
    runs = {wired: S.simulate(plant_fmu.parent, scenario, gps_fix_count=wired, record_more=FIX_COUNTS)
            for wired in (True, False)}
    estimates = [name for name in runs[True] if name.startswith("estimator.")]
    assert len(estimates) == len(S.ESTIMATOR_RECORD) + 1
    for name in estimates:  # bit for bit
        np.testing.assert_array_equal(runs[True][name].view(np.uint64), runs[False][name].view(np.uint64),
                                      err_msg=name)
    # the fixes taken at 0, 0.1, ..., 0.9 s, each used by the step that follows it
    assert runs[True]["estimator.gps_fixes_used"][-1] == 10
    assert runs[True]["plant.gps_fix_count"][-1] == 11


@pytest.mark.parametrize("wired", [True, False])
def test_each_plant_fix_is_used_once_when_the_period_is_not_a_multiple_of_the_step(plant_fmu, wired):
    # GPS at 33 ms, communication every 10 ms: the plant takes fix n at
    # (n - 1) 33 ms and holds it over three or four points; the estimator must
    # use it exactly once, at the first point that shows it.
    scenario = dataclasses.replace(S.SCENARIOS["D_estimated_tramming_exact"], t_end=2.0, h=0.01,
                                   sensors={"gps_period": 0.033})
    data = S.simulate(plant_fmu.parent, scenario, gps_fix_count=wired, record_more=FIX_COUNTS)
    assert data["failure"] is None
    t, count, used = data["time"], data["plant.gps_fix_count"], data["estimator.gps_fixes_used"]
    np.testing.assert_array_equal(count, np.floor(t / 0.033 + 1e-6) + 1)
    assert set(np.diff(count)) == {0.0, 1.0}
    # a fix shown at a point is used by the step from it: one fix used per fix taken
    assert used[0] == 0
    np.testing.assert_array_equal(used[1:], count[:-1])
    assert used[-1] == 61, "fixes at 0, 33, ..., 1980 ms"
