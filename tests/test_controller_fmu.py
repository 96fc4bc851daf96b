"""The controller FMU on its own: interface, conformance, the law's outputs
at a known state, and bad input."""

import math
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from tracked_fmus.cosim import Fmu, status_of

ERROR = 3


def controller(controller_fmu, **parameters):
    fmu = Fmu(controller_fmu, instance_name="controller")
    fmu.initialize(**parameters)
    return fmu


def test_validates_and_is_laid_out_like_the_plant(controller_fmu):
    assert validate_fmu(str(controller_fmu)) == []
    with zipfile.ZipFile(controller_fmu) as z:
        assert sorted(z.namelist()) == sorted([
            "modelDescription.xml", "binaries/linux64/TrackedVehicleController.so", "documentation/index.html",
            "documentation/licenses/LICENSE-MIT", "documentation/licenses/LICENSE-APACHE",
            "documentation/licenses/THIRD-PARTY-NOTICES.md"])


def test_interface_names(controller_fmu):
    fmu = controller(controller_fmu)
    for name, causality in [("x", "input"), ("v_lat", "input"), ("omega_l_cmd", "output"), ("F_r_cmd", "output"),
                            ("x_ref", "output"), ("e3", "output"), ("v_c", "output"), ("omega_c", "output"),
                            ("k_theta", "parameter"), ("omega_ref", "parameter"), ("theta_ref0", "parameter"),
                            ("mu_t", "parameter"), ("I", "parameter")]:
        assert fmu.variables[name].causality == causality, name
    fmu.free()


def test_paper_start_gives_the_papers_first_command(controller_fmu):
    # docs/model.md §8: from [-1, -2, 0] at rest against the reference at the
    # origin, eq. (38) asks for v_c = 8 + 12 * 1 = 20 m/s and
    # omega_c = -0.8 + 8 (6.3 * 2) = 100 rad/s (paper's law, no limits).
    # The state is set before the end of initialization: the outputs then
    # hold the command for the first step. weigh_slip off: eq. (36) corrects
    # the heading by the measured slip angle (0 at rest), not by half the
    # reference turn's.
    fmu = controller(controller_fmu, limit_twist=False, limit_gains=False, weigh_slip=False, x=-1.0, y=-2.0)
    e1, e2, e3, v_c, w_c = fmu.get("e1", "e2", "e3", "v_c", "omega_c")
    assert (e1, e2, e3) == pytest.approx((1.0, 2.0, 0.0), abs=1e-12)
    assert v_c == pytest.approx(20.0, rel=1e-12)
    assert w_c == pytest.approx(100.0, rel=1e-12)
    # Turning left (omega_c > 0) needs the left track to pull harder.
    f_l, f_r = fmu.get("F_l_demand", "F_r_demand")
    assert f_l > f_r
    fmu.free()


@pytest.mark.parametrize("weight", [0.5, 0.0, 1.0])
def test_weigh_slip_corrects_the_heading_by_the_reference_turns_slip_angle(controller_fmu, weight):
    # At rest on the reference heading the measured slip angle is 0, so e3 is
    # -(1 - w) alpha_r. The paper's turn in steady state on the footprint
    # friction: tan(alpha) = -omega_r |omega_r| l / (2 mu_t g), C moving at
    # v_r = 8 m/s along its course (v = v_r cos(alpha), v_lat = v_r sin(alpha)),
    # the slip angle faded at standstill by v_alpha = 0.3 m/s.
    fmu = controller(controller_fmu, limit_twist=False, limit_gains=False, slip_weight=weight)
    a = math.atan(0.8 * 0.8 * 5.0 / (2 * 0.8 * 9.81))
    v, v_lat = 8.0 * math.cos(a), 8.0 * math.sin(a)
    alpha_r = math.atan(v_lat / math.hypot(v, 0.3))
    assert fmu.get("e3") == pytest.approx(-(1.0 - weight) * alpha_r, abs=1e-12)
    fmu.free()


def test_outputs_answer_the_state_one_step_later(controller_fmu):
    # One step of computation latency: a state set after initialization
    # changes no output until the step that consumes it; that step's outputs
    # are the law at the state carried to its end (here at rest, so the pose
    # error it shows is the one of the state set: e1 = 1, e2 = 2 m).
    fmu = controller(controller_fmu, limit_twist=False, limit_gains=False)
    before = fmu.get("e1", "e2", "omega_l_cmd", "F_l_demand")
    fmu.set(x=-1.0, y=-2.0)
    assert fmu.get("e1", "e2", "omega_l_cmd", "F_l_demand") == before
    fmu.step(1e-3)
    e1, e2 = fmu.get("e1", "e2")
    # the reference moved 8 mm along its circle in the step
    assert (e1, e2) == pytest.approx((1.0 + 8e-3, 2.0), abs=1e-4)
    fmu.free()


def test_reference_follows_eq_35(controller_fmu):
    fmu = controller(controller_fmu)
    for _ in range(1000):
        fmu.step(1e-3)
    x, y, th = fmu.get("x_ref", "y_ref", "theta_ref")
    assert th == pytest.approx(-0.8, rel=1e-12)
    assert (x, y) == pytest.approx((10 * math.sin(0.8), -10 + 10 * math.cos(0.8)), rel=1e-12)
    fmu.free()


@pytest.mark.parametrize("name", ["x", "y", "theta", "v", "v_lat", "omega"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_state_is_refused(controller_fmu, name, value):
    fmu = controller(controller_fmu)
    assert status_of(fmu.slave.setReal, [fmu.vr(name)], [value]) == ERROR
    assert any(f"'{name}'" in m and "must be finite" in m for m in fmu.errors())
    assert math.isfinite(fmu.get("omega_l_cmd"))
    fmu.free()


@pytest.mark.parametrize("text, why", [
    ("", "at least 2"),
    ("   ", "at least 2"),
    ("0,0", "at least 2"),
    ("0,0; 1", "pair 2"),
    ("0,0; 1,x", "pair 2"),
    ("0,0; nan,1", "not finite"),
    ("0,0; 0,0", "1e-6 m apart"),
])
def test_malformed_waypoints_are_refused_with_the_reason(controller_fmu, text, why):
    fmu = Fmu(controller_fmu, instance_name="controller")
    fmu.slave.setupExperiment(startTime=0.0)
    assert status_of(fmu.slave.setString, [fmu.vr("waypoints")], [text]) == ERROR
    messages = " ".join(fmu.errors())
    assert "waypoints" in messages and why in messages, messages
    # The previous (default) path is kept: initialization still works.
    fmu.set(trajectory=1)
    fmu.slave.enterInitializationMode()
    fmu.slave.exitInitializationMode()
    fmu.free()


def test_waypoints_round_trip(controller_fmu):
    fmu = Fmu(controller_fmu, instance_name="controller")
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.setString([fmu.vr("waypoints")], ["0,0; 5,0; 10,3"])
    fmu.set(trajectory=1, v_ref=1.0)
    fmu.slave.enterInitializationMode()
    fmu.slave.exitInitializationMode()
    assert fmu.slave.getString([fmu.vr("waypoints")])[0] == b"0,0; 5,0; 10,3"
    fmu.free()


def test_controller_parameters_are_checked_at_initialization(controller_fmu):
    fmu = Fmu(controller_fmu, instance_name="controller")
    fmu.slave.setupExperiment(startTime=0.0)
    # in the declared [0, 1e9], but a positive inertia must be at least 1e-3 kg m^2: refused where
    # it is set (issue 19 item 5; the law divides by sqrt(I/m) in initialization mode already)
    assert status_of(lambda: fmu.set(I=1e-6)) == ERROR
    assert any("yaw inertia I" in msg and "fmi2SetReal" in msg for msg in fmu.errors())
    # each accepted alone, together a path too short for its turns: refused as a whole
    fmu.slave.setString([fmu.vr("waypoints")], ["0,0; 1,0; 1,1"])
    fmu.set(trajectory=1, v_ref=1.0)
    fmu.slave.enterInitializationMode()
    assert status_of(fmu.slave.exitInitializationMode) == ERROR
    assert any("waypoints 1 and 2 are 1.0000 m apart" in msg and "fmi2ExitInitializationMode" in msg
               for msg in fmu.errors()), fmu.errors()
    fmu.free()


def test_documentation_describes_every_variable(controller_fmu):
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(controller_fmu) as z:
        html = z.read("documentation/index.html").decode()
        root = ET.fromstring(z.read("modelDescription.xml"))
    for v in root.find("ModelVariables"):
        assert f"<code>{v.get('name')}</code>" in html, v.get("name")
    for phrase in ["eq. 42", "right-half-plane zero", "resists rotation"]:
        assert phrase in html, phrase


def test_simulate_fmu_runs_the_default_experiment(controller_fmu):
    from fmpy import simulate_fmu
    result = simulate_fmu(str(controller_fmu))
    assert result["time"][-1] == pytest.approx(10.0)
    # With the vehicle held at rest at the origin the reference runs away on
    # its circle and the commands sit at their limits - finite, never NaN.
    assert np.all(np.isfinite(result["omega_l_cmd"])) and np.all(np.isfinite(result["F_r_cmd"]))
    assert result["theta_ref"][-1] == pytest.approx(-8.0, rel=1e-12)
