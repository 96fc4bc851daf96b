"""The estimator FMU, the plant's sensors, and the full three-FMU loop
plant -> estimator -> controller -> plant. Thresholds are the estimator
issue's goals where it states them (measured figures in comments)."""

import math
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import scenarios as S
from cosim import Fmu, status_of

ERROR = 3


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
    fmu.initialize(theta0=0.2)
    fmu.set(gps_x=3.0, gps_y=4.0)
    for _ in range(100):
        fmu.step(1e-3)
    x, y, th, v, w = fmu.get("x", "y", "theta", "v", "omega")
    assert (x, y) == pytest.approx((3.0, 4.0), abs=1e-6)
    assert th == pytest.approx(0.2, abs=1e-9) and abs(v) < 1e-6 and abs(w) < 1e-6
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


@pytest.fixture(scope="module")
def runs(plant_fmu, controller_fmu, estimator_fmu):
    cache = {}

    def get(name):
        if name not in cache:
            scenario = S.SCENARIOS[name]
            data = S.simulate(plant_fmu.parent, scenario)
            cache[name] = (scenario, data, S.metrics(scenario, data))
        return cache[name]

    return get


def test_exact_sensors_estimate_the_state_within_1_mm_and_1_mrad(runs):
    # Goal: within 1 mm and 1e-3 rad of the truth throughout, and the tracking
    # the same as with perfect state feedback to within 1 mm. Measured: 0.47 mm,
    # 1.3e-4 rad; distance max 2.174 cm against 2.171 cm.
    _, data, m = runs("D_estimated_paper_exact")
    assert m["est_position_max_m"] < 1e-3
    assert m["est_heading_max_rad"] < 1e-3
    _, _, perfect = runs("B_engineered_real_plant")
    assert abs(m["distance_max_m"] - perfect["distance_max_m"]) < 1e-3
    assert abs(m["course_error_max_deg"] - perfect["course_error_max_deg"]) < 0.1


def test_noisy_sensors_paper_scenario(runs):
    # Goals over [2, 10] s: position RMS < 2 cm, heading RMS < 0.5 deg, yaw
    # rate RMS < 0.02 rad/s. Measured (seed 1): 1.66 cm, 0.097 deg, 0.0083 rad/s.
    _, _, m = runs("D_estimated_paper_noisy")
    assert m["est_position_rms_2_10_m"] < 0.02
    assert m["est_heading_rms_2_10_deg"] < 0.5
    assert m["est_yaw_rate_rms_2_10_rad_s"] < 0.02
    assert not m["spin_out"]


def test_noisy_sensors_tramming_keeps_the_path_within_5_cm(runs):
    # Goal: distance to the path < 5 cm. Measured: 4.4 cm for t >= 5 s;
    # estimation RMS 1.7 cm, 1.18 deg, 0.020 rad/s (heading is weakly
    # observable at 1 m/s from a GPS with 2 cm noise).
    _, _, m = runs("D_estimated_tramming_noisy")
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.05
    assert m["est_position_rms_2_10_m"] < 0.02


def test_gps_dropout_degrades_gracefully_and_recovers(plant_fmu):
    # 2 s without GPS at 8 m/s: dead reckoning on the strapdown and encoders.
    # Measured: position error 3.9 cm before, 6.4 cm at the end of the
    # dropout, 3-4 cm after; the filter's own std grows from 2.6 to 8.3 cm.
    scenario = S.SCENARIOS["D_estimated_paper_noisy"]

    def dropout(system):
        system.fmus["estimator"].set(gps_valid=0.0 if 4.0 <= system.time < 6.0 else 1.0)

    data = S.simulate(plant_fmu.parent, scenario, before_step=dropout)
    t = data["time"]
    err = np.hypot(data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"])
    during, after = (t >= 4.0) & (t < 6.0), t >= 7.0
    assert data["estimator.std_x"][during].max() > 2 * data["estimator.std_x"][t < 4.0][-1]
    assert err[during].max() < 0.2
    assert err[after].max() < 0.06
    assert not S.metrics(scenario, data)["spin_out"]


def test_sensor_noise_is_the_same_whatever_the_communication_step(plant_fmu):
    noisy = {**S.NOISY, "gps_period": 0.05}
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
