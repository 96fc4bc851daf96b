//! The FMI 3.0 layer through its C entry points, on the toy model of the `fmi2` layer's ABI
//! tests (exported with both `export_fmi2!` and `export_fmi3!` into this test binary, as the FMU
//! libraries are): a run, a model that ends the simulation, a panic caught at the boundary, the
//! call sequence, refusals, and the 3.0 description; and Model Exchange on the lag of the `fmi2`
//! layer's Model Exchange test (through the generic entry points).

#[path = "../../fmi2/tests/abi/common.rs"]
mod common;
#[path = "../../fmi2/tests/abi/lag.rs"]
mod lag;

use common::*;
use fmi3::ctypes::{fmi3Boolean, fmi3Instance, fmi3Status};
use fmi3::ffi;
use std::ffi::{c_void, CStr, CString};
use std::os::raw::{c_char, c_int};
use std::ptr;
use std::sync::Mutex;

fmi3::export_fmi3!(common::Toy);

/// The messages an instance logged, reached through its `instanceEnvironment`.
#[derive(Default)]
struct Log(Mutex<Vec<(c_int, String)>>);

unsafe extern "C" fn collect(env: *mut c_void, status: c_int, _category: *const c_char, message: *const c_char) {
    let log = &*(env as *const Log);
    let text = CStr::from_ptr(message).to_string_lossy().into_owned();
    log.0.lock().unwrap().push((status, text));
}

impl Log {
    fn has(&self, needle: &str) -> bool {
        self.0.lock().unwrap().iter().any(|(_, m)| m.contains(needle))
    }

    fn env(&self) -> *mut c_void {
        self as *const Log as *mut c_void
    }
}

fn token() -> CString {
    let w = fmi3::description::written::<Toy>();
    CString::new(w.as_ref().as_ref().unwrap().token.clone()).unwrap()
}

unsafe fn instantiate(log: &Log, event_mode: bool) -> fmi3Instance {
    let (name, token) = (CString::new("toy3").unwrap(), token());
    ffi::instantiate_co_simulation::<Toy>(
        name.as_ptr(),
        token.as_ptr(),
        ptr::null(),
        0,
        0,
        event_mode as fmi3Boolean,
        0,
        ptr::null(),
        0,
        log.env(),
        Some(collect),
        None,
    )
}

struct Step {
    status: fmi3Status,
    terminate: bool,
    last: f64,
}

unsafe fn step(c: fmi3Instance, t: f64, h: f64) -> Step {
    let (mut event, mut terminate, mut early, mut last) = (1u8, 0u8, 1u8, f64::NAN);
    let status = ffi::do_step::<Toy>(c, t, h, 1, &mut event, &mut terminate, &mut early, &mut last);
    assert_eq!((event, early), (0, 0), "no event handling, no early return ({status:?})");
    Step { status, terminate: terminate != 0, last }
}

unsafe fn set_u(c: fmi3Instance, u: f64) -> fmi3Status {
    ffi::set_float64::<Toy>(c, &VR_U, 1, &u, 1)
}

#[test]
fn a_run_a_terminating_model_and_a_caught_panic() {
    unsafe {
        let log = Log::default();
        let c = instantiate(&log, false);
        assert!(!c.is_null());
        assert_eq!(step(c, 0.0, 0.1).status, fmi3Status::Error, "no step before initialization");
        assert!(log.has("fmi3DoStep: not allowed in state Instantiated"));
        assert_eq!(ffi::enter_initialization_mode::<Toy>(c, 0, 0.0, 0.0, 1, 10.0), fmi3Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<Toy>(c), fmi3Status::OK);
        assert_eq!(set_u(c, 1.0), fmi3Status::OK);
        let s = step(c, 0.0, 0.5);
        assert_eq!((s.status, s.terminate, s.last), (fmi3Status::OK, false, 0.5));
        let (vrs, mut values) = ([VR_X, N_VARS], [0.0; 2]);
        assert_eq!(ffi::get_float64::<Toy>(c, vrs.as_ptr(), 2, values.as_mut_ptr(), 2), fmi3Status::OK);
        assert_eq!(values, [1.0 - (-0.5f64).exp(), 0.5], "x, then time (one past the last vr)");
        // a step past the stop time of fmi3EnterInitializationMode is refused
        assert_eq!(step(c, 0.5, 20.0).status, fmi3Status::Error);
        assert!(log.has("ends after stopTime 10 set by fmi3EnterInitializationMode"));
        // the model ends the simulation: fmi3Discard, terminateSimulation, at the step's start
        assert_eq!(set_u(c, TERMINATE_INPUT), fmi3Status::OK);
        let s = step(c, 0.5, 0.5);
        assert_eq!((s.status, s.terminate, s.last), (fmi3Status::Discard, true, 0.5));
        assert_eq!(step(c, 0.5, 0.5).status, fmi3Status::Error);
        assert!(log.has("not allowed in state StepDiscarded"));
        assert_eq!(ffi::terminate::<Toy>(c), fmi3Status::OK);
        // a panic in the model: fmi3Error, logged, the error state; fmi3Reset recovers
        assert_eq!(ffi::reset::<Toy>(c), fmi3Status::OK);
        assert_eq!(ffi::enter_initialization_mode::<Toy>(c, 0, 0.0, 0.0, 0, 0.0), fmi3Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<Toy>(c), fmi3Status::OK);
        assert_eq!(set_u(c, PANIC_INPUT), fmi3Status::OK);
        assert_eq!(step(c, 0.0, 0.1).status, fmi3Status::Error);
        assert!(log.has("internal error (toy panics on purpose"), "{:?}", log.0.lock().unwrap());
        assert_eq!(set_u(c, 1.0), fmi3Status::Error, "nothing but reset, states and reads in the error state");
        assert!(log.has("fmi3SetFloat64: not allowed in state Error"));
        assert_eq!(ffi::reset::<Toy>(c), fmi3Status::OK);
        assert_eq!(ffi::enter_initialization_mode::<Toy>(c, 0, 0.0, 0.0, 0, 0.0), fmi3Status::OK);
        ffi::free_instance::<Toy>(c);
        assert!(!log.0.lock().unwrap().iter().any(|(status, _)| *status == fmi3Status::Fatal as c_int));
    }
}

#[test]
fn refusals_at_instantiation_and_of_the_other_api() {
    unsafe {
        let log = Log::default();
        assert!(instantiate(&log, true).is_null());
        assert!(log.has("eventModeUsed is true"));
        let name = CString::new("me").unwrap();
        let me = ffi::instantiate_model_exchange::<Toy>(
            name.as_ptr(),
            token().as_ptr(),
            ptr::null(),
            0,
            0,
            log.env(),
            Some(collect),
        );
        assert!(me.is_null() && log.has("implements Co-Simulation only"), "a model without continuous states");
        let c = instantiate(&log, false);
        // the 2.0 functions refuse a 3.0 instance
        assert_eq!(fmi2::ffi::terminate::<Toy>(c), fmi2::ctypes::fmi2Status::Error);
        let mut s: *mut c_void = ptr::null_mut();
        assert_eq!(ffi::get_fmu_state::<Toy>(c, &mut s), fmi3Status::OK);
        assert_eq!(ffi::set_fmu_state::<Toy>(c, s), fmi3Status::OK);
        assert_eq!(ffi::free_fmu_state::<Toy>(c, &mut s), fmi3Status::OK);
        assert!(s.is_null());
        assert_eq!(ffi::set_fmu_state::<Toy>(c, ptr::null_mut()), fmi3Status::Error);
        assert!(log.has("fmi3SetFMUState: FMUState is NULL"));
        // Int32 for an Integer, not for a Float64; nValues must match
        let (mode, mut value) = (VR_MODE, 0i32);
        assert_eq!(ffi::get_int32::<Toy>(c, &mode, 1, &mut value, 1), fmi3Status::Error, "not in Instantiated");
        assert_eq!(ffi::enter_initialization_mode::<Toy>(c, 0, 0.0, 0.0, 0, 0.0), fmi3Status::OK);
        assert_eq!(ffi::get_int32::<Toy>(c, &mode, 1, &mut value, 1), fmi3Status::OK);
        assert_eq!(ffi::get_int32::<Toy>(c, &VR_U, 1, &mut value, 1), fmi3Status::Error);
        assert!(log.has("value reference 0 is 'u', a Float64, not a Int32"));
        assert_eq!(ffi::get_int32::<Toy>(c, &mode, 1, &mut value, 2), fmi3Status::Error);
        assert!(log.has("nValues = 2 differs from nValueReferences = 1"));
        assert_eq!(ffi::unsupported::<Toy>(c, "fmi3EnterEventMode", "hasEventMode is false"), fmi3Status::Error);
        assert!(log.has("fmi3EnterEventMode is not supported: hasEventMode is false"));
        ffi::free_instance::<Toy>(c);
    }
}

#[test]
fn the_description_is_fmi3_and_has_the_2_0_token() {
    let w = fmi3::description::written::<Toy>();
    let w = w.as_ref().as_ref().unwrap();
    let two = fmi2::description::written::<Toy>();
    assert_eq!(w.token, two.as_ref().as_ref().unwrap().guid);
    assert_eq!(w.time_vr, N_VARS);
    for needle in [
        "fmiVersion=\"3.0\"",
        "<Float64 name=\"u\" valueReference=\"0\"",
        "<Int32 name=\"mode\"",
        "<Boolean name=\"hold\"",
        "<String name=\"label\"",
        "<Output valueReference=\"8\" dependencies=\"0\"/>",
    ] {
        assert!(w.xml.contains(needle), "missing {needle} in\n{}", w.xml);
    }
}

// --- Model Exchange --------------------------------------------------------------------------

use lag::Lag;

/// A Model Exchange instance of the lag (`me = false`: Co-Simulation), NULL if refused.
unsafe fn lag_instance(log: &Log, me: bool) -> fmi3Instance {
    let w = fmi3::description::written::<Lag>();
    let token = CString::new(w.as_ref().as_ref().unwrap().token.clone()).unwrap();
    let name = c"lag3";
    if me {
        ffi::instantiate_model_exchange::<Lag>(
            name.as_ptr(),
            token.as_ptr(),
            ptr::null(),
            0,
            0,
            log.env(),
            Some(collect),
        )
    } else {
        ffi::instantiate_co_simulation::<Lag>(
            name.as_ptr(),
            token.as_ptr(),
            ptr::null(),
            0,
            0,
            0,
            0,
            ptr::null(),
            0,
            log.env(),
            Some(collect),
            None,
        )
    }
}

/// `fmi3UpdateDiscreteStates`' six results, or its status.
unsafe fn update(c: fmi3Instance) -> Result<[f64; 6], fmi3Status> {
    let (mut a, mut b, mut d, mut e, mut f, mut t) = (9u8, 9u8, 9u8, 9u8, 9u8, f64::NAN);
    match ffi::update_discrete_states::<Lag>(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut t) {
        fmi3Status::OK => Ok([a.into(), b.into(), d.into(), e.into(), f.into(), t]),
        s => Err(s),
    }
}

#[test]
fn model_exchange_through_its_modes() {
    unsafe {
        let log = Log::default();
        let c = lag_instance(&log, true);
        assert!(!c.is_null());
        let mut n = 9usize;
        assert_eq!(ffi::get_number_of::<Lag>(c, &mut n, true), fmi3Status::OK);
        assert_eq!(n, 1);
        assert_eq!(ffi::get_number_of::<Lag>(c, &mut n, false), fmi3Status::OK);
        assert_eq!(n, 0);
        let mut nominal = [0.0];
        assert_eq!(ffi::get_nominals::<Lag>(c, nominal.as_mut_ptr(), 1), fmi3Status::OK);
        assert_eq!(nominal, [2.0]);
        assert_eq!(ffi::enter_initialization_mode::<Lag>(c, 0, 0.0, 0.0, 0, 0.0), fmi3Status::OK);
        assert_eq!(ffi::enter_continuous_time_mode::<Lag>(c), fmi3Status::Error);
        assert!(log.has("fmi3EnterContinuousTimeMode: not allowed in state InitializationMode"));
        assert_eq!(ffi::exit_initialization_mode::<Lag>(c), fmi3Status::OK);
        // Event Mode: the iteration ends at once and asks for nothing
        assert_eq!(update(c), Ok([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
        assert_eq!(ffi::enter_continuous_time_mode::<Lag>(c), fmi3Status::OK);
        assert_eq!(ffi::set_time::<Lag>(c, 0.25), fmi3Status::OK);
        assert_eq!(ffi::set_continuous_states::<Lag>(c, [0.4].as_ptr(), 1), fmi3Status::OK);
        let (mut x, mut dx) = ([0.0], [0.0]);
        assert_eq!(ffi::get_continuous::<Lag>(c, x.as_mut_ptr(), 1, false), fmi3Status::OK);
        assert_eq!(ffi::get_continuous::<Lag>(c, dx.as_mut_ptr(), 1, true), fmi3Status::OK);
        assert_eq!((x, dx), ([0.4], [(1.0 - 0.4) / 0.5]));
        assert_eq!(ffi::get_event_indicators::<Lag>(c, ptr::null_mut(), 0), fmi3Status::OK);
        // the output is the state, and time the one set
        let (vrs, mut y) = ([2, 4], [0.0; 2]);
        assert_eq!(ffi::get_float64::<Lag>(c, vrs.as_ptr(), 2, y.as_mut_ptr(), 2), fmi3Status::OK);
        assert_eq!(y, [0.4, 0.25]);
        let (mut event, mut terminate) = (1u8, 1u8);
        assert_eq!(ffi::completed_integrator_step::<Lag>(c, 1, &mut event, &mut terminate), fmi3Status::OK);
        assert_eq!((event, terminate), (0, 0));
        // an input in Continuous-Time Mode, a tunable parameter... none here: T is fixed
        assert_eq!(ffi::set_float64::<Lag>(c, [0].as_ptr(), 1, [2.0].as_ptr(), 1), fmi3Status::OK);
        assert_eq!(ffi::get_continuous::<Lag>(c, dx.as_mut_ptr(), 1, true), fmi3Status::OK);
        assert_eq!(dx, [(2.0 - 0.4) / 0.5]);
        // FMU states keep the mode and the state
        let mut s: *mut c_void = ptr::null_mut();
        assert_eq!(ffi::get_fmu_state::<Lag>(c, &mut s), fmi3Status::OK);
        assert_eq!(ffi::enter_event_mode::<Lag>(c), fmi3Status::OK);
        assert_eq!(ffi::set_fmu_state::<Lag>(c, s), fmi3Status::OK);
        assert_eq!(ffi::set_continuous_states::<Lag>(c, [0.5].as_ptr(), 1), fmi3Status::OK, "back in CT mode");
        // a Co-Simulation instance refuses that state
        let cs = lag_instance(&log, false);
        assert_eq!(ffi::set_fmu_state::<Lag>(cs, s), fmi3Status::Error);
        assert!(log.has("it is a state of Model Exchange"));
        assert_eq!(ffi::free_fmu_state::<Lag>(c, &mut s), fmi3Status::OK);
        assert_eq!(ffi::enter_event_mode::<Lag>(c), fmi3Status::OK);
        assert_eq!(ffi::terminate::<Lag>(c), fmi3Status::OK);
        assert_eq!(ffi::get_continuous::<Lag>(c, x.as_mut_ptr(), 1, false), fmi3Status::OK, "readable when terminated");
        assert_eq!(ffi::reset::<Lag>(c), fmi3Status::OK);
        assert_eq!(ffi::enter_initialization_mode::<Lag>(c, 0, 0.0, 0.0, 0, 0.0), fmi3Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<Lag>(c), fmi3Status::OK);
        assert_eq!(update(c), Ok([0.0; 6]), "still Model Exchange after fmi3Reset");
        ffi::free_instance::<Lag>(c);
        ffi::free_instance::<Lag>(cs);
        assert!(!log.0.lock().unwrap().iter().any(|(status, _)| *status == fmi3Status::Fatal as c_int));
    }
}

#[test]
fn model_exchange_refusals_name_their_reason() {
    unsafe {
        let log = Log::default();
        let c = lag_instance(&log, true);
        let mut dx = [0.0];
        let expect = |status: fmi3Status, needle: &str| {
            assert_eq!(status, fmi3Status::Error, "{needle}");
            assert!(log.has(needle), "no '{needle}' in {:?}", log.0.lock().unwrap());
        };
        expect(
            ffi::get_continuous::<Lag>(c, dx.as_mut_ptr(), 1, true),
            "fmi3GetContinuousStateDerivatives: not allowed in state Instantiated",
        );
        expect(ffi::set_time::<Lag>(c, 0.0), "fmi3SetTime: not allowed in state Instantiated");
        assert_eq!(ffi::enter_initialization_mode::<Lag>(c, 0, 0.0, 0.0, 0, 0.0), fmi3Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<Lag>(c), fmi3Status::OK);
        expect(ffi::set_continuous_states::<Lag>(c, [1.0].as_ptr(), 1), "call fmi3EnterContinuousTimeMode first");
        expect(ffi::enter_event_mode::<Lag>(c), "fmi3EnterEventMode: not allowed in state EventMode");
        let (mut event, mut last) = (0u8, 0.0);
        expect(
            ffi::do_step::<Lag>(c, 0.0, 0.1, 1, &mut event, &mut event.clone(), &mut event.clone(), &mut last),
            "fmi3DoStep: this instance was instantiated for Model Exchange",
        );
        let (mut a, mut t) = (0u8, 0.0);
        expect(
            ffi::update_discrete_states::<Lag>(
                c,
                &mut a,
                &mut a.clone(),
                ptr::null_mut(),
                &mut a.clone(),
                &mut a.clone(),
                &mut t,
            ),
            "argument 'nominalsOfContinuousStatesChanged' is NULL",
        );
        assert_eq!(ffi::enter_continuous_time_mode::<Lag>(c), fmi3Status::OK);
        expect(
            ffi::update_discrete_states::<Lag>(
                c,
                &mut a,
                &mut a.clone(),
                &mut a.clone(),
                &mut a.clone(),
                &mut a.clone(),
                &mut t,
            ),
            "call fmi3EnterEventMode first",
        );
        expect(
            ffi::set_continuous_states::<Lag>(c, [f64::NAN].as_ptr(), 1),
            "fmi3SetContinuousStates: state 0 ('x') = NaN rejected",
        );
        expect(
            ffi::set_continuous_states::<Lag>(c, ptr::null(), 1),
            "argument 'continuousStates' is NULL but nContinuousStates = 1",
        );
        expect(
            ffi::set_continuous_states::<Lag>(c, [1.0, 2.0].as_ptr(), 2),
            "nContinuousStates = 2, but this model has 1 continuous states",
        );
        expect(
            ffi::get_continuous::<Lag>(c, dx.as_mut_ptr(), 0, true),
            "fmi3GetContinuousStateDerivatives: nContinuousStates = 0",
        );
        expect(ffi::get_nominals::<Lag>(c, ptr::null_mut(), 1), "argument 'nominals' is NULL");
        expect(
            ffi::get_event_indicators::<Lag>(c, dx.as_mut_ptr(), 1),
            "fmi3GetEventIndicators: nEventIndicators = 1, but this model has no event indicators",
        );
        expect(ffi::set_time::<Lag>(c, f64::NAN), "fmi3SetTime: time NaN is not finite");
        expect(
            ffi::get_number_of::<Lag>(c, ptr::null_mut(), true),
            "fmi3GetNumberOfContinuousStates: argument 'nContinuousStates' is NULL",
        );
        let (mut e, mut te) = (0u8, 0u8);
        expect(
            ffi::completed_integrator_step::<Lag>(c, 1, ptr::null_mut(), &mut te),
            "argument 'enterEventMode' is NULL",
        );
        expect(
            ffi::set_float64::<Lag>(c, [1].as_ptr(), 1, [1.0].as_ptr(), 1),
            "fmi3SetFloat64: cannot set 'T' in state ContinuousTimeMode",
        );
        assert_eq!(ffi::completed_integrator_step::<Lag>(c, 1, &mut e, &mut te), fmi3Status::OK, "still usable");
        // NULL instances: refused, nothing to log through
        assert_eq!(ffi::set_time::<Lag>(ptr::null_mut(), 0.0), fmi3Status::Error);
        assert_eq!(ffi::get_number_of::<Lag>(ptr::null_mut(), &mut 0, true), fmi3Status::Error);
        // a 2.0 function on a 3.0 ME instance
        assert_eq!(fmi2::ffi::set_time::<Lag>(c, 0.0), fmi2::ctypes::fmi2Status::Error);
        ffi::free_instance::<Lag>(c);
        // the ME functions on a Co-Simulation instance
        let cs = lag_instance(&log, false);
        expect(
            ffi::enter_event_mode::<Lag>(cs),
            "fmi3EnterEventMode is not supported: hasEventMode is false: this FMU has no Event Mode in Co-Simulation",
        );
        expect(
            ffi::get_nominals::<Lag>(cs, dx.as_mut_ptr(), 1),
            "fmi3GetNominalsOfContinuousStates: this instance was instantiated for Co-Simulation, not Model Exchange",
        );
        expect(ffi::get_number_of::<Lag>(cs, &mut 0, true), "instantiated for Co-Simulation");
        ffi::free_instance::<Lag>(cs);
        // instantiation: a wrong token, an empty name
        let bad = ffi::instantiate_model_exchange::<Lag>(
            c"x".as_ptr(),
            c"{nope}".as_ptr(),
            ptr::null(),
            0,
            0,
            log.env(),
            Some(collect),
        );
        assert!(bad.is_null() && log.has("fmi3InstantiateModelExchange: instantiationToken mismatch"));
        let token = CString::new(fmi3::description::written::<Lag>().as_ref().as_ref().unwrap().token.clone()).unwrap();
        let bad = ffi::instantiate_model_exchange::<Lag>(
            c"".as_ptr(),
            token.as_ptr(),
            ptr::null(),
            0,
            0,
            log.env(),
            Some(collect),
        );
        assert!(bad.is_null() && log.has("fmi3InstantiateModelExchange: instanceName is empty"));
    }
}

#[test]
fn the_model_exchange_description() {
    let w = fmi3::description::written::<Lag>();
    let xml = &w.as_ref().as_ref().unwrap().xml;
    for needle in [
        "<ModelExchange modelIdentifier=\"Lag\"",
        "<CoSimulation modelIdentifier=\"Lag\"",
        "<Float64 name=\"der_x\" valueReference=\"3\"",
        "derivative=\"2\"",
        "<Output valueReference=\"2\" dependencies=\"\"/>",
        "<ContinuousStateDerivative valueReference=\"3\"/>",
        "<InitialUnknown valueReference=\"3\"",
    ] {
        assert!(xml.contains(needle), "missing {needle} in\n{xml}");
    }
    let toy = fmi3::description::written::<Toy>();
    assert!(!toy.as_ref().as_ref().unwrap().xml.contains("<ModelExchange"), "no states, no Model Exchange");
}
