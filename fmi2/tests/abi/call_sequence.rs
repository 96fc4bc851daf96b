//! The life cycle of an instance as an importer drives it: fmi2Instantiate, the state machine,
//! fmi2DoStep and its status queries, fmi2Reset, many instances, and the unsupported functions.

use crate::common::*;
use fmi2::ctypes::{fmi2FMUstate, fmi2Status, fmi2String};
use fmi2::Model;
use std::os::raw::c_int;
use std::ptr;

// ---------------------------------------------------------------------------
// fmi2Instantiate.
// ---------------------------------------------------------------------------

#[test]
fn instantiate_refuses_bad_arguments_with_a_logged_reason() {
    let good = guid();
    struct Case {
        what: &'static str,
        name: Option<&'static str>,
        kind: c_int,
        guid: Option<String>,
        expect: &'static [&'static str],
    }
    let cases = [
        Case {
            what: "wrong GUID",
            name: Some("a"),
            kind: 1,
            guid: Some("{00000000-0000-0000-0000-000000000000}".into()),
            expect: &["fmi2Instantiate", "GUID mismatch", "{00000000-0000-0000-0000-000000000000}"],
        },
        Case {
            what: "NULL GUID",
            name: Some("a"),
            kind: 1,
            guid: None,
            expect: &["fmi2Instantiate", "fmuGUID is NULL"],
        },
        Case {
            what: "Model Exchange",
            name: Some("a"),
            kind: 0,
            guid: Some(good.clone()),
            expect: &["fmi2Instantiate", "fmuType 0", "Co-Simulation"],
        },
        Case { what: "unknown fmuType", name: Some("a"), kind: 7, guid: Some(good.clone()), expect: &["fmuType 7"] },
        Case {
            what: "NULL instance name",
            name: None,
            kind: 1,
            guid: Some(good.clone()),
            expect: &["fmi2Instantiate", "instanceName is NULL"],
        },
        Case {
            what: "empty instance name",
            name: Some(""),
            kind: 1,
            guid: Some(good.clone()),
            expect: &["fmi2Instantiate", "instanceName is empty"],
        },
    ];
    for case in &cases {
        let log = Log::default();
        let cb = callbacks(&log, true);
        let name = case.name.map(cstr);
        let g = case.guid.as_deref().map(cstr);
        let c = unsafe {
            fmi2Instantiate(
                name.as_ref().map_or(ptr::null(), |n| n.as_ptr()),
                case.kind,
                g.as_ref().map_or(ptr::null(), |g| g.as_ptr()),
                ptr::null(),
                &*cb,
                0,
                0,
            )
        };
        assert!(c.is_null(), "{}: instantiate should fail", case.what);
        let entries = log.take();
        assert_eq!(entries.len(), 1, "{}: {entries:#?}", case.what);
        assert_eq!(entries[0].status, Error, "{}", case.what);
        assert_eq!(entries[0].category, "logStatusError", "{}", case.what);
        assert_contains(&entries[0].message, case.expect);
        if let Some(n) = case.name.filter(|n| !n.is_empty()) {
            assert_eq!(entries[0].instance, n, "{}", case.what);
        }
    }

    // NULL callbacks: refused; nobody to tell.
    let (n, g) = (cstr("a"), cstr(&good));
    let c = unsafe { fmi2Instantiate(n.as_ptr(), 1, g.as_ptr(), ptr::null(), ptr::null(), 0, 0) };
    assert!(c.is_null());
    let c = unsafe { fmi2::ffi::instantiate::<Toy>(n.as_ptr(), 1, g.as_ptr(), ptr::null(), ptr::null(), 0, 0) };
    assert!(c.is_null());
}

#[test]
fn instantiate_without_logger_works_and_errors_stay_silent() {
    let log = Log::default();
    let cb = callbacks(&log, false);
    let (n, g) = (cstr("quiet"), cstr(&guid()));
    let c = unsafe { fmi2Instantiate(n.as_ptr(), 1, g.as_ptr(), ptr::null(), &*cb, 0, 1) };
    assert!(!c.is_null());
    unsafe {
        // An error without a logger: just the status.
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), Error);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), OK);
        fmi2FreeInstance(c);
    }
    assert!(log.take().is_empty());
    // Also refused without a logger: no crash, NULL.
    let c = unsafe { fmi2Instantiate(n.as_ptr(), 0, g.as_ptr(), ptr::null(), &*cb, 0, 0) };
    assert!(c.is_null());
}

// ---------------------------------------------------------------------------
// The state machine.
// ---------------------------------------------------------------------------

#[derive(Clone, Copy, Debug)]
enum Stage {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
}

fn bring_to(fmu: &Fmu, stage: Stage) {
    unsafe {
        match stage {
            Stage::Instantiated => {}
            Stage::InitializationMode => {
                assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
                assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
            }
            Stage::StepComplete => fmu.init(),
            Stage::Terminated => {
                fmu.init();
                assert_eq!(fmi2Terminate(fmu.c), OK);
            }
        }
    }
    assert!(fmu.log.take().is_empty());
}

#[test]
fn illegal_call_sequences_are_errors_naming_the_function() {
    type Call = fn(&Fmu) -> fmi2Status;
    let cases: &[(Stage, &str, Call)] = &[
        (Stage::Instantiated, "fmi2DoStep", |f| f.step(0.0, 0.1)),
        (Stage::Instantiated, "fmi2ExitInitializationMode", |f| unsafe { fmi2ExitInitializationMode(f.c) }),
        (Stage::Instantiated, "fmi2Terminate", |f| unsafe { fmi2Terminate(f.c) }),
        (Stage::Instantiated, "fmi2GetReal", |f| f.get_real(&[VR_X]).0),
        (Stage::Instantiated, "fmi2GetString", |f| {
            let mut p = ptr::null();
            unsafe { fmi2GetString(f.c, &VR_LABEL, 1, &mut p) }
        }),
        (Stage::Instantiated, "fmi2GetRealStatus", |f| {
            let mut v = 0.0;
            unsafe { fmi2GetRealStatus(f.c, LAST_SUCCESSFUL_TIME, &mut v) }
        }),
        (Stage::InitializationMode, "fmi2DoStep", |f| f.step(0.0, 0.1)),
        (Stage::InitializationMode, "fmi2SetupExperiment", |f| unsafe {
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        }),
        (Stage::InitializationMode, "fmi2EnterInitializationMode", |f| unsafe { fmi2EnterInitializationMode(f.c) }),
        (Stage::InitializationMode, "fmi2Terminate", |f| unsafe { fmi2Terminate(f.c) }),
        (Stage::StepComplete, "fmi2SetupExperiment", |f| unsafe { fmi2SetupExperiment(f.c, 0, 0.0, 1.0, 0, 0.0) }),
        (Stage::StepComplete, "fmi2EnterInitializationMode", |f| unsafe { fmi2EnterInitializationMode(f.c) }),
        (Stage::StepComplete, "fmi2ExitInitializationMode", |f| unsafe { fmi2ExitInitializationMode(f.c) }),
        (Stage::Terminated, "fmi2DoStep", |f| f.step(0.0, 0.1)),
        (Stage::Terminated, "fmi2SetReal", |f| f.set_real(&[VR_U], &[1.0])),
        (Stage::Terminated, "fmi2Terminate", |f| unsafe { fmi2Terminate(f.c) }),
    ];
    for (stage, function, call) in cases {
        let fmu = Fmu::new("seq");
        bring_to(&fmu, *stage);
        assert_eq!(call(&fmu), Error, "{function} in {stage:?}");
        let message = fmu.one_message(Error);
        assert_contains(&message, &[function, "illegal call sequence"]);
        assert_eq!(message.find(function), Some(0), "message starts with the function: {message}");

        // The instance still works: finish the run from where it is.
        unsafe {
            match stage {
                Stage::Instantiated => fmu.init(),
                Stage::InitializationMode => assert_eq!(fmi2ExitInitializationMode(fmu.c), OK),
                Stage::StepComplete => {}
                Stage::Terminated => {
                    assert_eq!(fmi2Reset(fmu.c), OK);
                    fmu.init();
                }
            }
        }
        assert_eq!(fmu.set_real(&[VR_U], &[1.0]), OK);
        assert_eq!(fmu.step(0.0, 0.5), OK, "{function} in {stage:?}: {:?}", fmu.log.take());
        assert_eq!(fmu.real(VR_X), exact_step(0.0, 1.0, 0.5, 1.0));
        assert!(fmu.log.take().is_empty());
    }
}

#[test]
fn no_step_may_pass_a_defined_stop_time() {
    let fmu = Fmu::new("stop");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 0.5), OK);
        assert_eq!(fmu.step(0.5, 0.6), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2DoStep", "ends after stopTime 1"]);
        assert_eq!(fmu.step(0.5, 0.5), OK, "landing exactly on the stop time is fine");
    }
}

#[test]
fn setup_experiment_checks_its_arguments() {
    let fmu = Fmu::new("setup");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, f64::NAN, 0, 0.0), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetupExperiment", "startTime NaN"]);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 2.0, 1, 1.0), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetupExperiment", "stopTime 1", "startTime 2"]);
        // A stop time that is not defined is not checked.
        assert_eq!(fmi2SetupExperiment(fmu.c, 1, 1e-6, 2.0, 0, 1.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        // The start time is the first communication point.
        assert_eq!(fmu.step(0.0, 0.1), Error);
        assert_contains(&fmu.one_message(Error), &["currentCommunicationPoint 0", "time 2"]);
        assert_eq!(fmu.step(2.0, 0.1), OK);
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert_eq!(t, 2.1);
    }
}

// ---------------------------------------------------------------------------
// fmi2DoStep.
// ---------------------------------------------------------------------------

#[test]
fn do_step_argument_errors() {
    let cases: &[(f64, f64, &[&str])] = &[
        (0.5, 0.1, &["fmi2DoStep", "currentCommunicationPoint 0.5 does not match", "time 1"]),
        (0.0, 0.1, &["currentCommunicationPoint 0 does not match"]),
        (f64::NAN, 0.1, &["currentCommunicationPoint NaN"]),
        (1.0, 0.0, &["fmi2DoStep", "communicationStepSize 0 must be positive"]),
        (1.0, -0.1, &["communicationStepSize -0.1 must be positive"]),
        (1.0, f64::NAN, &["communicationStepSize NaN"]),
        (1.0, f64::INFINITY, &["communicationStepSize inf"]),
    ];
    let fmu = Fmu::new("step");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 1.0), OK);
    let x = fmu.real(VR_X);
    for (t, h, parts) in cases {
        assert_eq!(fmu.step(*t, *h), Error, "t = {t}, h = {h}");
        assert_contains(&fmu.one_message(Error), parts);
        assert_eq!(fmu.real(VR_X), x, "a refused step changes nothing");
    }
    // A step the model refuses: fmi2Error with its reason, and nothing changes.
    assert_eq!(fmu.step(1.0, 1e300), Error);
    assert_contains(&fmu.one_message(Error), &["fmi2DoStep", "refused", "largest step accepted is 1000 s"]);
    assert_eq!(fmu.real(VR_X), x, "a refused step changes nothing");
    // A tiny rounding difference in the communication point is tolerated.
    assert_eq!(fmu.step(1.0 + 1e-12, 1.0), OK);
    assert_eq!(fmu.real(VR_X), exact_step(x, 1.0, 1.0, 1.0));
}

#[test]
fn model_error_gives_discard_and_status_queries() {
    let fmu = Fmu::new("discard");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    unsafe {
        // Before any failure the status queries answer too.
        let mut t = -1.0;
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert_eq!(t, 0.0);
    }
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert_eq!(fmu.step(0.5, 0.5), OK);
    let good = fmu.outputs();
    assert_eq!(fmu.set_real(&[VR_U], &[U_LIMIT * 10.0]), OK);
    assert_eq!(fmu.step(1.0, 0.5), Discard);
    assert_contains(
        &fmu.one_message(Discard),
        &["fmi2DoStep", "step from t = 1 by 0.5 s discarded", "input u = 10000000 exceeds"],
    );
    unsafe {
        let mut t = -1.0;
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert_eq!(t, 1.0);
        let mut terminated = -1;
        assert_eq!(fmi2GetBooleanStatus(fmu.c, TERMINATED, &mut terminated), OK);
        assert_eq!(terminated, 0);
        assert!(fmu.log.take().is_empty());

        // Kinds that are not available: Discard with a message.
        let mut s = OK;
        assert_eq!(fmi2GetStatus(fmu.c, DO_STEP_STATUS, &mut s), Discard);
        assert_contains(&fmu.one_message(Discard), &["fmi2GetStatus", "status kind 0 is not available"]);
        assert_eq!(fmi2GetStatus(fmu.c, PENDING_STATUS, &mut s), Discard);
        assert_contains(&fmu.one_message(Discard), &["fmi2GetStatus", "status kind 1"]);
        let mut i = 0;
        assert_eq!(fmi2GetIntegerStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut i), Discard);
        assert_contains(&fmu.one_message(Discard), &["fmi2GetIntegerStatus"]);
        let mut p: fmi2String = ptr::null();
        assert_eq!(fmi2GetStringStatus(fmu.c, PENDING_STATUS, &mut p), Discard);
        assert_contains(&fmu.one_message(Discard), &["fmi2GetStringStatus"]);
        assert_eq!(fmi2GetRealStatus(fmu.c, TERMINATED, &mut t), Discard);
        assert_contains(&fmu.one_message(Discard), &["fmi2GetRealStatus", "status kind 3"]);
        assert_eq!(fmi2GetBooleanStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut terminated), Discard);
        fmu.log.take();
        // NULL output pointer.
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, ptr::null_mut()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2GetRealStatus", "NULL"]);

        // The outputs are those of the last good step.
        assert_eq!(fmu.get_real(&[VR_X, VR_Y]).1, good[..2].to_vec());
        // Inputs may not be set and no step is allowed any more ...
        assert_eq!(fmu.set_real(&[VR_U], &[1.0]), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetReal", "illegal call sequence", "StepFailed"]);
        assert_eq!(fmu.step(1.0, 0.5), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2DoStep", "illegal call sequence", "StepFailed"]);
        // ... but terminate and reset work.
        assert_eq!(fmi2Terminate(fmu.c), OK);
        assert_eq!(fmi2GetBooleanStatus(fmu.c, TERMINATED, &mut terminated), OK);
        assert_eq!(fmi2Reset(fmu.c), OK);
    }
    fmu.init();
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert!(fmu.log.take().is_empty());

    // Reset straight from the failed state works too.
    let other = Fmu::new("discard2");
    other.init_with(0.0, &[(VR_U, 2e6)]);
    assert_eq!(other.step(0.0, 0.5), Discard);
    unsafe { assert_eq!(fmi2Reset(other.c), OK) };
    other.log.take();
    other.init();
    assert_eq!(other.step(0.0, 0.5), OK);
}

#[test]
fn panic_in_the_model_is_caught() {
    let fmu = Fmu::new("panicky");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert_eq!(fmu.set_real(&[VR_U], &[PANIC_INPUT]), OK);
    assert_eq!(fmu.step(0.5, 0.5), Error);
    assert_contains(
        &fmu.one_message(Error),
        &["fmi2DoStep", "internal error", "toy panics on purpose at t = 0.5", "error state", "fmi2Reset"],
    );
    unsafe {
        // In the error state: stepping, setting, terminating are illegal; getting is allowed.
        assert_eq!(fmu.step(0.5, 0.5), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2DoStep", "illegal call sequence", "Error"]);
        assert_eq!(fmu.set_real(&[VR_U], &[1.0]), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetReal", "illegal call sequence"]);
        assert_eq!(fmi2Terminate(fmu.c), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2Terminate", "illegal call sequence"]);
        assert_eq!(fmu.get_real(&[VR_U]).0, OK);
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), Error);
        fmu.log.take();
        // Reset recovers.
        assert_eq!(fmi2Reset(fmu.c), OK);
    }
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert_eq!(fmu.real(VR_X), exact_step(0.0, 1.0, 0.5, 1.0));
    assert!(fmu.log.take().is_empty());
}

#[test]
fn panic_is_recovered_by_set_fmu_state() {
    let fmu = Fmu::new("panicky2");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.5), OK);
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    let x = fmu.real(VR_X);
    assert_eq!(fmu.set_real(&[VR_U], &[PANIC_INPUT]), OK);
    assert_eq!(fmu.step(0.5, 0.5), Error);
    fmu.log.take();
    unsafe {
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.real(VR_U), 1.0);
        assert_eq!(fmu.step(0.5, 0.5), OK);
        assert_eq!(fmu.real(VR_X), exact_step(x, 1.0, 0.5, 1.0));
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
    assert!(fmu.log.take().is_empty());
}

// ---------------------------------------------------------------------------
// fmi2Reset.
// ---------------------------------------------------------------------------

#[test]
fn reset_restores_start_values_and_state() {
    let fmu = Fmu::new("reset");
    let start = Toy::new();
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 3.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmu.set_real(&[VR_T, VR_GAIN, VR_U], &[3.0, 5.0, 1.0]), OK);
        assert_eq!(fmu.set_integer(&[VR_MODE], &[1]), OK);
        let on = 1;
        assert_eq!(fmi2SetBoolean(fmu.c, &VR_HOLD, 1, &on), OK);
        assert_eq!(fmu.set_strings(&[VR_LABEL], &["changed"]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmi2SetBoolean(fmu.c, &VR_HOLD, 1, &0), Error, "hold is fixed");
        fmu.log.take();
        assert_eq!(fmu.step(3.0, 1.0), OK);
        assert_eq!(fmu.step(4.0, 1.0), OK);

        assert_eq!(fmi2Reset(fmu.c), OK);
        // State Instantiated: reading is illegal, setupExperiment allowed again.
        assert_eq!(fmu.get_real(&[VR_X]).0, Error);
        assert_contains(&fmu.one_message(Error), &["fmi2GetReal", "illegal call sequence", "Instantiated"]);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(
        fmu.get_real(&[VR_U, VR_T, VR_GAIN, VR_X, VR_Y, VR_Z]).1,
        vec![start.u, start.t, start.gain, start.x, start.y, start.z]
    );
    assert_eq!(fmu.integer(VR_MODE), start.mode);
    assert_eq!(fmu.boolean(VR_HOLD), start.hold);
    assert_eq!(fmu.string(VR_LABEL), start.label);
    unsafe { assert_eq!(fmi2ExitInitializationMode(fmu.c), OK) };
    // Time is back at the new start time.
    assert_eq!(fmu.step(0.0, 1.0), OK);
    assert!(fmu.log.take().is_empty());
}

// ---------------------------------------------------------------------------
// Many instances.
// ---------------------------------------------------------------------------

#[test]
fn instances_are_independent() {
    let setup = |fmu: &Fmu, t: f64, gain: f64, mode: i32| {
        unsafe {
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        }
        assert_eq!(fmu.set_real(&[VR_T, VR_GAIN], &[t, gain]), OK);
        assert_eq!(fmu.set_integer(&[VR_MODE], &[mode]), OK);
        unsafe { assert_eq!(fmi2ExitInitializationMode(fmu.c), OK) };
    };
    let input = |k: usize| (k as f64 * 0.3).cos();
    let step = |fmu: &Fmu, k: usize, u_scale: f64| {
        assert_eq!(fmu.set_real(&[VR_U], &[u_scale * input(k)]), OK);
        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
        fmu.outputs()
    };

    let a_alone = {
        let a = Fmu::new("a");
        setup(&a, 1.0, 2.0, 0);
        (0..30).map(|k| step(&a, k, 1.0)).collect::<Vec<_>>()
    };
    let b_alone = {
        let b = Fmu::new("b");
        setup(&b, 5.0, 3.0, 1);
        (0..30).map(|k| step(&b, k, -2.0)).collect::<Vec<_>>()
    };
    let a = Fmu::new("a");
    let b = Fmu::new("b");
    setup(&a, 1.0, 2.0, 0);
    setup(&b, 5.0, 3.0, 1);
    let mut a_mixed = Vec::new();
    let mut b_mixed = Vec::new();
    for k in 0..30 {
        b_mixed.push(step(&b, k, -2.0));
        a_mixed.push(step(&a, k, 1.0));
    }
    assert_eq!(a_mixed, a_alone);
    assert_eq!(b_mixed, b_alone);
    assert_ne!(a_alone, b_alone);

    // Errors are logged to the instance that made them, with its name.
    assert_eq!(a.step(0.0, 0.1), Error);
    assert!(b.log.take().is_empty());
    let entries = a.log.take();
    assert_eq!(entries.len(), 1);
    assert_eq!(entries[0].instance, "a");
}

#[test]
fn many_instances_in_parallel_threads() {
    let results: Vec<Vec<f64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..8)
            .map(|i| {
                scope.spawn(move || {
                    let fmu = Fmu::new(&format!("thread{i}"));
                    fmu.init_with(0.0, &[(VR_T, 1.0 + i as f64), (VR_U, 1.0)]);
                    for k in 0..50 {
                        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
                    }
                    assert!(fmu.log.take().is_empty());
                    fmu.outputs()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (i, r) in results.iter().enumerate() {
        let mut x = 0.0;
        for _ in 0..50 {
            x = exact_step(x, 1.0, 0.1, 1.0 + i as f64);
        }
        assert_eq!(r[0], x, "thread {i}");
    }
}

// ---------------------------------------------------------------------------
// Unsupported functions.
// ---------------------------------------------------------------------------

#[test]
fn unsupported_functions_are_errors_with_a_reason() {
    let fmu = Fmu::new("unsupported");
    fmu.init();
    type Call = fn(&Fmu) -> fmi2Status;
    let cases: &[(&str, &str, Call)] = &[
        ("fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false", |f| {
            let (u, z) = ([VR_U], [VR_X]);
            let (dv, mut dz) = ([1.0], [0.0]);
            unsafe { fmi2GetDirectionalDerivative(f.c, z.as_ptr(), 1, u.as_ptr(), 1, dv.as_ptr(), dz.as_mut_ptr()) }
        }),
        ("fmi2SetRealInputDerivatives", "canInterpolateInputs is false", |f| {
            let (order, v) = ([1], [0.0]);
            unsafe { fmi2SetRealInputDerivatives(f.c, &VR_U, 1, order.as_ptr(), v.as_ptr()) }
        }),
        ("fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0", |f| {
            let (order, mut v) = ([1], [0.0]);
            unsafe { fmi2GetRealOutputDerivatives(f.c, &VR_X, 1, order.as_ptr(), v.as_mut_ptr()) }
        }),
        ("fmi2CancelStep", "canRunAsynchronuously is false", |f| unsafe { fmi2CancelStep(f.c) }),
    ];
    for (function, why, call) in cases {
        assert_eq!(call(&fmu), Error, "{function}");
        let message = fmu.one_message(Error);
        assert_contains(&message, &[function, "is not supported", why]);
        // Nothing else happened to the instance.
        assert_eq!(fmu.step(0.0, 0.1), OK);
        unsafe { assert_eq!(fmi2Reset(fmu.c), OK) };
        fmu.init();
    }
    // And with a NULL instance, just the status.
    unsafe { assert_eq!(fmi2CancelStep(ptr::null_mut()), Error) };
}
