"""Ground that changes during a run: the plant's terrain parameters mu_t,
mu_l, c, phi and K are tunable (FMI 2.0: settable with fmi2SetReal between
steps), checked as at initialization, used from the next fmi2DoStep on, and
carried by the FMU state. The scenario driver schedules such changes at
given times under both masters.

Closed forms are from `paper` (Table 1), not read back from the FMU."""

import dataclasses
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

import paper
from tracked_fmus import scenarios as S
from tracked_fmus.cosim import MASTERS, FMICallException, Fmu, System

TERRAIN = {"mu_t", "mu_l", "c", "phi", "K"}
#: A coast on a straight line: no tractive force, both tracks sliding forward
#: faster than the Coulomb ramp (v_fric = 0.01 m/s), so each track's
#: resistance is mu_l W/2 (eq. 24) and m v' = -mu_l W: v' = -mu_l g.
COAST = {"actuation": 1, "v0": 10.0}
H = 1e-3
OUTPUTS = ["x", "y", "theta", "v", "v_lat", "omega", "R_l", "R_r", "F_y", "M_z", "F_l", "sigma_l",
           "acc1_x", "acc1_y", "enc_l", "gps_x"]


def variabilities(fmu_file):
    with zipfile.ZipFile(fmu_file) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {sv.get("name"): (sv.get("causality", "local"), sv.get("variability", "continuous"))
            for sv in root.find("ModelVariables")}


def coasting(plant_fmu, name="coast"):
    fmu = Fmu(plant_fmu, instance_name=name)
    fmu.initialize(**COAST)
    fmu.set(F_l_cmd=0.0, F_r_cmd=0.0)
    return fmu


def steps(fmu, n, schedule=()):
    """`n` steps of H; `schedule` = [(t, name, value)] set at the first point
    t_k >= t. Returns the outputs at every point after a step, a 2-D array."""
    rows = []
    pending = sorted(schedule, key=lambda c: c[0])
    for _ in range(n):
        while pending and fmu.time >= pending[0][0] - 1e-6 * H:
            _, name, value = pending.pop(0)
            fmu.set(**{name: value})
        fmu.step(H)
        rows.append(fmu.get(*OUTPUTS))
    return np.array(rows)


def test_exactly_the_five_terrain_parameters_are_tunable(fmus):
    plant = variabilities(fmus / "TrackedVehiclePlant.fmu")
    tunable = {name for name, (_, variability) in plant.items() if variability == "tunable"}
    assert tunable == TERRAIN
    assert all(plant[name][0] == "parameter" for name in TERRAIN)
    # the controller's and the estimator's models of the terrain stay fixed
    for other in ("TrackedVehicleController", "TrackedVehicleEstimator"):
        assert not [n for n, (_, v) in variabilities(fmus / f"{other}.fmu").items() if v == "tunable"], other


def test_a_new_mu_l_changes_the_resistance_and_the_deceleration_as_coulomb_predicts(plant_fmu):
    fmu = coasting(plant_fmu)
    try:
        before = steps(fmu, 200)
        assert fmu.get("R_l") == pytest.approx(paper.MU_L * paper.W / 2, rel=1e-12)
        mu_new = 0.25
        fmu.set(mu_l=mu_new)
        assert fmu.get("mu_l") == mu_new
        # at the same communication point the resistance outputs already follow the new ground ...
        assert fmu.get("R_l") == pytest.approx(mu_new * paper.W / 2, rel=1e-12)
        assert fmu.get("R_r") == pytest.approx(mu_new * paper.W / 2, rel=1e-12)
        v_change = fmu.get("v")
        after = steps(fmu, 200)
    finally:
        fmu.free()
    v = OUTPUTS.index("v")
    # ... and the deceleration follows from the next step on: v' = -mu_l g, closed form, on both sides
    decel_before = -(before[-1, v] - before[99, v]) / (100 * H)
    decel_after = -(after[-1, v] - v_change) / (200 * H)
    assert decel_before == pytest.approx(paper.MU_L * paper.G, rel=1e-6)
    assert decel_after == pytest.approx(mu_new * paper.G, rel=1e-6)
    assert after[0, v] == pytest.approx(v_change - mu_new * paper.G * H, rel=1e-9)
    r_l = OUTPUTS.index("R_l")
    np.testing.assert_allclose(after[:, r_l], mu_new * paper.W / 2, rtol=1e-12)
    # still straight: no yaw, no side slip
    assert np.abs(after[:, OUTPUTS.index("omega")]).max() < 1e-12
    assert np.abs(after[:, OUTPUTS.index("v_lat")]).max() < 1e-12


def test_a_new_mu_t_changes_the_lateral_friction_of_a_turn(plant_fmu):
    """A spin in place (v = 0, ICR at C): the footprint friction moment about
    C is Wong's mu_t W l / 4 against the rotation (eq. 27): it follows mu_t at
    once."""
    fmu = Fmu(plant_fmu, instance_name="turn")
    fmu.initialize(actuation=1, omega0=0.5)
    fmu.set(F_l_cmd=0.0, F_r_cmd=0.0)
    try:
        m_old = fmu.get("M_z")
        fmu.set(mu_t=0.4)
        m_new = fmu.get("M_z")
    finally:
        fmu.free()
    # Wong's moment but for the Coulomb ramp's few millimetres at C; the line load, so the moment, is
    # proportional to mu_t
    assert m_old == pytest.approx(-paper.MU_T * paper.W * paper.L / 4, rel=1e-4)
    assert m_new / m_old == pytest.approx(0.4 / paper.MU_T, rel=1e-12)


@pytest.mark.parametrize("name, value", [("mu_l", 10.5), ("mu_t", -0.1), ("c", 2e7), ("phi", 1.6), ("K", 0.0)])
def test_a_value_out_of_range_mid_run_is_refused_and_changes_nothing(plant_fmu, name, value):
    reference = coasting(plant_fmu, "reference")
    fmu = coasting(plant_fmu, "refused")
    try:
        expected = steps(reference, 100)
        steps(fmu, 50)
        outputs = fmu.get(*OUTPUTS)
        old = fmu.get(name)
        fmu.messages.clear()
        with pytest.raises(FMICallException) as e:
            fmu.set(**{name: value})
        assert e.value.status == 3  # fmi2Error
        (message,) = fmu.errors()
        assert f"'{name}'" in message and "outside its allowed range" in message, message
        assert fmu.get(*OUTPUTS) == outputs
        assert fmu.get(name) == old
        # the run goes on as if the call had not been made, bit for bit
        np.testing.assert_array_equal(steps(fmu, 50), expected[50:])
    finally:
        reference.free()
        fmu.free()


@pytest.mark.parametrize("name", ["m", "g", "v_fric", "rtol"])
def test_a_fixed_parameter_stays_refused_after_initialization(plant_fmu, name):
    fmu = coasting(plant_fmu)
    try:
        with pytest.raises(FMICallException):
            fmu.set(**{name: fmu.get(name)})
        assert "fixed parameter" in fmu.errors()[-1]
    finally:
        fmu.free()


SCHEDULE = [(0.1, "mu_l", 0.3), (0.1, "K", 0.05), (0.2, "mu_t", 0.5), (0.2, "phi", 0.4), (0.25, "c", 50000.0)]


def test_the_fmu_state_carries_the_terrain_in_force(plant_fmu):
    reference = coasting(plant_fmu, "reference")
    fmu = coasting(plant_fmu, "split")
    try:
        expected = steps(reference, 300, SCHEDULE)
        head = steps(fmu, 50, SCHEDULE)
        state = fmu.slave.getFMUstate()
        t_split = fmu.time
        steps(fmu, 200, SCHEDULE)  # the ground changes, then the state goes back before it did
        assert fmu.get("mu_l") == 0.3
        fmu.slave.setFMUstate(state)
        fmu.time = t_split
        assert fmu.get("mu_l", "K", "mu_t", "phi", "c") == [paper.MU_L, paper.K, paper.MU_T, paper.PHI, paper.C]
        np.testing.assert_array_equal(np.vstack([head, steps(fmu, 250, SCHEDULE)]), expected)
        # a serialized state taken after a change restores the new ground into a fresh instance
        fmu.slave.setFMUstate(state)
        fmu.time = t_split
        steps(fmu, 100, SCHEDULE)
        data = fmu.slave.serializeFMUstate(after := fmu.slave.getFMUstate())
        fmu.slave.freeFMUstate(after)
        fresh = Fmu(plant_fmu, instance_name="fresh")
        try:
            fresh.initialize()
            restored = fresh.slave.deSerializeFMUstate(data)
            fresh.slave.setFMUstate(restored)
            fresh.slave.freeFMUstate(restored)
            fresh.time = 0.15
            assert fresh.get("mu_l", "K", "mu_t") == [0.3, 0.05, paper.MU_T]
            np.testing.assert_array_equal(steps(fresh, 150, SCHEDULE), expected[150:])
        finally:
            fresh.free()
        fmu.slave.freeFMUstate(state)
    finally:
        reference.free()
        fmu.free()


def test_setting_the_value_in_force_changes_nothing(plant_fmu):
    reference = coasting(plant_fmu, "reference")
    fmu = coasting(plant_fmu, "same")
    try:
        expected = steps(reference, 100)
        same = [(0.05, name, getattr(paper, name.upper())) for name in TERRAIN]
        np.testing.assert_array_equal(steps(fmu, 100, same), expected)
    finally:
        reference.free()
        fmu.free()


# -- scheduled changes in the scenario driver ---------------------------------


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_a_scheduled_change_applies_at_the_first_point_at_or_after_its_time(fmus, master):
    base = dataclasses.replace(S.SCENARIOS["C_tramming_circle"], t_end=1.0)
    changed = dataclasses.replace(base, changes=[(0.4995, "plant", "mu_l", 0.3)])
    more = {"plant": ["R_l", "R_r", "mu_l"]}
    a = S.simulate(fmus, base, master=master, record_more=more)
    b = S.simulate(fmus, changed, master=master, record_more=more)
    t = a["time"]
    k = int(np.argmax(t >= 0.4995))  # the point t = 0.5 s
    assert t[k] == pytest.approx(0.5)
    for key in a:
        if key not in ("failure", "time"):
            np.testing.assert_array_equal(a[key][:k], b[key][:k], err_msg=key)
    np.testing.assert_array_equal(b["plant.mu_l"][k:], 0.3)
    np.testing.assert_array_equal(b["plant.mu_l"][:k], paper.MU_L)
    # the tracks move forward faster than the Coulomb ramp: R = mu_l W/2 each, from that point on
    np.testing.assert_allclose(b["plant.R_l"][k:], 0.3 * paper.W / 2, rtol=1e-12)
    np.testing.assert_allclose(a["plant.R_l"][k:], paper.MU_L * paper.W / 2, rtol=1e-12)
    assert not np.array_equal(a["plant.v"][k + 1:], b["plant.v"][k + 1:])
    assert b["failure"] is None


def test_both_masters_apply_a_change_at_the_same_point(fmus):
    scenario = dataclasses.replace(S.SCENARIOS["C_tramming_circle"], t_end=0.6,
                                   changes=[(0.3, "plant", "mu_t", 0.6)])
    runs = {m: S.simulate(fmus, scenario, master=m, record_more={"plant": ["mu_t", "M_z"]}) for m in MASTERS}
    for data in runs.values():
        k = int(np.argmax(data["time"] >= 0.3 - 1e-9))
        assert data["plant.mu_t"][k - 1] == paper.MU_T and np.all(data["plant.mu_t"][k:] == 0.6)


def test_a_change_of_an_unknown_unit_or_variable_is_refused_before_the_run(fmus):
    for bad, why in [((0.1, "tractor", "mu_l", 0.3), "tractor"), ((0.1, "plant", "mu_x", 0.3), "mu_x")]:
        system, record = S.build(fmus, S.SCENARIOS["C_tramming_circle"])
        try:
            system.initialize()
            with pytest.raises(ValueError, match=why):
                system.run(0.01, 1e-3, record, changes=[bad])
        finally:
            system.free()


def test_a_refused_change_fails_the_run_with_the_fmus_message(fmus):
    scenario = dataclasses.replace(S.SCENARIOS["C_tramming_circle"], t_end=0.2,
                                   changes=[(0.1, "plant", "m", 4000.0)])
    with pytest.raises(FMICallException) as e:
        S.simulate(fmus, scenario)
    assert e.value.instance == "plant"


def test_system_changes_work_on_instances_without_scenarios(plant_fmu):
    fmu = Fmu(plant_fmu, instance_name="alone")
    fmu.setup(**COAST)
    system = System({"plant": fmu}, [])
    try:
        system.initialize()
        fmu.set(F_l_cmd=0.0, F_r_cmd=0.0)
        data = system.run(0.01, H, {"plant": ["R_l", "v"]}, changes=[(0.005, "plant", "mu_l", 0.0)])
    finally:
        system.free()
    np.testing.assert_allclose(data["plant.R_l"][:5], paper.MU_L * paper.W / 2, rtol=1e-12)
    np.testing.assert_array_equal(data["plant.R_l"][5:], 0.0)
    # no resistance, no force: the speed holds from the change on
    assert np.all(data["plant.v"][5:] == data["plant.v"][5])


@pytest.mark.parametrize("master", MASTERS)
def test_a_wandering_parameter_is_the_scenarios_value_plus_the_walk(fmus, master):
    # the scenario's own step of mu_t at 0.25 s stays; the walk, steps every 0.1 s, rides on it
    base = dataclasses.replace(S.SCENARIOS["C_tramming_circle"], t_end=0.6, changes=[(0.25, "plant", "mu_t", 0.7),
                                                                                       (0.3, "plant", "mu_l", 0.5)])
    rate = 0.05
    wandering = S.wander(base, "plant", "mu_t", rate, 7, period=0.1, start=paper.MU_T)
    walk = np.cumsum(np.random.default_rng(7).normal(0.0, rate * np.sqrt(0.1), 5))
    expected = [(0.1, paper.MU_T + walk[0]), (0.2, paper.MU_T + walk[1]), (0.25, 0.7 + walk[1]),
                (0.3, 0.7 + walk[2]), (0.4, 0.7 + walk[3]), (0.5, 0.7 + walk[4])]
    mu_t = [(t, v) for t, unit, name, v in wandering.changes if (unit, name) == ("plant", "mu_t")]
    assert [t for t, _ in mu_t] == pytest.approx([t for t, _ in expected], abs=1e-12)
    assert [v for _, v in mu_t] == pytest.approx([v for _, v in expected], rel=1e-15)
    assert (0.3, "plant", "mu_l", 0.5) in wandering.changes, "the other parameters' changes stay"
    # the plant drives on it: its mu_t at every point is the last value due by then
    data = S.simulate(fmus, wandering, master=master, record_more={"plant": ["mu_t", "mu_l"]})
    t = data["time"]
    truth = np.full(t.shape, paper.MU_T)
    for when, value in expected:
        truth[t >= when - 1e-9] = value
    np.testing.assert_array_equal(data["plant.mu_t"], truth)
    np.testing.assert_array_equal(S.plant_mu_t(wandering, t), truth)
    assert data["plant.mu_l"][-1] == 0.5 and data["failure"] is None
    # without a walk it is the scenario as it was
    still = S.wander(base, "plant", "mu_t", 0.0, 7, period=0.1, start=paper.MU_T)
    assert sorted(set(S.plant_mu_t(still, t))) == [0.7, paper.MU_T]


def test_a_wander_needs_a_start_and_a_rate_and_period_it_can_use():
    scenario = S.SCENARIOS["C_tramming_circle"]
    with pytest.raises(ValueError, match="plant.mu_l has no value"):
        S.wander(scenario, "plant", "mu_l", 0.01, 1)
    for rate, period, what in [(-0.01, 0.1, "rate_std"), (np.inf, 0.1, "rate_std"), (0.01, -0.1, "period"),
                               (0.01, np.nan, "period")]:
        with pytest.raises(ValueError, match=what):
            S.wander(scenario, "plant", "mu_l", rate, 1, period=period, start=0.6)
