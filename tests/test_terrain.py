"""Ground the loop was not told about: the plant's lateral friction mu_t
differs from the 0.8 the estimator and the controller start from. The
estimator learns it (mu_t_est), the controller takes what it learns, a turn
the ground cannot carry is slowed, and ground that changes during a run is
followed. Every closed-loop goal over 8 seeds and under both masters, with
the tolerances at the goals (`tracked-fmus study terrain` measures the same over
50 seeds per cell)."""

import dataclasses

import numpy as np
import pytest

from tracked_fmus import scenarios as S

SEEDS = range(1000, 1008)
MASTERS = ["ordered", "jacobi"]
PAPER = S.SCENARIOS["D_estimated_paper_noisy"]
TRAMMING = S.SCENARIOS["D_estimated_tramming_noisy"]
RECORD = {"controller": ["speed_limited", "v_allowed", "t_ref", "mu_t_used"]}


def run(fmus, scenario, mu_t, seed, master, **kw):
    scenario = dataclasses.replace(scenario, sensors={**scenario.sensors, "seed": seed}, **kw)
    data = S.simulate(fmus, scenario, plant_overrides={"mu_t": mu_t}, master=master, record_more=RECORD)
    assert data["failure"] is None, data["failure"]
    return scenario, data


def estimate_errors(data, t_from=5.0):
    """Position RMS (m) and heading RMS (rad) of the estimate over [t_from, T]."""
    w = data["time"] >= t_from - 1e-9
    pos = np.hypot(data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"])[w]
    head = S.wrap(data["estimator.theta"] - data["plant.theta"])[w]
    return float(np.sqrt(np.mean(pos**2))), float(np.sqrt(np.mean(head**2)))


def at(data, name, t):
    return data[name][np.searchsorted(data["time"], t - 1e-9)]


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("mu_t", [0.66, 0.72, 0.80, 0.88, 0.96, 1.0])
def test_the_papers_turn_holds_on_ground_the_loop_was_not_told(fmus, mu_t, seed, master):
    scenario, data = run(fmus, PAPER, mu_t, seed, master)
    # goals: < 5 cm from t = 8 s on mu_t 0.72-1.0, < 10 cm on 0.66-0.72
    goal = 0.05 if mu_t >= 0.72 else 0.10
    assert S.distance_from(scenario, data, 8.0) < goal
    # the estimate: position RMS < 2 cm, heading RMS < 0.5 deg over [5 s, T]
    pos, head = estimate_errors(data)
    assert pos < 0.02 and np.degrees(head) < 0.5
    # the ground learnt within 3 % by t = 6 s, and the controller takes it
    assert abs(at(data, "estimator.mu_t_est", 6.0) / mu_t - 1.0) < 0.03
    assert data["controller.mu_t_used"][-1] == data["estimator.mu_t_est"][-2]
    # what the filter now explains does not raise its health
    assert data["estimator.health"].max() < 1.0


#: Traction the loop is not told: corners of the drawn campaign's box (c, phi and K +-20 % of
#: Table 1's, m +5 %) on the ground whose turning moment asks most of the tracks (mu_t 1.0). The
#: stiff corner (c and phi 20 % above, K 20 % below) is the worst: without the controller's
#: deficit observer 4.3 / 6.3 cm (median / worst of these 8 seeds) from 8 s.
TRACTION = {"weaker": {"c": 56000.0, "phi": 0.536, "K": 0.012, "m": 3885.0},
            "stiffer": {"c": 84000.0, "phi": 0.804, "K": 0.008, "m": 3885.0}}


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("traction", TRACTION)
def test_the_papers_turn_holds_on_traction_the_loop_was_not_told(fmus, traction, seed, master):
    scenario = dataclasses.replace(PAPER, sensors={**PAPER.sensors, "seed": seed})
    data = S.simulate(fmus, scenario, plant_overrides={"mu_t": 1.0, **TRACTION[traction]}, master=master)
    assert data["failure"] is None, data["failure"]
    assert S.distance_from(scenario, data, 8.0) < 0.05
    pos, head = estimate_errors(data)
    assert pos < 0.02 and np.degrees(head) < 0.5


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("traction", TRACTION)
def test_the_deficit_observer_makes_up_the_traction_the_model_does_not_have(fmus, traction, master):
    # perfect state feedback, the controller told the lateral friction: what is left is the
    # traction law's and the mass's mismatch (0.66 and 3.67 cm from 8 s with the observer off)
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    plant = {"mu_t": 1.0, **TRACTION[traction]}
    record = {"controller": ["yaw_accel_deficit"]}
    on, off = (S.simulate(fmus, scenario, plant_overrides=plant, master=master, record_more=record,
                          controller_overrides={"mu_t": 1.0, "observe_deficit": observe})
               for observe in (True, False))
    d_on, d_off = (S.distance_from(scenario, data, 8.0) for data in (on, off))
    assert d_on < 0.005 and d_off > 2.5 * d_on, (d_on, d_off)
    # what it makes up is steady on the circle, and nothing while off
    deficit = on["controller.yaw_accel_deficit"][on["time"] >= 8.0]
    assert np.all(np.abs(deficit) > 0.0) and np.ptp(deficit) < 0.2 * np.abs(deficit).min(), deficit
    assert np.all(off["controller.yaw_accel_deficit"] == 0.0)


WAYPOINTS = S.SCENARIOS["D_estimated_waypoints_noisy"]

#: (loop, plant mu_t, seed, master, distance goal from t = 10 s, m). Tramming
#: and the waypoint path: their 2 cm on mu_t 0.6-1.0. Tramming over 8 seeds
#: and both masters; the waypoint path's runs take 90 s, so four seeds under
#: the ordered master and one under Jacobi (the masters give the
#: bit-identical three-unit loop, tests/test_estimator.py); on 0.6 the
#: ordered four are the runs not told of the test below, which holds them to
#: the same goals. Over 50 seeds per mu_t (`tracked-fmus study terrain`) one
#: seed's estimate strays 1.9 cm across the track and that run ends 2.0 cm
#: off: the distribution is the study's, the goal on these seeds the test's.
WAYPOINT_SEEDS = range(1000, 1004)
TRACKING = ([("tramming", mu_t, seed, master, 0.02) for mu_t in (0.6, 0.8, 1.0) for seed in SEEDS for master in MASTERS]
            + [("waypoints", mu_t, 1000, "jacobi", 0.02) for mu_t in (0.6, 0.7, 0.8, 1.0)]
            + [("waypoints", mu_t, seed, "ordered", 0.02) for mu_t in (0.7, 0.8, 1.0) for seed in WAYPOINT_SEEDS])


@pytest.mark.parametrize("loop, mu_t, seed, master, goal", TRACKING)
def test_tramming_and_the_waypoint_path_hold_on_ground_the_loop_was_not_told(fmus, loop, mu_t, seed, master, goal):
    scenario, data = run(fmus, {"tramming": TRAMMING, "waypoints": WAYPOINTS}[loop], mu_t, seed, master)
    assert S.distance_from(scenario, data, 10.0) < goal
    pos, head = estimate_errors(data)
    assert pos < 0.02 and np.degrees(head) < 0.5


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("mu_t_after", [0.74, 0.95])
def test_the_loop_follows_ground_that_changes_mid_turn(fmus, mu_t_after, seed, master):
    # the plant's mu_t steps from 0.80 at t = 8 s: back within 5 cm by 12 s
    changes = [(8.0, "plant", "mu_t", mu_t_after)]
    scenario, data = run(fmus, PAPER, 0.80, seed, master, t_end=14.0, changes=changes)
    assert S.distance_from(scenario, data, 12.0) < 0.05
    assert abs(at(data, "estimator.mu_t_est", 7.9) / 0.80 - 1.0) < 0.03
    assert abs(data["estimator.mu_t_est"][-1] / mu_t_after - 1.0) < 0.03


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("mu_t", [0.55, 0.60, 0.64])
def test_a_turn_the_ground_cannot_carry_is_slowed_not_lost(fmus, mu_t, seed, master):
    # v^2 / R = 6.4 m/s^2 > mu_t g: the reference's timing yields, its path does not
    scenario, data = run(fmus, PAPER, mu_t, seed, master)
    assert np.abs(data["plant.omega"]).max() < 2.0
    assert S.distance_from(scenario, data, 8.0) < 0.10
    limited = data["controller.speed_limited"][data["time"] >= 2.0]
    assert limited.all(), "speed_limited while the turn is slowed"
    # slowed to what the ground carries with its margin: (8 pace)^2 / 10 <= 0.9 mu_t g
    v_ref = data["controller.v_ref_t"][-1]
    assert v_ref**2 / 10.0 <= 0.9 * mu_t * 9.81 * 1.01
    assert v_ref < 8.0 and data["controller.t_ref"][-1] < data["time"][-1]


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("mu_t", [0.66, 0.70, 0.90, 0.96])
def test_perfect_state_feedback_learns_the_ground_from_the_fed_back_twist(fmus, mu_t, master):
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    data = S.simulate(fmus, scenario, plant_overrides={"mu_t": mu_t}, controller_overrides={"learn_mu_t": True},
                      master=master, record_more=RECORD)
    assert S.distance_from(scenario, data, 8.0) < 0.05
    assert abs(data["controller.mu_t_used"][-1] / mu_t - 1.0) < 0.03


def test_the_papers_turn_on_matched_ground_is_not_slowed(fmus):
    # the ground carries the reference: its own timing
    scenario, data = run(fmus, PAPER, 0.80, 1000, "ordered")
    assert not data["controller.speed_limited"].any()
    np.testing.assert_allclose(data["controller.t_ref"], data["time"], rtol=0, atol=1e-9)
    # and with perfect state feedback (mu_t the parameter, 0.9 mu_t g above a_lat_max): the run of
    # pace_to_ground off, bit for bit
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    on, off = (S.simulate(fmus, scenario, controller_overrides={"pace_to_ground": pace}, record_more=RECORD)
               for pace in (True, False))
    for name in on:
        if isinstance(on[name], np.ndarray) and name != "controller.v_allowed":
            np.testing.assert_array_equal(on[name], off[name], err_msg=name)


def test_an_unconnected_mu_t_est_leaves_the_parameter_bit_for_bit(fmus):
    # the controller's mu_t_est at its start value 0 and set to the parameter: the same run
    scenario = S.SCENARIOS["B_engineered_real_plant"]
    runs = [S.simulate(fmus, scenario, controller_overrides=c, record_more=RECORD)
            for c in ({}, {"mu_t_est": 0.8})]
    for name in runs[0]:
        if isinstance(runs[0][name], np.ndarray):
            np.testing.assert_array_equal(runs[0][name], runs[1][name], err_msg=name)
    assert (runs[0]["controller.mu_t_used"] == 0.8).all()


def test_an_estimator_told_the_ground_learns_nothing(fmus):
    # mu_t_prior_std = 0: mu_t is known, its state never moves
    data = S.simulate(fmus, PAPER, plant_overrides={"mu_t": 0.7}, estimator_overrides={"mu_t_prior_std": 0.0})
    assert (data["estimator.mu_t_est"] == 0.8).all() and (data["estimator.mu_t_std"] == 0.0).all()


@pytest.mark.parametrize("seed", WAYPOINT_SEEDS)
def test_on_the_least_friction_the_waypoint_path_loses_nothing_to_not_being_told(fmus, seed):
    # mu_t 0.6, the loop told the ground against the loop not told: what the
    # estimator has to learn costs the path nothing, within 10 %; and the loop
    # not told meets the goals of TRACKING above.
    _, unknown = run(fmus, WAYPOINTS, 0.6, seed, "ordered")
    pos, head = estimate_errors(unknown)
    assert pos < 0.02 and np.degrees(head) < 0.5
    scenario = dataclasses.replace(WAYPOINTS, sensors={**WAYPOINTS.sensors, "seed": seed},
                                   controller={**WAYPOINTS.controller, "mu_t": 0.6})
    told = S.simulate(fmus, scenario, plant_overrides={"mu_t": 0.6},
                      estimator_overrides={"mu_t": 0.6, "mu_t_prior_std": 0.0})
    told_cm, unknown_cm = (S.distance_from(scenario, d, 10.0) for d in (told, unknown))
    assert unknown_cm < 1.1 * told_cm + 1e-3, f"not told {unknown_cm:.4f} m, told {told_cm:.4f} m"
    assert unknown_cm < 0.02
