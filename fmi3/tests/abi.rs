//! The FMI 3.0 layer through its C entry points, on the toy model of the `fmi2` layer's ABI
//! tests (exported with both `export_fmi2!` and `export_fmi3!` into this test binary, as the FMU
//! libraries are): a run, a model that ends the simulation, a panic caught at the boundary, the
//! call sequence, refusals, and the 3.0 description.

#[path = "../../fmi2/tests/abi/common.rs"]
mod common;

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
        let me =
            ffi::instantiate_other::<Toy>("fmi3InstantiateModelExchange", name.as_ptr(), 0, log.env(), Some(collect));
        assert!(me.is_null() && log.has("implements Co-Simulation only"));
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
