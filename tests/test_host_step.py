"""The controller and the estimator at the communication step the host
chooses. The controller knows the steps it is designed for (output `h_max`),
says once when a step beyond them is taken (fmi2Warning, the output
`step_beyond_design`), and beyond them its commands stay finite, within
their limits and rate-limited: no NaN, no flip between the sprocket limits
from one step to the next. The estimator extrapolates its estimate to the
step's end at steps up to its `h_design` (2 ms); beyond, its estimate stands
for the step's start (output `state_age`), and the controller carries it
over that age: the noisy three-unit loop holds its goals at 5-20 ms (the
paper's turn) and up to 50 ms (tramming)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tracked_fmus import scenarios as S
from tracked_fmus.cosim import Fmu

OK, WARNING = 0, 1
PAPER, TRAMMING, WAYPOINTS = "B_engineered_real_plant", "C_tramming_circle", "C_tramming_waypoints"
OMEGA_SPROCKET_MAX = 40.0
#: The design steps `largest_design_step` gives: S / max(S k_p, k_x/2), S = 1 - v|omega|/(mu_t g),
#: with k_p = 36, k_x = 12, mu_t = 0.8: 1/k_p = 27.8 ms for the paper's turn (8 m/s at 0.8 rad/s),
#: tramming (1 m/s at 0.1 rad/s) and the waypoint path alike (before the step schedule: S/k_p,
#: 5.1 ms, 27 ms and 26 ms).
H_MAX = {name: (2.77e-2, 2.78e-2) for name in (PAPER, TRAMMING, WAYPOINTS)}
#: Perfect state feedback within the design step: the paper's turn from t = 5 s (docs/host-step.md), m.
PAPER_GOAL = 0.05


def run(fmus, name, h, master="ordered", t_end=None, unit="controller", more=None):
    """The scenario at communication step h: (data, statuses of `unit`'s
    fmi2DoStep calls, `unit`'s log messages); `more`: the variables of that
    unit recorded besides the scenario's (default: the controller's design
    step outputs)."""
    base = S.SCENARIOS[name]
    sc = dataclasses.replace(base, h=h, t_end=t_end or base.t_end)
    return run_scenario(fmus, sc, master, unit, more)


def run_scenario(fmus, sc, master="ordered", unit="controller", more=None):
    """`run` of the scenario `sc` as given."""
    system, record = S.build(fmus, sc, master=master)
    statuses = []

    def replace(function, c_name, instance):
        if c_name != "fmi2DoStep" or instance != unit:
            return function

        def do_step(*args):
            status = function(*args)
            statuses.append(status)
            return status

        return do_step

    try:
        system.instrument(replace)
        system.initialize()
        record[unit] = record[unit] + (more or ["h_max", "step_beyond_design", "speed_limited"])
        data = system.run(sc.t_end, sc.h, record)
        data["failure"] = system.failure
        return data, statuses, list(system.fmus[unit].messages)
    finally:
        system.free()


def warnings_of(messages):
    return [m.message for m in messages if m.status == WARNING]


@pytest.mark.parametrize("name", [PAPER, TRAMMING, WAYPOINTS])
def test_at_the_design_step_no_warning_and_h_max_as_derived(fmus, name):
    data, statuses, messages = run(fmus, name, 1e-3, t_end=2.0)
    assert data["failure"] is None
    assert set(statuses) == {OK}
    assert warnings_of(messages) == []
    lo, hi = H_MAX[name]
    h_max = data["controller.h_max"]
    assert np.all((h_max >= lo) & (h_max <= hi)), (h_max.min(), h_max.max())
    assert not data["controller.step_beyond_design"].any()


@pytest.mark.parametrize("h", [1e-2, 2e-2])
def test_the_papers_turn_at_a_10_and_20_ms_step_holds_its_path_without_a_warning(fmus, h):
    """The step schedule of the velocity gain (docs/host-step.md): 16 cm and 1.2 m off before it."""
    data, statuses, messages = run(fmus, PAPER, h)
    assert data["failure"] is None
    assert set(statuses) == {OK} and warnings_of(messages) == []
    assert not data["controller.step_beyond_design"].any()
    sc = dataclasses.replace(S.SCENARIOS[PAPER], h=h)
    distance, _ = S.path_errors(sc, data, S.path_points(sc, data["time"], 5.0))
    assert distance.max() < PAPER_GOAL, distance.max()


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_a_step_beyond_the_design_warns_exactly_once_naming_the_step(fmus, master):
    data, statuses, messages = run(fmus, PAPER, 5e-2, master=master, t_end=1.0)
    assert data["failure"] is None
    assert statuses[0] == WARNING and set(statuses[1:]) == {OK}, statuses[:5]
    (warning,) = warnings_of(messages)
    assert "communicationStepSize 0.05 s" in warning and "h_max = 0.0277" in warning, warning
    assert "degrade" in warning
    flag = data["controller.step_beyond_design"]
    assert flag[0] == 0 and np.all(flag[1:] == 1)


def beyond(c: Fmu) -> bool:
    return bool(c.slave.getBoolean([c.vr("step_beyond_design")])[0])


def test_the_warning_is_said_once_per_instance_across_fmu_states(controller_fmu):
    """A state saved before the warning and restored after it brings back
    the flag as it was then: the restored run warns again (as the original
    did at that point), a state saved after it does not."""
    c = Fmu(controller_fmu, instance_name="controller")
    try:
        c.initialize()
        before = c.slave.getFMUState()
        c.step(1e-3)
        assert warnings_of(c.messages) == []
        c.step(0.05)
        assert len(warnings_of(c.messages)) == 1
        after = c.slave.getFMUState()
        c.step(0.05)
        assert len(warnings_of(c.messages)) == 1
        c.slave.setFMUState(after)
        c.time = 1e-3 + 0.05
        c.step(0.05)
        assert len(warnings_of(c.messages)) == 1
        assert beyond(c)
        c.slave.setFMUState(before)
        c.time = 0.0
        assert not beyond(c)
        c.step(0.05)
        assert len(warnings_of(c.messages)) == 2
        c.slave.freeFMUState(before)
        c.slave.freeFMUState(after)
    finally:
        c.free()


def sign_flips(w):
    """Steps from one sprocket limit's neighbourhood to the other's: a change
    of more than the sprocket limit (40 rad/s) from one step to the next."""
    return int(np.sum(np.abs(np.diff(w)) > OMEGA_SPROCKET_MAX))


@pytest.mark.parametrize("name, h", [(PAPER, 0.05), (TRAMMING, 0.05), (WAYPOINTS, 0.05)])
@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_beyond_the_design_the_commands_stay_finite_bounded_and_do_not_chatter(fmus, name, h, master):
    """Over each scenario's own run (the paper's turn 10 s, tramming 20 s and 90 s; the paper's turn
    at 100 ms is in fmu-controller/tests/host_step.rs, where its changes reach 33 rad/s). Criterion:
    no step changes a sprocket command by more than half the sprocket limit (20 rad/s; the
    flip this guards against went from +40 to -40 rad/s at every step)."""
    data, statuses, messages = run(fmus, name, h, master=master)
    assert data["failure"] is None, data["failure"]
    assert statuses.count(WARNING) == 1 and statuses[0] == WARNING and set(statuses) == {OK, WARNING}
    for side in "lr":
        w, f = data[f"controller.omega_{side}_cmd"], data[f"controller.F_{side}_cmd"]
        assert np.all(np.isfinite(w)) and np.all(np.isfinite(f))
        assert np.abs(w).max() <= OMEGA_SPROCKET_MAX
        # no flip across the range: every step's change within half the sprocket limit
        assert sign_flips(w) == 0
        assert np.abs(np.diff(w)).max() < OMEGA_SPROCKET_MAX / 2, np.abs(np.diff(w)).max()
    if name != PAPER:
        # tramming beyond its design step still follows its path (the paper's turn does not:
        # metres off at 50 ms, which is what the warning says to expect)
        sc = dataclasses.replace(S.SCENARIOS[name], h=h)
        idx = S.path_points(sc, data["time"], 10.0)
        distance, _ = S.path_errors(sc, data, idx)
        assert distance.max() < 0.05, distance.max()


# The estimator in the loop: up to its h_design (2 ms) its estimate is extrapolated to
# the step's end; beyond, it is the posterior at the step's start, its output
# state_age says so, and the controller carries it over that age (docs/host-step.md).

ESTIMATED_PAPER = "D_estimated_paper_exact"


def run_estimated(fmus, name, h, master="ordered", t_end=None, seed=None):
    """The three-unit loop at communication step h (the plant's noise seed
    `seed` if given): (scenario, data, the estimator's fmi2DoStep statuses,
    the estimator's log messages)."""
    base = S.SCENARIOS[name]
    sensors = base.sensors if seed is None else {**base.sensors, "seed": seed}
    sc = dataclasses.replace(base, h=h, t_end=t_end or base.t_end, sensors=sensors)
    data, statuses, messages = run_scenario(fmus, sc, master, unit="estimator",
                                            more=["step_beyond_design", "state_age"])
    return sc, data, statuses, messages


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_the_estimated_papers_turn_holds_its_path_at_steps_up_to_h_design_without_a_warning(fmus, master):
    sc, data, statuses, messages = run_estimated(fmus, ESTIMATED_PAPER, 2e-3, master=master)
    assert data["failure"] is None and set(statuses) == {OK} and warnings_of(messages) == []
    assert not data["estimator.step_beyond_design"].any()
    assert np.all(data["estimator.state_age"] == 0.0)
    distance, _ = S.path_errors(sc, data, S.path_points(sc, data["time"], 5.0))
    assert distance.max() < PAPER_GOAL, distance.max()


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_beyond_h_design_the_estimate_stands_for_the_steps_start_and_says_so(fmus, master):
    """At 10 ms with exact sensors: state_age is the step after every step (0 before the first),
    and the estimate is the plant's state of the step's start (within 2 mm), not of its end
    (8 m/s moves C 8 cm in a step). Nothing is wrong, so nothing is warned."""
    h = 1e-2
    sc, data, statuses, messages = run_estimated(fmus, ESTIMATED_PAPER, h, master=master, t_end=8.0)
    assert data["failure"] is None and set(statuses) == {OK} and warnings_of(messages) == []
    age = data["estimator.state_age"]
    assert age[0] == 0.0 and np.all(age[1:] == h)
    flag = data["estimator.step_beyond_design"]
    assert flag[0] == 0 and np.all(flag[1:] == 1)
    later = data["time"] >= 5.0
    start = np.hypot(data["estimator.x"][1:] - data["plant.x"][:-1], data["estimator.y"][1:] - data["plant.y"][:-1])
    end = np.hypot(data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"])
    assert start[later[1:]].max() < 2e-3, start[later[1:]].max()
    assert end[later].min() > 5e-2, end[later].min()


#: The noisy three-unit loop at the host's step: (scenario, step, distance from, goal), the goals
#: of docs/host-step.md (the paper's turn within 5 cm from 5 s at 5-20 ms; tramming within 2 cm
#: from 10 s at up to 50 ms).
NOISY_STEPS = [
    ("D_estimated_paper_noisy", 5e-3, 5.0, 0.05),
    ("D_estimated_paper_noisy", 1e-2, 5.0, 0.05),
    ("D_estimated_paper_noisy", 2e-2, 5.0, 0.05),
    ("D_estimated_tramming_noisy", 2e-2, 10.0, 0.02),
    ("D_estimated_tramming_noisy", 5e-2, 10.0, 0.02),
]


@pytest.mark.parametrize("seed", range(1, 9))
@pytest.mark.parametrize("name, h, t_from, goal", NOISY_STEPS)
@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_the_noisy_three_unit_loop_holds_its_path_at_the_hosts_step(fmus, name, h, t_from, goal, seed, master):
    """Noisy sensors (accelerometers 0.02 m/s^2 per 1 ms sample, GPS 0.02 m at 10 Hz, encoders
    0.01 rad/s), the plant's seeds 1-8; the many-seed figures are `tracked-fmus study host_step`
    (docs/results.md)."""
    sc, data, statuses, messages = run_estimated(fmus, name, h, master=master, seed=seed)
    assert data["failure"] is None, data["failure"]
    assert warnings_of(messages) == []
    distance, _ = S.path_errors(sc, data, S.path_points(sc, data["time"], t_from))
    assert distance.max() < goal, (name, h, seed, distance.max())


def test_h_design_raised_extrapolates_the_estimate_to_the_steps_end(fmus):
    """For an importer whose controller cannot take state_age: h_design raised to the step makes
    the estimate the one extrapolated over the step with the readings held (state_age 0), which
    is closer to the plant at the step's end than at its start (tramming at 20 ms, exact sensors,
    0.5-3 s, at up to 2 m/s: the vehicle moves 2-4 cm in a step). In a closed loop that
    extrapolation is what fails at coarse steps (docs/host-step.md)."""
    base = S.SCENARIOS["D_estimated_tramming_exact"]
    sc = dataclasses.replace(base, h=2e-2, t_end=3.0, estimator={**base.estimator, "h_design": 2e-2})
    data = S.simulate(fmus, sc, record_more={"estimator": ["step_beyond_design", "state_age"]})
    assert data["failure"] is None and not data["estimator.step_beyond_design"].any()
    assert np.all(data["estimator.state_age"] == 0.0)
    moving = data["time"][1:] >= 0.5
    end = np.hypot(data["estimator.x"] - data["plant.x"], data["estimator.y"] - data["plant.y"])[1:]
    start = np.hypot(data["estimator.x"][1:] - data["plant.x"][:-1], data["estimator.y"][1:] - data["plant.y"][:-1])
    assert np.median(end[moving]) < 0.5 * np.median(start[moving]), (np.median(end[moving]), np.median(start[moving]))
