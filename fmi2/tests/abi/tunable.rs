//! Tunable parameters set between steps: handed to the running model ([`fmi2::Model::retune`]),
//! refused with `fmi2Error` and nothing changed when the model's own checks refuse them.

use crate::common::*;
use fmi2::ctypes::fmi2FMUstate;
use std::os::raw::c_char;
use std::ptr;

/// The whole state of `fmu` as the bytes `fmi2SerializeFMUstate` writes.
fn state_bytes(fmu: &Fmu) -> Vec<c_char> {
    let mut s: fmi2FMUstate = ptr::null_mut();
    let mut size = 0;
    unsafe {
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK);
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), OK);
        let mut bytes = vec![0 as c_char; size];
        assert_eq!(fmi2SerializeFMUstate(fmu.c, s, bytes.as_mut_ptr(), size), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
        bytes
    }
}

/// An instance past three steps of 0.1 s under u = 1.
fn running(name: &str) -> Fmu {
    let fmu = Fmu::new(name);
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    for k in 0..3 {
        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
    }
    fmu
}

#[test]
fn a_tunable_parameter_set_mid_run_acts_at_once_and_from_then_on() {
    let fmu = running("tuned");
    let x = fmu.real(VR_X);
    assert_eq!(fmu.real(VR_Y), 2.0 * x);
    assert_eq!(fmu.set_real(&[VR_GAIN], &[5.0]), OK);
    assert!(fmu.log.take().is_empty());
    assert_eq!(fmu.real(VR_GAIN), 5.0);
    assert_eq!(fmu.real(VR_Y), 5.0 * x, "the outputs at this point follow the new gain");
    assert_eq!(fmu.step(0.3, 0.1), OK);
    let x1 = exact_step(x, 1.0, 0.1, 1.0);
    assert_eq!(fmu.outputs(), vec![x1, 5.0 * x1, x1 + 1.0]);
}

#[test]
fn a_tunable_parameter_the_running_model_refuses_changes_nothing() {
    let fmu = running("refused");
    let twin = running("twin");
    let outputs = fmu.outputs();
    let before = state_bytes(&fmu);
    // gain has no declared range: only the model's own check (|gain| T <= GAIN_T_LIMIT) refuses it
    assert_eq!(fmu.set_real(&[VR_GAIN], &[2e7]), Error);
    assert_contains(
        &fmu.one_message(Error),
        &["fmi2SetReal", "refused by the running model", "'gain' = 20000000", "must not exceed"],
    );
    // with an input in the same call: neither is written
    assert_eq!(fmu.set_real(&[VR_U, VR_GAIN], &[3.0, -2e7]), Error);
    assert_contains(&fmu.one_message(Error), &["'gain' = -20000000"]);
    assert_eq!(state_bytes(&fmu), before, "the instance keeps its whole state");
    assert_eq!(fmu.outputs(), outputs);
    assert_eq!((fmu.real(VR_U), fmu.real(VR_GAIN)), (1.0, 2.0));
    // and the run goes on as if the calls had not been made
    for k in 3..6 {
        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
        assert_eq!(twin.step(k as f64 * 0.1, 0.1), OK);
        assert_eq!(fmu.outputs(), twin.outputs());
    }
    // a value the model accepts still goes through
    assert_eq!(fmu.set_real(&[VR_GAIN], &[1e7]), OK);
    assert_eq!(fmu.real(VR_Y), 1e7 * fmu.real(VR_X));
}

#[test]
fn the_same_check_refuses_the_value_at_initialization() {
    let fmu = Fmu::new("at init");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        // no engine yet: the value is taken, and checked with the others when the run starts
        assert_eq!(fmu.set_real(&[VR_GAIN], &[2e7]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2ExitInitializationMode", "'gain' = 20000000"]);
        assert_eq!(fmu.set_real(&[VR_GAIN], &[3.0]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    }
}

#[test]
fn the_fmu_state_carries_the_tunable_value_in_force() {
    let fmu = running("state");
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    assert_eq!(fmu.set_real(&[VR_GAIN], &[-4.0]), OK);
    assert_eq!(fmu.step(0.3, 0.1), OK);
    unsafe { assert_eq!(fmi2SetFMUstate(fmu.c, s), OK) };
    assert_eq!(fmu.real(VR_GAIN), 2.0);
    assert_eq!(fmu.real(VR_Y), 2.0 * fmu.real(VR_X));
    unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK) };
}

#[test]
fn a_fixed_parameter_stays_refused_once_running() {
    let fmu = running("fixed");
    fmu.outputs();
    let before = state_bytes(&fmu);
    assert_eq!(fmu.set_real(&[VR_T], &[2.0]), Error);
    assert_contains(&fmu.one_message(Error), &["cannot set 'T'", "fixed parameter"]);
    assert_eq!(state_bytes(&fmu), before);
}
