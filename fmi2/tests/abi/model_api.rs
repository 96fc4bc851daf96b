//! The model API as an importer sees it: the model's own log categories, messages and warnings
//! through the context, a model that ends the simulation, the preview engine of initialization
//! mode built once, and the running engine carried by FMU states.

use crate::common::*;
use fmi2::ctypes::{fmi2FMUstate, fmi2Status, fmi2String};
use std::os::raw::c_int;
use std::ptr;

fn set_debug_logging(fmu: &Fmu, on: bool, names: &[&str]) -> fmi2Status {
    let cats: Vec<_> = names.iter().map(|n| cstr(n)).collect();
    let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
    unsafe { fmi2SetDebugLogging(fmu.c, on as c_int, ptrs.len(), ptrs.as_ptr()) }
}

fn terminated(fmu: &Fmu) -> (fmi2Status, bool) {
    let mut v: c_int = -1;
    let status = unsafe { fmi2GetBooleanStatus(fmu.c, TERMINATED, &mut v) };
    (status, v != 0)
}

#[test]
fn the_models_categories_are_declared_between_the_layers_and_log_all() {
    let md = fmi2::description::model_description::<Toy>();
    let names: Vec<&str> = md.log_categories.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "logStatusWarning",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
            "logCalls",
            LOG_TOY_STEPS,
            "logAll"
        ]
    );
    let xml = fmi2::model_description::to_xml(&md);
    assert!(xml.contains(r#"name="logToySteps" description="Each step of the toy (debug)""#), "{xml}");
}

#[test]
fn model_messages_follow_logging_on_and_fmi2_set_debug_logging() {
    // Off without loggingOn: a step logs nothing.
    let quiet = Fmu::new("quiet");
    quiet.init();
    assert_eq!(quiet.step(0.0, 0.1), OK);
    assert!(quiet.log.take().is_empty());
    // ... until the category is switched on by name.
    assert_eq!(set_debug_logging(&quiet, true, &[LOG_TOY_STEPS]), OK);
    assert_eq!(quiet.step(0.1, 0.1), OK);
    let entries = quiet.log.take();
    assert_eq!(entries.len(), 1, "{entries:#?}");
    let e = &entries[0];
    assert_eq!((e.status, e.category.as_str(), e.instance.as_str()), (OK, LOG_TOY_STEPS, "quiet"));
    assert_contains(&e.message, &["step 2 from t = 0.1 by 0.1 s"]);

    // On with loggingOn, besides the call traces; switched off by name, or with logAll.
    let traced = Fmu::with_logging("traced", true);
    traced.init();
    traced.log.take();
    assert_eq!(traced.step(0.0, 0.1), OK);
    let entries = traced.log.take();
    assert!(entries.iter().any(|e| e.category == LOG_TOY_STEPS && e.message.contains("step 1")), "{entries:#?}");
    assert!(entries.iter().any(|e| e.category == "logCalls"), "{entries:#?}");
    assert_eq!(set_debug_logging(&traced, false, &[LOG_TOY_STEPS]), OK);
    assert_eq!(traced.step(0.1, 0.1), OK);
    assert!(traced.log.take().iter().all(|e| e.category == "logCalls"));
    assert_eq!(set_debug_logging(&traced, true, &["logAll"]), OK);
    assert_eq!(set_debug_logging(&traced, false, &["logCalls"]), OK);
    assert_eq!(traced.step(0.2, 0.1), OK);
    let entries = traced.log.take();
    assert!(entries.len() == 1 && entries[0].category == LOG_TOY_STEPS, "{entries:#?}");
    // An unknown name is still refused, and the refusal lists the model's categories too.
    assert_eq!(set_debug_logging(&traced, true, &["logNope"]), Error);
    assert_contains(&traced.one_message(Error), &["unknown log category 'logNope'", LOG_TOY_STEPS, "logAll"]);
    // fmi2Reset restores the categories of instantiation (loggingOn: on).
    assert_eq!(set_debug_logging(&traced, false, &[]), OK);
    assert_eq!(unsafe { fmi2Reset(traced.c) }, OK);
    traced.init();
    traced.log.take();
    assert_eq!(traced.step(0.0, 0.1), OK);
    assert!(traced.log.take().iter().any(|e| e.category == LOG_TOY_STEPS));
}

#[test]
fn a_warning_of_the_model_makes_the_step_return_fmi2_warning() {
    let fmu = Fmu::new("warned");
    fmu.init_with(0.0, &[(VR_U, WARN_INPUT)]);
    assert_eq!(fmu.step(0.0, 0.1), fmi2Status::Warning);
    let entries = fmu.log.take();
    assert_eq!(entries.len(), 1, "{entries:#?}");
    assert_eq!((entries[0].status, entries[0].category.as_str()), (fmi2Status::Warning, "logStatusWarning"));
    assert_contains(&entries[0].message, &["u = 555 at t = 0 is suspicious"]);
    // The step was taken: the run goes on.
    assert!(fmu.outputs()[0] > 0.0);
    assert_eq!(fmu.set_real(&[VR_U], &[1.0]), OK);
    assert_eq!(fmu.step(0.1, 0.1), OK);
}

#[test]
fn a_model_that_ends_the_simulation_discards_the_step_and_reports_terminated() {
    let fmu = Fmu::new("ending");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert_eq!(terminated(&fmu), (OK, false));
    let before = fmu.outputs();
    assert_eq!(fmu.set_real(&[VR_U], &[TERMINATE_INPUT]), OK);
    assert_eq!(fmu.step(0.1, 0.1), Discard);
    let message = fmu.one_message(Discard);
    assert_contains(&message, &["fmi2DoStep: the model ends the simulation at t = 0.1", "u = 777 ends the run"]);
    assert_eq!(terminated(&fmu), (OK, true));
    let mut t = f64::NAN;
    assert_eq!(unsafe { fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t) }, OK);
    assert_eq!(t, 0.1, "the slave terminated at the start of the step");
    assert_eq!(fmu.outputs()[..2], before[..2], "nothing of the step was applied");
    // As after any discarded step: no further step, but terminate and reset are allowed.
    assert_eq!(fmu.step(0.1, 0.1), Error);
    fmu.log.take();
    assert_eq!(unsafe { fmi2Terminate(fmu.c) }, OK);
    assert_eq!(terminated(&fmu), (OK, true));
    assert_eq!(unsafe { fmi2Reset(fmu.c) }, OK);
    fmu.init();
    assert_eq!(terminated(&fmu), (OK, false));
}

#[test]
fn the_preview_engine_is_built_once_until_a_parameter_changes() {
    let fmu = Fmu::new("preview");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    let built = || PREVIEWS.with(|n| n.get());
    let start = built();
    for k in 0..5 {
        // inputs change the outputs, not the engine
        assert_eq!(fmu.set_real(&[VR_U], &[k as f64]), OK);
        assert_eq!(fmu.outputs()[2], k as f64, "z = x + u");
    }
    assert_eq!(built(), start + 1);
    // a parameter changes what the engine is built from
    assert_eq!(fmu.set_real(&[VR_GAIN], &[3.0]), OK);
    fmu.outputs();
    fmu.outputs();
    assert_eq!(built(), start + 2);
    // once the run has started the engine of the run is used
    unsafe { assert_eq!(fmi2ExitInitializationMode(fmu.c), OK) };
    assert_eq!(fmu.step(0.0, 0.1), OK);
    fmu.outputs();
    assert_eq!(built(), start + 2);
}

#[test]
fn a_refused_start_leaves_the_instance_in_initialization_mode() {
    let fmu = Fmu::new("refused");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.set_real(&[VR_T], &[2e6]), OK);
    unsafe { assert_eq!(fmi2ExitInitializationMode(fmu.c), Error) };
    assert_contains(&fmu.one_message(Error), &["fmi2ExitInitializationMode", "'T' = 2000000 s"]);
    assert_eq!(fmu.step(0.0, 0.1), Error, "no run without an engine");
    fmu.log.take();
    assert_eq!(fmu.set_real(&[VR_T], &[2.0]), OK);
    unsafe { assert_eq!(fmi2ExitInitializationMode(fmu.c), OK) };
    assert_eq!(fmu.step(0.0, 0.1), OK);
}

/// The engine inside the FMU state `s`.
fn engine(s: fmi2FMUstate) -> Option<ToyRun> {
    unsafe { (*(s as *mut fmi2::snapshot::Boxed<Toy>)).snapshot.running.clone() }
}

#[test]
fn fmu_states_carry_the_running_engine_and_refuse_one_that_does_not_fit_the_state() {
    let fmu = Fmu::new("engine");
    let mut before: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut before), OK) };
    assert_eq!(engine(before), None, "no engine before the run");
    fmu.init();
    for k in 0..3 {
        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
    }
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    assert_eq!(engine(s), Some(ToyRun { steps: 3 }));
    // Serialized and read back into another instance: the same engine.
    let mut size = 0;
    unsafe { assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), OK) };
    let mut bytes = vec![0 as std::os::raw::c_char; size];
    unsafe { assert_eq!(fmi2SerializeFMUstate(fmu.c, s, bytes.as_mut_ptr(), size), OK) };
    let other = Fmu::new("other");
    let mut read: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2DeSerializeFMUstate(other.c, bytes.as_ptr(), size, &mut read), OK) };
    assert_eq!(engine(read), Some(ToyRun { steps: 3 }));
    // A state that says the run has started but has no engine, or the other way round, is refused.
    for (state, running) in
        [(fmi2::state::State::StepComplete, None), (fmi2::state::State::InitializationMode, Some(ToyRun::default()))]
    {
        unsafe {
            let b = &mut (*(read as *mut fmi2::snapshot::Boxed<Toy>)).snapshot;
            let kept = (b.state, b.running.clone());
            (b.state, b.running) = (state, running);
            assert_eq!(fmi2SetFMUstate(other.c, read), Error);
            assert_contains(&other.one_message(Error), &["FMU state refused", "an engine"]);
            (b.state, b.running) = kept;
        }
    }
    unsafe {
        assert_eq!(fmi2SetFMUstate(other.c, read), OK);
        assert_eq!(fmi2FreeFMUstate(other.c, &mut read), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut before), OK);
    }
    assert_eq!(other.step(0.3, 0.1), OK);
}
