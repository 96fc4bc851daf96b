"""The plant FMU against physics: closed forms, symmetry, step-size
independence, FMU-state round trips, many instances. Everything here goes
through fmpy's low-level API on the packaged .fmu."""

import math

import numpy as np
import pytest

import paper
from tracked_fmus.cosim import Fmu, run

STATE = ["x", "y", "theta", "v", "v_lat", "omega"]
TURN = {"omega_l_cmd": 16.88, "omega_r_cmd": 15.12}  # about 8 m/s on a 10 m circle


def make(plant_fmu, name="plant", **parameters):
    fmu = Fmu(plant_fmu, instance_name=name)
    fmu.initialize(**parameters)
    return fmu


def settle(plant_fmu, commands, t_end, h=1e-3, outputs=STATE, **parameters):
    fmu = make(plant_fmu, **parameters)
    fmu.set(**commands)
    result = run(fmu, t_end, h, outputs)
    fmu.free()
    return result


def test_straight_run_settles_where_traction_equals_resistance(plant_fmu):
    w = 16.0
    r = settle(plant_fmu, {"omega_l_cmd": w, "omega_r_cmd": w}, 5.0, outputs=STATE + ["sigma_l", "F_l", "R_l"])
    s_star = paper.straight_run_slip()
    v_expected = paper.R * w * (1.0 - s_star)
    assert r["v"][-1] == pytest.approx(v_expected, rel=1e-6)
    assert r["sigma_l"][-1] == pytest.approx(s_star, rel=1e-4)
    assert r["F_l"][-1] == pytest.approx(paper.MU_L * paper.W / 2, rel=1e-6)
    assert abs(r["y"][-1]) < 1e-9 and abs(r["theta"][-1]) < 1e-12 and abs(r["omega"][-1]) < 1e-12
    # The speed rises monotonically to its plateau from rest.
    assert np.all(np.diff(r["v"]) >= -1e-9)


def test_spin_in_place_needs_wong_moment_plus_resistance_moment(plant_fmu):
    r = settle(plant_fmu, {"omega_l_cmd": 4.0, "omega_r_cmd": -4.0}, 5.0, outputs=STATE + ["F_l", "F_r", "u_icr"])
    moment = (r["F_l"][-1] - r["F_r"][-1]) * paper.B / 2
    assert moment == pytest.approx(paper.wong_spin_moment(), rel=1e-3)
    assert r["omega"][-1] > 0.5, "left forward, right backward: counter-clockwise"
    assert abs(r["v"][-1]) < 1e-9 and abs(r["v_lat"][-1]) < 1e-9
    assert abs(r["u_icr"][-1]) < 1e-6
    assert math.hypot(r["x"][-1], r["y"][-1]) < 1e-8


def test_steady_turn_icr_offset_and_slip_angle(plant_fmu):
    r = settle(plant_fmu, TURN, 10.0, outputs=STATE + ["u_icr", "alpha", "F_y"])
    v, v_lat, omega = r["v"][-1], r["v_lat"][-1], r["omega"][-1]
    assert 7.0 < v < 9.0 and 0.6 < omega < 1.0, (v, omega)
    # Settled: the last second is constant.
    assert np.ptp(r["omega"][-1000:]) < 1e-6
    u_expected = v * abs(omega) * paper.L / (2 * paper.MU_T * paper.G)
    assert r["u_icr"][-1] == pytest.approx(u_expected, rel=1e-3)
    assert 0 < r["u_icr"][-1] < paper.L / 2, "the ICR lies ahead of C, within the footprint"
    assert v_lat < 0, "C slides outwards (to the right of a left turn)"
    assert r["alpha"][-1] == pytest.approx(math.atan(v_lat / v), rel=1e-9)
    assert r["F_y"][-1] == pytest.approx(paper.M * omega * v, rel=1e-4)


def test_at_rest_with_zero_commands_stays_exactly_at_rest(plant_fmu):
    r = settle(plant_fmu, {"omega_l_cmd": 0.0, "omega_r_cmd": 0.0}, 10.0, h=1e-2)
    for name in STATE:
        assert np.all(r[name] == 0.0), name


def test_mirrored_commands_mirror_the_trajectory(plant_fmu):
    a = settle(plant_fmu, TURN, 3.0)
    b = settle(plant_fmu, {"omega_l_cmd": TURN["omega_r_cmd"], "omega_r_cmd": TURN["omega_l_cmd"]}, 3.0)
    # Equal to the integrator tolerance (its finite-difference Jacobian is not
    # mirror-symmetric); a sign error would differ by metres.
    np.testing.assert_allclose(b["x"], a["x"], rtol=1e-6, atol=1e-6)
    for name in ["y", "theta", "v_lat", "omega"]:
        np.testing.assert_allclose(b[name], -a[name], rtol=1e-6, atol=1e-6)


def test_sign_convention_left_faster_turns_counter_clockwise(plant_fmu):
    r = settle(plant_fmu, {"omega_l_cmd": 6.0, "omega_r_cmd": 4.0}, 2.0)
    assert r["omega"][-1] > 0 and r["theta"][-1] > 0 and r["y"][-1] > 0


def test_ideal_loop_forces_act_as_commanded(plant_fmu):
    fmu = make(plant_fmu, actuation=1, v0=2.0)
    fmu.set(F_l_cmd=30000.0, F_r_cmd=30000.0)
    assert fmu.get("F_l") == 30000.0
    v0 = fmu.get("v")
    fmu.step(1e-3)
    accel = (fmu.get("v") - v0) / 1e-3
    expected = (2 * 30000.0 - paper.MU_L * paper.W) / paper.M
    assert accel == pytest.approx(expected, rel=1e-6)
    fmu.free()


@pytest.mark.parametrize(
    "commands, params",
    [
        ({"omega_l_cmd": 16.0, "omega_r_cmd": 16.0}, {}),
        (TURN, {}),
        ({"omega_l_cmd": 4.0, "omega_r_cmd": -4.0}, {}),
        ({"F_l_cmd": 40000.0, "F_r_cmd": 25000.0}, {"actuation": 1}),
    ],
    ids=["straight", "turn", "spin", "forces"],
)
def test_results_do_not_depend_on_the_communication_step(plant_fmu, commands, params):
    finals = {}
    for h in [1e-4, 1e-3, 1e-2]:
        fmu = make(plant_fmu, **params)
        fmu.set(**commands)
        for _ in range(int(round(2.0 / h))):
            fmu.step(h)
        finals[h] = np.array(fmu.get(*STATE))
        fmu.free()
    ref = finals[1e-4]
    scale = np.array([max(abs(ref[0]), abs(ref[1]), 1.0)] * 2 + [max(abs(ref[2]), 1.0)] + [max(abs(ref[3]), abs(ref[4]), 1.0)] * 2 + [max(abs(ref[5]), 1.0)])
    for h, state in finals.items():
        np.testing.assert_array_less(np.abs(state - ref) / scale, 1e-6, err_msg=f"h = {h}")


def commands_at(t):
    """Varying commands, so that a restored run that ignored them would show."""
    return {"omega_l_cmd": 12.0 + 3.0 * math.sin(2.0 * t), "omega_r_cmd": 12.0 - 3.0 * math.cos(1.5 * t)}


def drive(fmu, t_end, h=1e-3):
    while fmu.time < t_end - h / 2:
        fmu.set(**commands_at(fmu.time))
        fmu.step(h)
    return np.array(fmu.get(*STATE))


@pytest.fixture(scope="module")
def unsplit_run(plant_fmu):
    """The state at t = 2 s of a run with varying commands, never interrupted."""
    reference = make(plant_fmu, name="reference")
    expected = drive(reference, 2.0)
    reference.free()
    return expected


def test_get_and_set_fmu_state_continue_identically(plant_fmu, unsplit_run):
    expected = unsplit_run
    fmu = make(plant_fmu, name="split")
    drive(fmu, 1.0)
    state = fmu.slave.getFMUstate()
    t_split = fmu.time
    drive(fmu, 1.5)  # wander off, then come back
    fmu.slave.setFMUstate(state)
    fmu.time = t_split
    np.testing.assert_array_equal(drive(fmu, 2.0), expected)
    fmu.slave.freeFMUstate(state)
    fmu.free()


def test_serialized_state_restores_into_a_fresh_instance(plant_fmu, unsplit_run):
    expected = unsplit_run
    first = make(plant_fmu, name="first")
    drive(first, 1.0)
    state = first.slave.getFMUstate()
    data = first.slave.serializeFMUstate(state)
    first.slave.freeFMUstate(state)
    t_split = first.time
    first.free()  # the writer is gone before the reader exists

    second = Fmu(plant_fmu, instance_name="second")
    second.slave.setupExperiment(startTime=0.0)
    second.slave.enterInitializationMode()
    second.slave.exitInitializationMode()
    restored = second.slave.deSerializeFMUstate(data)
    second.slave.setFMUstate(restored)
    second.slave.freeFMUstate(restored)
    second.time = t_split
    np.testing.assert_array_equal(drive(second, 2.0), expected)
    second.free()


def test_two_instances_with_different_parameters_are_independent(plant_fmu):
    params_a = {}
    params_b = {"m": 5200.0, "mu_t": 0.5, "I": 9000.0}

    def alone(params):
        fmu = make(plant_fmu, **params)
        out = drive(fmu, 1.0)
        fmu.free()
        return out

    a, b = make(plant_fmu, name="a", **params_a), make(plant_fmu, name="b", **params_b)
    h = 1e-3
    while a.time < 1.0 - h / 2:
        for fmu in (a, b):
            fmu.set(**commands_at(fmu.time))
            fmu.step(h)
    together = np.array(a.get(*STATE)), np.array(b.get(*STATE))
    a.free()
    b.free()
    np.testing.assert_array_equal(together[0], alone(params_a))
    np.testing.assert_array_equal(together[1], alone(params_b))
    assert not np.allclose(together[0], together[1]), "different parameters, different motion"
