"""Regression tests of the closed loop plant -> controller -> plant through
fmpy: the scenarios of the main job with their metrics asserted.

The thresholds are the goals of the controller issue (independent of this
code) where it states them, and otherwise bounds with a wide margin around the
measured figures that a sign error or a lost term would break by orders of
magnitude (measured values in comments)."""

import dataclasses
import math

import numpy as np
import pytest

from tracked_fmus import scenarios as S


@pytest.fixture(scope="module")
def runs(fmus):
    cache = {}

    def get(name):
        if name not in cache:
            scenario = S.SCENARIOS[name]
            data = S.simulate(fmus, scenario)
            cache[name] = (scenario, data, S.metrics(scenario, data))
        return cache[name]

    return get


def test_A_paper_law_on_its_design_model_reproduces_the_paper(runs):
    # Paper, section 4: "velocity settles after about 0.33 s", then follows the
    # circle closely. Measured: speed within 1 % from 0.485 s, distance 1.3e-5 m.
    _, data, m = runs("A_ideal_loop_no_slip")
    assert not m["spin_out"]
    assert 0.2 < m["speed_within_1pct_from_s"] < 1.0
    assert m["distance_max_m"] < 1e-3
    assert m["course_error_max_deg"] < 0.01
    assert np.all(data["plant.v_lat"] == 0.0)


def test_A_paper_law_spins_out_on_the_sliding_plant(runs):
    # The course of a sliding vehicle answers a yaw-rate change through a
    # right-half-plane zero at 2 mu_t g / (l |omega|) = 3.9 rad/s; the paper's
    # kinematic gains close the loop at ~20 rad/s. Measured: forces beyond 1e14 N
    # and the plant's integrator gives up at t = 0.15 s.
    _, _, m = runs("A_ideal_loop")
    assert m["spin_out"]
    assert m.get("failed_at_s", math.inf) < 5.0 or m["max_abs_yaw_rate_rad_s"] > 3.0


def test_B_paper_law_verbatim_spins_out_on_the_real_plant(runs):
    _, _, m = runs("B_paper_law_real_plant")
    assert m["spin_out"]  # measured: course error 177 deg, 1.6 m off the circle


def test_B_engineered_controller_meets_the_goal_on_the_real_plant(runs):
    # Goal: no spin-out, distance < 5 cm and heading error < 1 degree for t >= 5 s.
    # Measured: 0.59 cm, 0.04 degrees; speed within 1 % of 8 m/s from 2.83 s (held exactly by
    # tests/baselines/B_engineered_real_plant.json).
    _, data, m = runs("B_engineered_real_plant")
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.05
    assert m["course_error_max_deg"] < 1.0
    assert m["speed_within_1pct_from_s"] < 5.0
    assert abs(m["along_track_lag_final_m"]) < 0.05
    # Clockwise, as the paper's omega_r = -0.8 rad/s asks.
    assert data["plant.theta"][-1] < -7.0


@pytest.mark.parametrize("name", ["C_tramming_circle", "C_tramming_waypoints"])
def test_C_tramming_stays_within_2_cm_of_the_path(runs, name):
    # Goal: distance to the path < 2 cm for t >= 5 s. Measured: 0.84 cm (circle)
    # and 1.42 cm (waypoints), both the tail of the approach from the start 2.2 m
    # off (the waypoint path's corners, from 10 s: 0.05 cm, the test below).
    scenario, data, m = runs(name)
    assert not m["spin_out"]
    assert m["distance_max_m"] < 0.02
    if name == "C_tramming_waypoints":
        # Stops on the last waypoint (the bench's last hole) within 2 cm.
        end = (data["plant.x"][-1], data["plant.y"][-1])
        assert math.hypot(end[0] - 0.0, end[1] - 10.0) < 0.02
        assert abs(data["plant.v"][-1]) < 0.01


@pytest.mark.parametrize("mu_t", [0.6, 0.8, 1.0])
def test_the_waypoint_corners_are_driven_at_the_slip_they_need(fmus, mu_t):
    # A corner's turn rate rises and falls, and the vehicle's slip angle with it; the
    # heading must lead the course by that slip, and the yaw rate its rate. Perfect state
    # feedback, the controller told the ground, distance to the path from 10 s. With
    # slip_preview (the slip the course needs, looking ahead, fed forward) the corners cost at
    # most a tenth of tramming's 2 cm goal: measured 0.09 / 0.05 / 0.04 cm on mu_t 0.6 / 0.8 /
    # 1.0. Without it the law makes the slip's rate up through its errors: 2.06 / 1.22 / 0.89
    # cm (a sign error in the term doubles that).
    base = S.SCENARIOS["C_tramming_waypoints"]
    told = dataclasses.replace(base, controller={**base.controller, "mu_t": mu_t})
    off = dataclasses.replace(told, controller={**told.controller, "slip_preview": False})
    on_m, off_m = (S.distance_from(s, S.simulate(fmus, s, plant_overrides={"mu_t": mu_t}), 10.0) for s in (told, off))
    assert on_m < 0.002, f"{on_m * 100:.3f} cm"
    assert off_m > 0.5 * 0.89e-2 and on_m < off_m / 5, f"{on_m * 100:.3f} cm against {off_m * 100:.3f} cm without"


def test_lyapunov_function_falls_once_tracking(runs):
    # Eq. (44) on the engineered loop: large at the start, small once tracking.
    _, data, _ = runs("B_engineered_real_plant")
    v = data["controller.lyapunov_V"]
    t = data["time"]
    assert v[t > 8.0].max() < 1e-3 * v[:100].max()
