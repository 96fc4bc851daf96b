//! Support shared by the ABI tests of the FMI layer, exercised the way an importer does: a toy
//! model is exported with `export_fmi2!` into the test binary, and the tests call the exported
//! `extern "C"` symbols (declared below in an `extern "C"` block, resolved by the linker against
//! the `#[no_mangle]` definitions the macro generates) and, in a few places, the generic
//! `fmi2::ffi::*::<Toy>` functions behind them.
//!
//! Every test owns its instances and its own log collector, reached through
//! `componentEnvironment`, so tests running in parallel never see each
//! other's messages.

#![allow(dead_code, non_snake_case, clippy::missing_safety_doc)]

use fmi2::ctypes::{
    fmi2CallbackFunctions, fmi2CallbackLogger, fmi2Component, fmi2ComponentEnvironment, fmi2FMUstate, fmi2Status,
    fmi2String, fmi2ValueReference,
};
use fmi2::model_description::DefaultExperiment;
use fmi2::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};
use std::ffi::{c_void, CStr, CString};
use std::os::raw::{c_char, c_int};
use std::ptr;
use std::sync::Mutex;

// ---------------------------------------------------------------------------
// The toy model: a first-order lag x' = (u - x) / T.
// ---------------------------------------------------------------------------

#[derive(Clone, Serialize, Deserialize, Debug, PartialEq)]
pub struct Toy {
    pub u: f64,
    pub t: f64,
    pub gain: f64,
    /// 0: exact discretization, 1: forward Euler.
    pub mode: i32,
    /// When true the state is frozen.
    pub hold: bool,
    pub label: String,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

pub const VR_U: u32 = 0;
pub const VR_T: u32 = 1;
pub const VR_GAIN: u32 = 2;
pub const VR_MODE: u32 = 3;
pub const VR_HOLD: u32 = 4;
pub const VR_LABEL: u32 = 5;
pub const VR_X: u32 = 6;
pub const VR_Y: u32 = 7;
pub const VR_Z: u32 = 8;
pub const N_VARS: u32 = 9;

/// `do_step` panics for this input value (to test panic catching).
pub const PANIC_INPUT: f64 = 4242.0;
/// `do_step` refuses inputs above this (to test fmi2Discard).
pub const U_LIMIT: f64 = 1e6;
/// The toy refuses longer steps with fmi2Error (a model-declared bound on the work of one call).
pub const MAX_STEP: f64 = 1e3;
/// `do_step` asks to end the simulation for this input value ([`fmi2::ModelError::Terminate`]).
pub const TERMINATE_INPUT: f64 = 777.0;
/// `do_step` completes with a warning for this input value ([`fmi2::Context::warn`]).
pub const WARN_INPUT: f64 = 555.0;
/// The toy's own check of its parameters as a whole, at `fmi2ExitInitializationMode` and when the
/// tunable `gain` is set while running: `|gain| T` must not exceed this (`gain` has no declared
/// range, so only the model refuses it).
pub const GAIN_T_LIMIT: f64 = 1e7;
/// The toy's own log category: one debug message per step.
pub const LOG_TOY_STEPS: &str = "logToySteps";

/// The toy's engine: a count of the steps taken since `fmi2ExitInitializationMode`.
#[derive(Clone, Serialize, Deserialize, Debug, Default, PartialEq)]
pub struct ToyRun {
    pub steps: u32,
}

thread_local! {
    /// How many preview engines this thread's instances built (each test runs on its own thread).
    pub static PREVIEWS: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
}

impl Model for Toy {
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "Toy",
            model_identifier: "Toy",
            description: "First-order lag for the ABI tests of the fmi2 layer",
            author: "fmi2 tests",
            version: "1.0",
            copyright: "",
            license: "",
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, step_size: 0.1 },
        }
    }

    fn variables() -> Vec<Variable<Self>> {
        vec![
            Variable::<Toy>::input("u", "Input of the lag", None, |m| m.u, |m, v| m.u = v),
            Variable::<Toy>::parameter("T", "Time constant", Some("s"), |m| m.t, |m, v| m.t = v)
                .range(Some(1e-6), None),
            Variable::<Toy>::parameter("gain", "Output gain of y", None, |m| m.gain, |m, v| m.gain = v).tunable(),
            Variable::<Toy>::integer_parameter("mode", "0: exact, 1: forward Euler", |m| m.mode, |m, v| m.mode = v)
                .range(Some(0.0), Some(1.0)),
            Variable::<Toy>::boolean_parameter("hold", "Freeze the state", |m| m.hold, |m, v| m.hold = v),
            Variable::<Toy>::string_parameter(
                "label",
                "A non-empty label",
                |m| m.label.clone(),
                |m, v| {
                    if v.is_empty() {
                        Err("label must not be empty".into())
                    } else if v.contains('!') {
                        Err(format!("label {v} must not contain '!'"))
                    } else {
                        m.label = v.to_string();
                        Ok(())
                    }
                },
            ),
            Variable::<Toy>::output("x", "State of the lag", None, |m| m.x).depends_on(&[]),
            Variable::<Toy>::output("y", "gain * x", None, |m| m.y).depends_on(&[]),
            Variable::<Toy>::output("z", "x + u (direct feedthrough)", None, |m| m.z).depends_on(&["u"]),
        ]
    }

    fn new() -> Self {
        Toy { u: 0.0, t: 1.0, gain: 2.0, mode: 0, hold: false, label: "toy".into(), x: 0.0, y: 0.0, z: 0.0 }
    }

    type Running = ToyRun;

    fn log_categories() -> &'static [(&'static str, &'static str)] {
        &[(LOG_TOY_STEPS, "Each step of the toy (debug)")]
    }

    fn start(&mut self, _ctx: &fmi2::Context) -> Result<ToyRun, fmi2::ModelError> {
        if self.t > 1e6 {
            return Err(fmi2::ModelError::Error(format!(
                "parameter 'T' = {} s is outside its allowed range [1e-6, 1e6] s",
                self.t
            )));
        }
        self.check_gain()?;
        Ok(ToyRun::default())
    }

    fn retune(&mut self, _running: &mut ToyRun, _ctx: &fmi2::Context) -> Result<(), fmi2::ModelError> {
        self.check_gain()
    }

    fn preview(&self, _ctx: &fmi2::Context) -> Option<ToyRun> {
        PREVIEWS.with(|n| n.set(n.get() + 1));
        Some(ToyRun::default())
    }

    fn initial_outputs(&mut self, preview: Option<&ToyRun>, _ctx: &fmi2::Context) {
        assert!(preview.is_some(), "the toy always has a preview engine");
        self.y = self.gain * self.x;
        self.z = self.x + self.u;
    }

    fn do_step(&mut self, running: &mut ToyRun, ctx: &fmi2::Context, step: f64) -> Result<(), fmi2::ModelError> {
        let time = ctx.time();
        if self.u == PANIC_INPUT {
            panic!("toy panics on purpose at t = {time}");
        }
        if self.u > U_LIMIT {
            return Err(format!("input u = {} exceeds 100% of its limit {U_LIMIT}", self.u).into());
        }
        if step > MAX_STEP {
            return Err(fmi2::ModelError::Error(format!("the largest step accepted is {MAX_STEP} s")));
        }
        if self.u == TERMINATE_INPUT {
            return Err(fmi2::ModelError::Terminate(format!("u = {TERMINATE_INPUT} ends the run")));
        }
        if self.u == WARN_INPUT {
            ctx.warn(&format!("u = {WARN_INPUT} at t = {time} is suspicious"));
        }
        running.steps += 1;
        if ctx.logs(LOG_TOY_STEPS) {
            ctx.log(LOG_TOY_STEPS, &format!("step {} from t = {time} by {step} s", running.steps));
        }
        if !self.hold {
            self.x += match self.mode {
                0 => (self.u - self.x) * (1.0 - (-step / self.t).exp()),
                _ => step * (self.u - self.x) / self.t,
            };
        }
        Ok(())
    }

    fn update_outputs(&mut self, _running: &ToyRun, _ctx: &fmi2::Context) {
        self.y = self.gain * self.x;
        self.z = self.x + self.u;
    }

    fn validate_state(&self, _running: Option<&ToyRun>) -> Result<(), String> {
        fmi2::finite::all_finite("toy", self)?;
        if self.label.is_empty() || self.label.contains('!') {
            return Err(format!("label {:?} is not one its setter accepts", self.label));
        }
        Ok(())
    }
}

impl Toy {
    /// `|gain| T` within [`GAIN_T_LIMIT`].
    fn check_gain(&self) -> Result<(), fmi2::ModelError> {
        if self.gain.abs() * self.t > GAIN_T_LIMIT {
            return Err(fmi2::ModelError::Error(format!(
                "parameter 'gain' = {} with 'T' = {} s: |gain| T must not exceed {GAIN_T_LIMIT} s",
                self.gain, self.t
            )));
        }
        Ok(())
    }
}

fmi2::export_fmi2!(Toy);

// ---------------------------------------------------------------------------
// The exported C symbols, as an importer sees them.
// ---------------------------------------------------------------------------

extern "C" {
    pub fn fmi2GetTypesPlatform() -> *const c_char;
    pub fn fmi2GetVersion() -> *const c_char;
    pub fn fmi2SetDebugLogging(c: fmi2Component, on: c_int, n: usize, cats: *const fmi2String) -> fmi2Status;
    pub fn fmi2Instantiate(
        name: fmi2String,
        kind: c_int,
        guid: fmi2String,
        resources: fmi2String,
        functions: *const fmi2CallbackFunctions,
        visible: c_int,
        logging_on: c_int,
    ) -> fmi2Component;
    pub fn fmi2FreeInstance(c: fmi2Component);
    pub fn fmi2SetupExperiment(
        c: fmi2Component,
        tol_defined: c_int,
        tol: f64,
        start: f64,
        stop_defined: c_int,
        stop: f64,
    ) -> fmi2Status;
    pub fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status;
    pub fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status;
    pub fn fmi2Terminate(c: fmi2Component) -> fmi2Status;
    pub fn fmi2Reset(c: fmi2Component) -> fmi2Status;
    pub fn fmi2GetReal(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut f64) -> fmi2Status;
    pub fn fmi2GetInteger(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut c_int) -> fmi2Status;
    pub fn fmi2GetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut c_int) -> fmi2Status;
    pub fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2String) -> fmi2Status;
    pub fn fmi2SetReal(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const f64) -> fmi2Status;
    pub fn fmi2SetInteger(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const c_int) -> fmi2Status;
    pub fn fmi2SetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const c_int) -> fmi2Status;
    pub fn fmi2SetString(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const fmi2String)
        -> fmi2Status;
    pub fn fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status;
    pub fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status;
    pub fn fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status;
    pub fn fmi2SerializedFMUstateSize(c: fmi2Component, s: fmi2FMUstate, size: *mut usize) -> fmi2Status;
    pub fn fmi2SerializeFMUstate(c: fmi2Component, s: fmi2FMUstate, bytes: *mut c_char, size: usize) -> fmi2Status;
    pub fn fmi2DeSerializeFMUstate(
        c: fmi2Component,
        bytes: *const c_char,
        size: usize,
        s: *mut fmi2FMUstate,
    ) -> fmi2Status;
    pub fn fmi2GetDirectionalDerivative(
        c: fmi2Component,
        u: *const fmi2ValueReference,
        nu: usize,
        k: *const fmi2ValueReference,
        nk: usize,
        dk: *const f64,
        du: *mut f64,
    ) -> fmi2Status;
    pub fn fmi2SetRealInputDerivatives(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        order: *const c_int,
        v: *const f64,
    ) -> fmi2Status;
    pub fn fmi2GetRealOutputDerivatives(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        order: *const c_int,
        v: *mut f64,
    ) -> fmi2Status;
    pub fn fmi2DoStep(c: fmi2Component, t: f64, h: f64, no_set_prior: c_int) -> fmi2Status;
    pub fn fmi2CancelStep(c: fmi2Component) -> fmi2Status;
    pub fn fmi2GetStatus(c: fmi2Component, kind: c_int, v: *mut fmi2Status) -> fmi2Status;
    pub fn fmi2GetRealStatus(c: fmi2Component, kind: c_int, v: *mut f64) -> fmi2Status;
    pub fn fmi2GetIntegerStatus(c: fmi2Component, kind: c_int, v: *mut c_int) -> fmi2Status;
    pub fn fmi2GetBooleanStatus(c: fmi2Component, kind: c_int, v: *mut c_int) -> fmi2Status;
    pub fn fmi2GetStringStatus(c: fmi2Component, kind: c_int, v: *mut fmi2String) -> fmi2Status;
    pub fn fmi2rsModelDescription(buf: *mut c_char, len: usize) -> usize;
}

/// `fmi2StatusKind`.
pub const DO_STEP_STATUS: c_int = 0;
pub const PENDING_STATUS: c_int = 1;
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
pub const TERMINATED: c_int = 3;

#[allow(unused_imports)]
pub use fmi2Status::{Discard, Error, OK};

// ---------------------------------------------------------------------------
// The importer side: a per-test log collector and an instance wrapper.
// ---------------------------------------------------------------------------

#[derive(Clone, Debug)]
pub struct Entry {
    pub instance: String,
    pub status: fmi2Status,
    pub category: String,
    pub message: String,
}

#[derive(Default)]
pub struct Log {
    entries: Mutex<Vec<Entry>>,
}

impl Log {
    pub fn take(&self) -> Vec<Entry> {
        std::mem::take(&mut *self.entries.lock().unwrap())
    }
}

pub unsafe fn lossy(p: *const c_char) -> String {
    if p.is_null() {
        "<NULL>".into()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

/// The logger callback. `fmi2CallbackLogger` is C-variadic
/// (`const char* message, ...`); the layer never passes variadic arguments,
/// so a plain five-argument function is called correctly on every supported
/// ABI (the fixed arguments are passed the same way). This is exactly what
/// ctypes-based importers such as fmpy do: they hand a non-variadic
/// CFUNCTYPE to the FMU. The message is therefore a printf format string:
/// a literal '%' arrives as "%%".
unsafe extern "C" fn collect(
    env: fmi2ComponentEnvironment,
    name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    let log = &*(env as *const Log);
    log.entries.lock().unwrap().push(Entry {
        instance: lossy(name),
        status,
        category: lossy(category),
        message: lossy(message),
    });
}

pub fn logger() -> fmi2CallbackLogger {
    type Plain = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
    // SAFETY: see `collect`: same fixed arguments, no variadic ones are ever passed.
    unsafe { std::mem::transmute::<Plain, fmi2CallbackLogger>(collect as Plain) }
}

/// Callbacks whose environment is `log`.
pub fn callbacks(log: &Log, with_logger: bool) -> Box<fmi2CallbackFunctions> {
    Box::new(fmi2CallbackFunctions {
        logger: with_logger.then(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    })
}

pub fn guid() -> String {
    fmi2::model_description::content_guid(&fmi2::description::model_description::<Toy>())
}

pub fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}

/// One instance with its own log. Field order matters for drop: the instance
/// is freed (in `Drop`) before the log and callbacks go away.
pub struct Fmu {
    pub c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
    pub log: Box<Log>,
}

impl Fmu {
    pub fn new(name: &str) -> Fmu {
        Self::with_logging(name, false)
    }

    pub fn with_logging(name: &str, logging_on: bool) -> Fmu {
        let log = Box::<Log>::default();
        let cb = callbacks(&log, true);
        let (n, g) = (cstr(name), cstr(&guid()));
        let c = unsafe { fmi2Instantiate(n.as_ptr(), 1, g.as_ptr(), ptr::null(), &*cb, 0, logging_on as c_int) };
        assert!(!c.is_null(), "instantiate failed: {:?}", log.take());
        let fmu = Fmu { c, _callbacks: cb, log };
        if logging_on {
            fmu.log.take();
        }
        fmu
    }

    /// Instantiated -> StepComplete at `start`, after setting `params` (vr, value).
    pub fn init_with(&self, start: f64, reals: &[(u32, f64)]) {
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, start, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
        }
        for &(vr, v) in reals {
            assert_eq!(self.set_real(&[vr], &[v]), OK, "{:?}", self.log.take());
        }
        unsafe { assert_eq!(fmi2ExitInitializationMode(self.c), OK, "{:?}", self.log.take()) };
    }

    pub fn init(&self) {
        self.init_with(0.0, &[]);
    }

    pub fn get_real(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    pub fn real(&self, vr: u32) -> f64 {
        let (s, v) = self.get_real(&[vr]);
        assert_eq!(s, OK, "fmi2GetReal({vr}): {:?}", self.log.take());
        v[0]
    }

    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        assert_eq!(vrs.len(), values.len());
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn set_integer(&self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        unsafe { fmi2SetInteger(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn integer(&self, vr: u32) -> i32 {
        let mut v = -1;
        assert_eq!(unsafe { fmi2GetInteger(self.c, &vr, 1, &mut v) }, OK);
        v
    }

    pub fn boolean(&self, vr: u32) -> bool {
        let mut v = -1;
        assert_eq!(unsafe { fmi2GetBoolean(self.c, &vr, 1, &mut v) }, OK);
        v != 0
    }

    pub fn set_strings(&self, vrs: &[u32], values: &[&str]) -> fmi2Status {
        let owned: Vec<CString> = values.iter().map(|s| cstr(s)).collect();
        let ptrs: Vec<fmi2String> = owned.iter().map(|s| s.as_ptr()).collect();
        unsafe { fmi2SetString(self.c, vrs.as_ptr(), vrs.len(), ptrs.as_ptr()) }
    }

    pub fn string(&self, vr: u32) -> String {
        let mut p: fmi2String = ptr::null();
        assert_eq!(unsafe { fmi2GetString(self.c, &vr, 1, &mut p) }, OK);
        unsafe { lossy(p) }
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }

    /// Takes the log and returns the single message logged, asserting its status.
    pub fn one_message(&self, status: fmi2Status) -> String {
        let entries = self.log.take();
        assert_eq!(entries.len(), 1, "expected exactly one message, got {entries:#?}");
        assert_eq!(entries[0].status, status, "{entries:#?}");
        entries[0].message.clone()
    }

    /// The outputs x, y, z.
    pub fn outputs(&self) -> Vec<f64> {
        let (s, v) = self.get_real(&[VR_X, VR_Y, VR_Z]);
        assert_eq!(s, OK);
        v
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

pub fn assert_contains(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(message.contains(p), "message {message:?} should contain {p:?}");
    }
}

/// Exact solution of one step of the lag.
pub fn exact_step(x: f64, u: f64, h: f64, t: f64) -> f64 {
    x + (u - x) * (1.0 - (-h / t).exp())
}
