//! FMI 2.0 Model Exchange through the layer's generic entry points (`fmi2::ffi::*`), on a lag
//! `x' = (u - x) / T` that declares its one continuous state: the description, the state machine
//! (Event Mode, Continuous-Time Mode), states and derivatives, the refusals with their reasons,
//! and Co-Simulation of the same model alongside.

#![allow(clippy::missing_safety_doc)]

use fmi2::ctypes::*;
use fmi2::ffi;
use std::ffi::{c_void, CStr, CString};
use std::ptr;
use std::sync::Mutex;

use super::lag::Lag;

type M = Lag;

#[derive(Default)]
struct Log(Mutex<Vec<String>>);

unsafe extern "C" fn collect(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    _status: fmi2Status,
    _category: fmi2String,
    message: fmi2String,
) {
    let log = &*(env as *const Log);
    log.0.lock().unwrap().push(CStr::from_ptr(message).to_string_lossy().into_owned());
}

/// An instance of `kind` with its log (`c` NULL if refused).
struct Instance {
    c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
    log: Box<Log>,
}

impl Instance {
    fn new(kind: i32) -> Self {
        type Plain = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
        // SAFETY: the layer passes no variadic arguments (as in tests/common).
        let logger = unsafe { std::mem::transmute::<Plain, fmi2CallbackLogger>(collect as Plain) };
        let log = Box::<Log>::default();
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        });
        let guid = CString::new(fmi2::description::written::<M>().as_ref().as_ref().unwrap().guid.clone()).unwrap();
        let c = unsafe { ffi::instantiate::<M>(c"lag".as_ptr(), kind, guid.as_ptr(), ptr::null(), &*callbacks, 0, 0) };
        Instance { c, _callbacks: callbacks, log }
    }
    fn logged(&self, text: &str) -> bool {
        self.log.0.lock().unwrap().iter().any(|m| m.contains(text))
    }
    /// Through initialization into Event Mode (`ct`: on into Continuous-Time Mode).
    unsafe fn start(&self, ct: bool) {
        assert_eq!(ffi::setup_experiment::<M>(self.c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::OK);
        assert_eq!(ffi::enter_initialization_mode::<M>(self.c), fmi2Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<M>(self.c), fmi2Status::OK);
        let mut info = fmi2EventInfo::default();
        assert_eq!(ffi::new_discrete_states::<M>(self.c, &mut info), fmi2Status::OK);
        assert_eq!(info.new_discrete_states_needed, 0);
        if ct {
            assert_eq!(ffi::enter_continuous_time_mode::<M>(self.c), fmi2Status::OK);
        }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        unsafe { ffi::free_instance::<M>(self.c) }
    }
}

#[test]
fn the_description_offers_both_interfaces() {
    let md = fmi2::description::model_description::<M>();
    let me = md.model_exchange.as_ref().expect("a ModelExchange element");
    assert_eq!(me.model_identifier, md.co_simulation.model_identifier);
    assert_eq!(me.states, vec![(2, 3)]);
    let written = fmi2::description::written::<M>();
    let xml = &written.as_ref().as_ref().unwrap().xml;
    assert!(xml.contains("<ModelExchange modelIdentifier=\"Lag\""), "{xml}");
    assert!(xml.contains("derivative=\"3\""), "{xml}");
    assert!(xml.contains("<Derivatives>\n      <Unknown index=\"4\"/>"), "{xml}");
    fmi2::model_description::check_round_trip(&md).unwrap();
}

#[test]
fn the_solver_sets_time_and_states_and_reads_the_derivatives() {
    let i = Instance::new(FMI2_MODEL_EXCHANGE);
    assert!(!i.c.is_null());
    unsafe {
        let mut nominal = [0.0];
        assert_eq!(ffi::get_nominals::<M>(i.c, nominal.as_mut_ptr(), 1), fmi2Status::OK);
        assert_eq!(nominal, [2.0]);
        i.start(true);
        assert_eq!(ffi::set_time::<M>(i.c, 0.25), fmi2Status::OK);
        assert_eq!(ffi::set_continuous_states::<M>(i.c, [0.4].as_ptr(), 1), fmi2Status::OK);
        let (mut x, mut dx) = ([0.0], [0.0]);
        assert_eq!(ffi::get_continuous::<M>(i.c, x.as_mut_ptr(), 1, false), fmi2Status::OK);
        assert_eq!(ffi::get_continuous::<M>(i.c, dx.as_mut_ptr(), 1, true), fmi2Status::OK);
        assert_eq!((x, dx), ([0.4], [(1.0 - 0.4) / 0.5]));
        let mut y = [0.0];
        assert_eq!(ffi::get_real::<M>(i.c, [2].as_ptr(), 1, y.as_mut_ptr()), fmi2Status::OK);
        assert_eq!(y, [0.4], "the output is the state set");
        let (mut event, mut terminate) = (1, 1);
        assert_eq!(ffi::completed_integrator_step::<M>(i.c, 1, &mut event, &mut terminate), fmi2Status::OK);
        assert_eq!((event, terminate), (0, 0));
        assert_eq!(ffi::enter_event_mode::<M>(i.c), fmi2Status::OK);
        assert_eq!(ffi::terminate::<M>(i.c), fmi2Status::OK);
    }
}

#[test]
fn bad_calls_are_refused_with_a_reason() {
    let i = Instance::new(FMI2_MODEL_EXCHANGE);
    unsafe {
        let mut dx = [0.0];
        assert_eq!(ffi::get_continuous::<M>(i.c, dx.as_mut_ptr(), 1, true), fmi2Status::Error);
        assert!(i.logged("fmi2GetDerivatives: illegal call sequence"));
        i.start(false);
        assert_eq!(ffi::set_continuous_states::<M>(i.c, [1.0].as_ptr(), 1), fmi2Status::Error);
        assert!(i.logged("fmi2SetContinuousStates: illegal call sequence"));
        assert_eq!(ffi::do_step::<M>(i.c, 0.0, 0.1, 1), fmi2Status::Error);
        assert!(i.logged("fmi2DoStep: illegal call sequence"));
        assert_eq!(ffi::new_discrete_states::<M>(i.c, ptr::null_mut()), fmi2Status::Error);
        assert!(i.logged("'fmi2eventInfo' is NULL"));
        assert_eq!(ffi::enter_continuous_time_mode::<M>(i.c), fmi2Status::OK);
        assert_eq!(ffi::set_real::<M>(i.c, [0].as_ptr(), 1, [2.0].as_ptr()), fmi2Status::OK, "an input");
        assert_eq!(ffi::set_continuous_states::<M>(i.c, [f64::NAN].as_ptr(), 1), fmi2Status::Error);
        assert!(i.logged("state 0 ('x') = NaN rejected"));
        assert_eq!(ffi::set_continuous_states::<M>(i.c, ptr::null(), 1), fmi2Status::Error);
        assert!(i.logged("argument 'x' is NULL"));
        assert_eq!(ffi::get_continuous::<M>(i.c, dx.as_mut_ptr(), 2, true), fmi2Status::Error);
        assert!(i.logged("nx = 2, but this model has 1 continuous states"));
        assert_eq!(ffi::get_event_indicators::<M>(i.c, dx.as_mut_ptr(), 1), fmi2Status::Error);
        assert!(i.logged("ni = 1, but this model has no event indicators"));
        assert_eq!(ffi::set_time::<M>(i.c, f64::INFINITY), fmi2Status::Error);
        assert!(i.logged("fmi2SetTime: time inf is not finite"));
        assert_eq!(ffi::set_real::<M>(i.c, [1].as_ptr(), 1, [1.0].as_ptr()), fmi2Status::Error);
        assert!(i.logged("cannot set 'T'"));
        // a NULL instance: refused, nothing to log through
        assert_eq!(ffi::set_time::<M>(ptr::null_mut(), 0.0), fmi2Status::Error);
        // still usable
        assert_eq!(ffi::set_continuous_states::<M>(i.c, [0.5].as_ptr(), 1), fmi2Status::OK);
        assert_eq!(ffi::get_continuous::<M>(i.c, dx.as_mut_ptr(), 1, true), fmi2Status::OK);
        assert_eq!(dx, [(2.0 - 0.5) / 0.5]);
    }
}

#[test]
fn a_co_simulation_instance_of_the_same_model_steps_and_refuses_me_calls() {
    let i = Instance::new(FMI2_CO_SIMULATION);
    unsafe {
        assert_eq!(ffi::setup_experiment::<M>(i.c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::OK);
        assert_eq!(ffi::enter_initialization_mode::<M>(i.c), fmi2Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<M>(i.c), fmi2Status::OK);
        assert_eq!(ffi::do_step::<M>(i.c, 0.0, 0.5, 1), fmi2Status::OK);
        let mut dx = [0.0];
        assert_eq!(ffi::get_continuous::<M>(i.c, dx.as_mut_ptr(), 1, true), fmi2Status::Error);
        assert!(i.logged("instantiated for Co-Simulation, not Model Exchange"));
        let mut y = [0.0];
        assert_eq!(ffi::get_real::<M>(i.c, [2].as_ptr(), 1, y.as_mut_ptr()), fmi2Status::OK);
        assert!((y[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
    }
    let refused = Instance::new(7);
    assert!(refused.c.is_null());
    assert!(refused.logged("Co-Simulation (fmuType 1) and Model Exchange (fmuType 0)"));
}
