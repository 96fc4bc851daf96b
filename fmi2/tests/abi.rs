//! The C ABI of the FMI layer, exercised the way an importer does: a toy
//! model is exported with `export_fmi2!` into this very test binary, and the
//! tests call the exported `extern "C"` symbols (declared below in an
//! `extern "C"` block, resolved by the linker against the `#[no_mangle]`
//! definitions the macro generates) and, in a few places, the generic
//! `fmi2::ffi::*::<Toy>` functions behind them.
//!
//! Every test owns its instances and its own log collector, reached through
//! `componentEnvironment`, so tests running in parallel never see each
//! other's messages.

#![allow(non_snake_case, clippy::missing_safety_doc)]

use fmi2::ffi::{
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
struct Toy {
    u: f64,
    t: f64,
    gain: f64,
    /// 0: exact discretization, 1: forward Euler.
    mode: i32,
    /// When true the state is frozen.
    hold: bool,
    label: String,
    x: f64,
    y: f64,
    z: f64,
}

const VR_U: u32 = 0;
const VR_T: u32 = 1;
const VR_GAIN: u32 = 2;
const VR_MODE: u32 = 3;
const VR_HOLD: u32 = 4;
const VR_LABEL: u32 = 5;
const VR_X: u32 = 6;
const VR_Y: u32 = 7;
const VR_Z: u32 = 8;
const N_VARS: u32 = 9;

/// `do_step` panics for this input value (to test panic catching).
const PANIC_INPUT: f64 = 4242.0;
/// `do_step` refuses inputs above this (to test fmi2Discard).
const U_LIMIT: f64 = 1e6;
/// The toy refuses longer steps with fmi2Error (a model-declared bound on the work of one call).
const MAX_STEP: f64 = 1e3;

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

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        if self.t > 1e6 {
            return Err(format!("parameter 'T' = {} s is outside its allowed range [1e-6, 1e6] s", self.t));
        }
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64) -> Result<(), fmi2::StepError> {
        if self.u == PANIC_INPUT {
            panic!("toy panics on purpose at t = {time}");
        }
        if self.u > U_LIMIT {
            return Err(format!("input u = {} exceeds 100% of its limit {U_LIMIT}", self.u).into());
        }
        if step > MAX_STEP {
            return Err(fmi2::StepError::Refused(format!("the largest step accepted is {MAX_STEP} s")));
        }
        if !self.hold {
            self.x += match self.mode {
                0 => (self.u - self.x) * (1.0 - (-step / self.t).exp()),
                _ => step * (self.u - self.x) / self.t,
            };
        }
        Ok(())
    }

    fn update_outputs(&mut self) {
        self.y = self.gain * self.x;
        self.z = self.x + self.u;
    }

    fn validate_state(&self) -> Result<(), String> {
        fmi2::finite::all_finite("toy", self)?;
        if self.label.is_empty() || self.label.contains('!') {
            return Err(format!("label {:?} is not one its setter accepts", self.label));
        }
        Ok(())
    }
}

fmi2::export_fmi2!(Toy);

// ---------------------------------------------------------------------------
// The exported C symbols, as an importer sees them.
// ---------------------------------------------------------------------------

extern "C" {
    fn fmi2GetTypesPlatform() -> *const c_char;
    fn fmi2GetVersion() -> *const c_char;
    fn fmi2SetDebugLogging(c: fmi2Component, on: c_int, n: usize, cats: *const fmi2String) -> fmi2Status;
    fn fmi2Instantiate(
        name: fmi2String,
        kind: c_int,
        guid: fmi2String,
        resources: fmi2String,
        functions: *const fmi2CallbackFunctions,
        visible: c_int,
        logging_on: c_int,
    ) -> fmi2Component;
    fn fmi2FreeInstance(c: fmi2Component);
    fn fmi2SetupExperiment(
        c: fmi2Component,
        tol_defined: c_int,
        tol: f64,
        start: f64,
        stop_defined: c_int,
        stop: f64,
    ) -> fmi2Status;
    fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status;
    fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status;
    fn fmi2Terminate(c: fmi2Component) -> fmi2Status;
    fn fmi2Reset(c: fmi2Component) -> fmi2Status;
    fn fmi2GetReal(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut f64) -> fmi2Status;
    fn fmi2GetInteger(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut c_int) -> fmi2Status;
    fn fmi2GetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut c_int) -> fmi2Status;
    fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2String) -> fmi2Status;
    fn fmi2SetReal(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const f64) -> fmi2Status;
    fn fmi2SetInteger(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const c_int) -> fmi2Status;
    fn fmi2SetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const c_int) -> fmi2Status;
    fn fmi2SetString(c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const fmi2String) -> fmi2Status;
    fn fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status;
    fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status;
    fn fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status;
    fn fmi2SerializedFMUstateSize(c: fmi2Component, s: fmi2FMUstate, size: *mut usize) -> fmi2Status;
    fn fmi2SerializeFMUstate(c: fmi2Component, s: fmi2FMUstate, bytes: *mut c_char, size: usize) -> fmi2Status;
    fn fmi2DeSerializeFMUstate(c: fmi2Component, bytes: *const c_char, size: usize, s: *mut fmi2FMUstate)
        -> fmi2Status;
    fn fmi2GetDirectionalDerivative(
        c: fmi2Component,
        u: *const fmi2ValueReference,
        nu: usize,
        k: *const fmi2ValueReference,
        nk: usize,
        dk: *const f64,
        du: *mut f64,
    ) -> fmi2Status;
    fn fmi2SetRealInputDerivatives(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        order: *const c_int,
        v: *const f64,
    ) -> fmi2Status;
    fn fmi2GetRealOutputDerivatives(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        order: *const c_int,
        v: *mut f64,
    ) -> fmi2Status;
    fn fmi2DoStep(c: fmi2Component, t: f64, h: f64, no_set_prior: c_int) -> fmi2Status;
    fn fmi2CancelStep(c: fmi2Component) -> fmi2Status;
    fn fmi2GetStatus(c: fmi2Component, kind: c_int, v: *mut fmi2Status) -> fmi2Status;
    fn fmi2GetRealStatus(c: fmi2Component, kind: c_int, v: *mut f64) -> fmi2Status;
    fn fmi2GetIntegerStatus(c: fmi2Component, kind: c_int, v: *mut c_int) -> fmi2Status;
    fn fmi2GetBooleanStatus(c: fmi2Component, kind: c_int, v: *mut c_int) -> fmi2Status;
    fn fmi2GetStringStatus(c: fmi2Component, kind: c_int, v: *mut fmi2String) -> fmi2Status;
    fn fmi2rsModelDescription(buf: *mut c_char, len: usize) -> usize;
}

/// `fmi2StatusKind`.
const DO_STEP_STATUS: c_int = 0;
const PENDING_STATUS: c_int = 1;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

use fmi2Status::{Discard, Error, OK};

// ---------------------------------------------------------------------------
// The importer side: a per-test log collector and an instance wrapper.
// ---------------------------------------------------------------------------

#[derive(Clone, Debug)]
struct Entry {
    instance: String,
    status: fmi2Status,
    category: String,
    message: String,
}

#[derive(Default)]
struct Log {
    entries: Mutex<Vec<Entry>>,
}

impl Log {
    fn take(&self) -> Vec<Entry> {
        std::mem::take(&mut *self.entries.lock().unwrap())
    }
}

unsafe fn lossy(p: *const c_char) -> String {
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

fn logger() -> fmi2CallbackLogger {
    type Plain = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
    // SAFETY: see `collect`: same fixed arguments, no variadic ones are ever passed.
    unsafe { std::mem::transmute::<Plain, fmi2CallbackLogger>(collect as Plain) }
}

/// Callbacks whose environment is `log`.
fn callbacks(log: &Log, with_logger: bool) -> Box<fmi2CallbackFunctions> {
    Box::new(fmi2CallbackFunctions {
        logger: with_logger.then(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    })
}

fn guid() -> String {
    fmi2::model_description::content_guid(&fmi2::description::model_description::<Toy>())
}

fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}

/// One instance with its own log. Field order matters for drop: the instance
/// is freed (in `Drop`) before the log and callbacks go away.
struct Fmu {
    c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
    log: Box<Log>,
}

impl Fmu {
    fn new(name: &str) -> Fmu {
        Self::with_logging(name, false)
    }

    fn with_logging(name: &str, logging_on: bool) -> Fmu {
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
    fn init_with(&self, start: f64, reals: &[(u32, f64)]) {
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, start, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
        }
        for &(vr, v) in reals {
            assert_eq!(self.set_real(&[vr], &[v]), OK, "{:?}", self.log.take());
        }
        unsafe { assert_eq!(fmi2ExitInitializationMode(self.c), OK, "{:?}", self.log.take()) };
    }

    fn init(&self) {
        self.init_with(0.0, &[]);
    }

    fn get_real(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    fn real(&self, vr: u32) -> f64 {
        let (s, v) = self.get_real(&[vr]);
        assert_eq!(s, OK, "fmi2GetReal({vr}): {:?}", self.log.take());
        v[0]
    }

    fn set_real(&self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        assert_eq!(vrs.len(), values.len());
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn set_integer(&self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        unsafe { fmi2SetInteger(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn integer(&self, vr: u32) -> i32 {
        let mut v = -1;
        assert_eq!(unsafe { fmi2GetInteger(self.c, &vr, 1, &mut v) }, OK);
        v
    }

    fn boolean(&self, vr: u32) -> bool {
        let mut v = -1;
        assert_eq!(unsafe { fmi2GetBoolean(self.c, &vr, 1, &mut v) }, OK);
        v != 0
    }

    fn set_strings(&self, vrs: &[u32], values: &[&str]) -> fmi2Status {
        let owned: Vec<CString> = values.iter().map(|s| cstr(s)).collect();
        let ptrs: Vec<fmi2String> = owned.iter().map(|s| s.as_ptr()).collect();
        unsafe { fmi2SetString(self.c, vrs.as_ptr(), vrs.len(), ptrs.as_ptr()) }
    }

    fn string(&self, vr: u32) -> String {
        let mut p: fmi2String = ptr::null();
        assert_eq!(unsafe { fmi2GetString(self.c, &vr, 1, &mut p) }, OK);
        unsafe { lossy(p) }
    }

    fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }

    /// Takes the log and returns the single message logged, asserting its status.
    fn one_message(&self, status: fmi2Status) -> String {
        let entries = self.log.take();
        assert_eq!(entries.len(), 1, "expected exactly one message, got {entries:#?}");
        assert_eq!(entries[0].status, status, "{entries:#?}");
        entries[0].message.clone()
    }

    /// The outputs x, y, z.
    fn outputs(&self) -> Vec<f64> {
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

fn assert_contains(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(message.contains(p), "message {message:?} should contain {p:?}");
    }
}

/// Exact solution of one step of the lag.
fn exact_step(x: f64, u: f64, h: f64, t: f64) -> f64 {
    x + (u - x) * (1.0 - (-h / t).exp())
}

// ---------------------------------------------------------------------------
// Version, platform, model description.
// ---------------------------------------------------------------------------

#[test]
fn version_and_types_platform() {
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
        // The generic functions behind the symbols agree.
        assert_eq!(CStr::from_ptr(fmi2::ffi::version()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2::ffi::types_platform()).to_str().unwrap(), "default");
    }
}

#[test]
fn model_description_is_valid_and_its_guid_is_accepted() {
    let md = fmi2::description::model_description::<Toy>();
    let problems = fmi2::model_description::rules::check(&md);
    assert!(problems.is_empty(), "{problems:#?}");
    let xml = fmi2::model_description::to_xml(&md);
    let start = xml.find("guid=\"").expect("guid attribute") + 6;
    let end = start + xml[start..].find('"').unwrap();
    let xml_guid = &xml[start..end];
    assert_eq!(xml_guid, guid());
    for name in ["\"u\"", "\"T\"", "\"gain\"", "\"mode\"", "\"hold\"", "\"label\"", "\"x\"", "\"y\"", "\"z\""] {
        assert!(xml.contains(name), "{name} missing from the description");
    }

    // The GUID written into the XML is the one the binary accepts.
    let log = Log::default();
    let cb = callbacks(&log, true);
    let (n, g) = (cstr("md"), cstr(xml_guid));
    let c = unsafe { fmi2Instantiate(n.as_ptr(), 1, g.as_ptr(), ptr::null(), &*cb, 0, 0) };
    assert!(!c.is_null(), "{:?}", log.take());
    unsafe { fmi2FreeInstance(c) };
    assert!(log.take().is_empty());

    // The binary's own copy of the description (snprintf-style).
    unsafe {
        let len = fmi2rsModelDescription(ptr::null_mut(), 0);
        assert_eq!(len, xml.len());
        let mut buf = vec![0 as c_char; len + 1];
        assert_eq!(fmi2rsModelDescription(buf.as_mut_ptr(), buf.len()), len);
        assert_eq!(CStr::from_ptr(buf.as_ptr()).to_str().unwrap(), xml);
        let mut small = vec![1 as c_char; 11];
        assert_eq!(fmi2rsModelDescription(small.as_mut_ptr(), small.len()), len);
        assert_eq!(CStr::from_ptr(small.as_ptr()).to_str().unwrap(), &xml[..10]);
    }
}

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

#[test]
fn functions_refuse_a_null_instance() {
    unsafe {
        let c = ptr::null_mut();
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Error);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), Error);
        assert_eq!(fmi2Reset(c), Error);
        let mut v = 0.0;
        assert_eq!(fmi2GetReal(c, &VR_X, 1, &mut v), Error);
        fmi2FreeInstance(c); // a no-op
    }
}

#[test]
fn logging_on_traces_calls_and_categories_can_be_switched() {
    let fmu = Fmu::with_logging("traced", true);
    fmu.init();
    let entries = fmu.log.take();
    assert!(
        entries.iter().all(|e| e.category == "logCalls" && e.status == OK && e.instance == "traced"),
        "{entries:#?}"
    );
    for f in ["fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode"] {
        assert!(entries.iter().any(|e| e.message.contains(f)), "{f} not traced: {entries:#?}");
    }
    unsafe {
        // Errors off: an illegal call is silent; calls still traced.
        let cats = [cstr("logStatusError")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 0, 1, ptrs.as_ptr()), OK);
        let cats = [cstr("logCalls")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 0, 1, ptrs.as_ptr()), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), Error);
        assert!(fmu.log.take().is_empty());
        // All on again (n = 0 means every category).
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 0, ptr::null()), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), Error);
        let entries = fmu.log.take();
        assert!(
            entries.iter().any(|e| e.status == Error && e.message.contains("illegal call sequence")),
            "{entries:#?}"
        );
    }
}

#[test]
fn set_debug_logging_rejects_unknown_categories() {
    let fmu = Fmu::new("dbg");
    unsafe {
        let cats = [cstr("logCalls"), cstr("logNope")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 2, ptrs.as_ptr()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetDebugLogging", "unknown log category 'logNope'", "logAll"]);
        // Nothing changed: logCalls is still off, so a call is not traced.
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert!(fmu.log.take().is_empty());
        // NULL category array with n > 0, NULL category name.
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 1, ptr::null()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetDebugLogging", "NULL"]);
        let ptrs = [ptr::null::<c_char>()];
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 1, ptrs.as_ptr()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetDebugLogging", "category name is NULL"]);
        // Known ones are fine.
        let cats = [cstr("logStatusDiscard"), cstr("logAll")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 2, ptrs.as_ptr()), OK);
    }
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
// Arguments of fmi2Get*/fmi2Set*.
// ---------------------------------------------------------------------------

#[test]
fn get_and_set_argument_errors() {
    type Call = fn(&Fmu) -> fmi2Status;
    // (what, call, expected status, expected message parts or none)
    let cases: &[(&str, Call, fmi2Status, &[&str])] = &[
        (
            "unknown vr (get)",
            |f| f.get_real(&[VR_X, 99]).0,
            Error,
            &["fmi2GetReal", "unknown value reference 99", "9 variables"],
        ),
        ("first vr past the end", |f| f.get_real(&[N_VARS]).0, Error, &["unknown value reference 9"]),
        (
            "unknown vr (set)",
            |f| f.set_real(&[VR_U, 1000], &[1.0, 1.0]),
            Error,
            &["fmi2SetReal", "unknown value reference 1000"],
        ),
        (
            "wrong type: Real of an Integer",
            |f| f.get_real(&[VR_MODE]).0,
            Error,
            &["fmi2GetReal", "value reference 3 is 'mode'", "Integer", "not a Real"],
        ),
        (
            "wrong type: Integer of a Real",
            |f| {
                let mut v = 0;
                unsafe { fmi2GetInteger(f.c, &VR_U, 1, &mut v) }
            },
            Error,
            &["fmi2GetInteger", "'u'", "not a Integer"],
        ),
        (
            "wrong type: set Boolean on a String",
            |f| {
                let v = 1;
                unsafe { fmi2SetBoolean(f.c, &VR_LABEL, 1, &v) }
            },
            Error,
            &["fmi2SetBoolean", "'label'", "String", "not a Boolean"],
        ),
        (
            "wrong type: set String on a Real",
            |f| f.set_strings(&[VR_T], &["1"]),
            Error,
            &["fmi2SetString", "'T'", "not a String"],
        ),
        (
            "NULL vr with nvr > 0 (get)",
            |f| {
                let mut v = [0.0; 2];
                unsafe { fmi2GetReal(f.c, ptr::null(), 2, v.as_mut_ptr()) }
            },
            Error,
            &["fmi2GetReal", "'vr' is NULL", "nvr = 2"],
        ),
        (
            "NULL vr with nvr > 0 (set)",
            |f| {
                let v = [0.0];
                unsafe { fmi2SetReal(f.c, ptr::null(), 1, v.as_ptr()) }
            },
            Error,
            &["fmi2SetReal", "'vr' is NULL"],
        ),
        (
            "NULL value array (get)",
            |f| unsafe { fmi2GetReal(f.c, &VR_X, 1, ptr::null_mut()) },
            Error,
            &["fmi2GetReal", "'value' is NULL"],
        ),
        (
            "NULL value array (set)",
            |f| unsafe { fmi2SetInteger(f.c, &VR_MODE, 1, ptr::null()) },
            Error,
            &["fmi2SetInteger", "'value' is NULL"],
        ),
        (
            "NULL string value",
            |f| {
                let p = [ptr::null::<c_char>()];
                unsafe { fmi2SetString(f.c, &VR_LABEL, 1, p.as_ptr()) }
            },
            Error,
            &["fmi2SetString", "NULL"],
        ),
        ("nvr == 0 with NULL (get)", |f| unsafe { fmi2GetReal(f.c, ptr::null(), 0, ptr::null_mut()) }, OK, &[]),
        ("nvr == 0 with NULL (set)", |f| unsafe { fmi2SetReal(f.c, ptr::null(), 0, ptr::null()) }, OK, &[]),
        (
            "nvr == 0 with NULL (get string)",
            |f| unsafe { fmi2GetString(f.c, ptr::null(), 0, ptr::null_mut()) },
            OK,
            &[],
        ),
        (
            "set an output",
            |f| f.set_real(&[VR_X], &[1.0]),
            Error,
            &["fmi2SetReal", "cannot set 'x'", "it is an output"],
        ),
        (
            "set a fixed parameter after init",
            |f| f.set_real(&[VR_T], &[2.0]),
            Error,
            &["fmi2SetReal", "cannot set 'T'", "fixed parameter", "only before fmi2ExitInitializationMode"],
        ),
        (
            "set a fixed Integer parameter after init",
            |f| f.set_integer(&[VR_MODE], &[1]),
            Error,
            &["fmi2SetInteger", "'mode'", "fixed parameter"],
        ),
        (
            "set a fixed String parameter after init",
            |f| f.set_strings(&[VR_LABEL], &["new"]),
            Error,
            &["fmi2SetString", "'label'", "fixed parameter"],
        ),
        ("NaN input", |f| f.set_real(&[VR_U], &[f64::NAN]), Error, &["fmi2SetReal", "'u' = NaN rejected", "finite"]),
        ("+inf input", |f| f.set_real(&[VR_U], &[f64::INFINITY]), Error, &["fmi2SetReal", "'u' = inf rejected"]),
        (
            "-inf tunable parameter",
            |f| f.set_real(&[VR_GAIN], &[f64::NEG_INFINITY]),
            Error,
            &["fmi2SetReal", "'gain' = -inf rejected"],
        ),
        (
            "only the last value bad",
            |f| f.set_real(&[VR_U, VR_GAIN, VR_U], &[7.0, 9.0, f64::NAN]),
            Error,
            &["'u' = NaN"],
        ),
        (
            "good values before an output",
            |f| f.set_real(&[VR_U, VR_GAIN, VR_Y], &[7.0, 9.0, 1.0]),
            Error,
            &["cannot set 'y'"],
        ),
    ];
    for (what, call, status, parts) in cases {
        let fmu = Fmu::new("args");
        fmu.init_with(0.0, &[(VR_U, 0.5)]);
        assert_eq!(fmu.step(0.0, 0.25), OK);
        let before = fmu.get_real(&[VR_U, VR_T, VR_GAIN, VR_X, VR_Y, VR_Z]);
        let label = fmu.string(VR_LABEL);
        let mode = fmu.integer(VR_MODE);
        assert_eq!(call(&fmu), *status, "{what}");
        if *status == OK {
            assert!(fmu.log.take().is_empty(), "{what}");
        } else {
            assert_contains(&fmu.one_message(*status), parts);
        }
        // A rejected call changes nothing.
        assert_eq!(fmu.get_real(&[VR_U, VR_T, VR_GAIN, VR_X, VR_Y, VR_Z]), before, "{what}");
        assert_eq!(fmu.string(VR_LABEL), label, "{what}");
        assert_eq!(fmu.integer(VR_MODE), mode, "{what}");
        // And the instance still steps.
        assert_eq!(fmu.step(0.25, 0.25), OK, "{what}");
    }
}

#[test]
fn tunable_parameters_and_inputs_can_be_set_after_init() {
    let fmu = Fmu::new("tune");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 1.0), OK);
    let x = exact_step(0.0, 1.0, 1.0, 1.0);
    assert_eq!(fmu.outputs(), vec![x, 2.0 * x, x + 1.0]);
    // A new gain shows up in y at once, without a step; a new u shows in z (direct feedthrough).
    assert_eq!(fmu.set_real(&[VR_GAIN, VR_U], &[-3.0, 0.25]), OK);
    assert_eq!(fmu.outputs(), vec![x, -3.0 * x, x + 0.25]);
    assert!(fmu.log.take().is_empty());
}

#[test]
fn parameter_ranges_are_checked_at_set_time() {
    let fmu = Fmu::new("range");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
    }
    let real_cases: &[(f64, &[&str])] = &[
        (0.0, &["fmi2SetReal", "'T' = 0", "outside its allowed range [1e-6, +inf]"]),
        (-1.0, &["'T' = -1", "[1e-6, +inf]"]),
        (9e-7, &["'T' = 9e-7", "[1e-6, +inf]"]),
    ];
    for (v, parts) in real_cases {
        assert_eq!(fmu.set_real(&[VR_T], &[*v]), Error, "T = {v}");
        assert_contains(&fmu.one_message(Error), parts);
    }
    let int_cases: &[(i32, fmi2Status, &[&str])] = &[
        (2, Error, &["fmi2SetInteger", "'mode' = 2", "outside its allowed range [0, 1]"]),
        (-1, Error, &["'mode' = -1", "[0, 1]"]),
        (1, OK, &[]),
        (0, OK, &[]),
    ];
    for (v, status, parts) in int_cases {
        assert_eq!(fmu.set_integer(&[VR_MODE], &[*v]), *status, "mode = {v}");
        if *status == OK {
            assert!(fmu.log.take().is_empty());
        } else {
            assert_contains(&fmu.one_message(Error), parts);
        }
    }
    // The bounds themselves are inside.
    assert_eq!(fmu.set_real(&[VR_T], &[1e-6]), OK);
    unsafe { assert_eq!(fmi2EnterInitializationMode(fmu.c), OK) };
    assert_eq!(fmu.real(VR_T), 1e-6);
    assert_eq!(fmu.integer(VR_MODE), 0);
}

#[test]
fn cross_parameter_check_at_exit_initialization() {
    let fmu = Fmu::new("cross");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        // Within the declared min, so accepted at set time ...
        assert_eq!(fmu.set_real(&[VR_T], &[1e7]), OK);
        // ... but refused by the model as a whole.
        assert_eq!(fmi2ExitInitializationMode(fmu.c), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2ExitInitializationMode", "'T' = 10000000", "[1e-6, 1e6]"]);
        // Still in initialization mode: fix it and go on.
        assert_eq!(fmu.step(0.0, 0.1), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2DoStep", "illegal call sequence", "InitializationMode"]);
        assert_eq!(fmu.set_real(&[VR_T], &[1e6]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 0.1), OK);
    }
}

#[test]
fn string_setter_may_reject_and_nothing_changes() {
    let fmu = Fmu::new("str");
    assert_eq!(fmu.set_strings(&[VR_LABEL], &[""]), Error);
    assert_contains(&fmu.one_message(Error), &["fmi2SetString", "'label' rejected", "must not be empty"]);
    // The first value is applied and then rolled back when the second is refused.
    assert_eq!(fmu.set_strings(&[VR_LABEL, VR_LABEL], &["first", ""]), Error);
    assert_contains(&fmu.one_message(Error), &["'label' rejected"]);
    assert_eq!(fmu.set_strings(&[VR_LABEL], &["Grüße, 100%"]), OK);
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.string(VR_LABEL), "Grüße, 100%");
    assert_eq!(fmu.set_strings(&[VR_LABEL, VR_LABEL], &["second", ""]), Error);
    assert_eq!(fmu.string(VR_LABEL), "Grüße, 100%");
    // Invalid UTF-8 is refused.
    let bad = [0xffu8 as c_char, 0];
    let p = [bad.as_ptr()];
    fmu.log.take();
    assert_eq!(unsafe { fmi2SetString(fmu.c, &VR_LABEL, 1, p.as_ptr()) }, Error);
    assert_contains(&fmu.one_message(Error), &["fmi2SetString", "UTF-8"]);
}

#[test]
fn boolean_and_integer_parameters_take_effect() {
    let fmu = Fmu::new("bool");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert!(!fmu.boolean(VR_HOLD));
        let on = 5; // any non-zero value is fmi2True
        assert_eq!(fmi2SetBoolean(fmu.c, &VR_HOLD, 1, &on), OK);
        assert!(fmu.boolean(VR_HOLD));
        let mut raw = -7;
        assert_eq!(fmi2GetBoolean(fmu.c, &VR_HOLD, 1, &mut raw), OK);
        assert_eq!(raw, 1, "fmi2True is 1");
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.set_real(&[VR_U], &[1.0]), OK);
    assert_eq!(fmu.step(0.0, 1.0), OK);
    assert_eq!(fmu.real(VR_X), 0.0, "hold freezes the state");

    let euler = Fmu::new("euler");
    unsafe {
        assert_eq!(fmi2SetupExperiment(euler.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(euler.c), OK);
    }
    assert_eq!(euler.set_integer(&[VR_MODE], &[1]), OK);
    assert_eq!(euler.set_real(&[VR_T, VR_U], &[2.0, 1.0]), OK);
    unsafe { assert_eq!(fmi2ExitInitializationMode(euler.c), OK) };
    assert_eq!(euler.step(0.0, 0.5), OK);
    assert_eq!(euler.real(VR_X), 0.5 * 1.0 / 2.0);
}

#[test]
fn percent_in_a_message_is_escaped() {
    let fmu = Fmu::new("percent");
    fmu.init();
    assert_eq!(fmu.set_real(&[VR_U], &[2e6]), OK);
    assert_eq!(fmu.step(0.0, 0.1), Discard);
    let entries = fmu.log.take();
    assert_eq!(entries.len(), 1, "{entries:#?}");
    assert_eq!(entries[0].category, "logStatusDiscard");
    let m = &entries[0].message;
    assert_contains(m, &["exceeds 100%% of its limit"]);
    // Every '%' is doubled: none stands alone.
    assert!(!m.replace("%%", "").contains('%'), "{m}");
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
// FMU states.
// ---------------------------------------------------------------------------

#[test]
fn get_and_set_fmu_state_restores_values_and_time() {
    let fmu = Fmu::new("state");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    for k in 0..3 {
        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
    }
    let at_s = fmu.get_real(&[VR_U, VR_GAIN, VR_X, VR_Y, VR_Z]).1;
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK);
        assert!(!s.is_null());
        assert_eq!(fmu.set_real(&[VR_U, VR_GAIN], &[-1.0, 7.0]), OK);
        assert_eq!(fmu.step(0.3, 0.1), OK);
        assert_eq!(fmu.step(0.4, 0.1), OK);
        let later = fmu.get_real(&[VR_U, VR_GAIN, VR_X, VR_Y, VR_Z]).1;
        assert_ne!(later, at_s);

        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.get_real(&[VR_U, VR_GAIN, VR_X, VR_Y, VR_Z]).1, at_s);
        // Time is restored: 0.5 is no longer the communication point, 0.3 is.
        assert_eq!(fmu.step(0.5, 0.1), Error);
        assert_contains(&fmu.one_message(Error), &["does not match"]);
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert!((t - 0.3).abs() < 1e-12, "{t}");
        assert_eq!(fmu.step(t, 0.1), OK);

        // Getting into an existing state overwrites it in place.
        let mut s2 = s;
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s2), OK);
        assert_eq!(s2, s, "the same state object is reused");
        let now = fmu.get_real(&[VR_X]).1;
        assert_eq!(fmu.step(0.4, 0.1), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.get_real(&[VR_X]).1, now, "the state holds the newer snapshot");

        // Set state also works back into an earlier life-cycle state.
        assert_eq!(fmi2Reset(fmu.c), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.get_real(&[VR_X]).1, now);
        assert_eq!(fmu.step(0.4, 0.1), OK);

        // Free: pointer becomes NULL; freeing NULL again is fine.
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
        assert!(s.is_null());
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
    assert!(fmu.log.take().is_empty());
}

#[test]
fn fmu_state_null_pointers_are_refused() {
    let fmu = Fmu::new("nulls");
    fmu.init();
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), OK);
        let mut buf = vec![0 as c_char; size];
        let bp = buf.as_mut_ptr();
        let sp = s;

        type Call<'a> = Box<dyn Fn() -> fmi2Status + 'a>;
        let cases: &[(&str, Call, &[&str])] = &[
            (
                "get into NULL",
                Box::new(|| fmi2GetFMUstate(fmu.c, ptr::null_mut())),
                &["fmi2GetFMUstate", "pointer is NULL"],
            ),
            (
                "set NULL",
                Box::new(|| fmi2SetFMUstate(fmu.c, ptr::null_mut())),
                &["fmi2SetFMUstate", "FMUstate is NULL"],
            ),
            (
                "free through NULL",
                Box::new(|| fmi2FreeFMUstate(fmu.c, ptr::null_mut())),
                &["fmi2FreeFMUstate", "pointer is NULL"],
            ),
            (
                "size of NULL",
                Box::new(|| fmi2SerializedFMUstateSize(fmu.c, ptr::null_mut(), &mut 0)),
                &["fmi2SerializedFMUstateSize", "FMUstate is NULL"],
            ),
            (
                "size into NULL",
                Box::new(|| fmi2SerializedFMUstateSize(fmu.c, sp, ptr::null_mut())),
                &["fmi2SerializedFMUstateSize", "size pointer is NULL"],
            ),
            (
                "serialize NULL",
                Box::new(|| fmi2SerializeFMUstate(fmu.c, ptr::null_mut(), bp, size)),
                &["fmi2SerializeFMUstate", "FMUstate is NULL"],
            ),
            (
                "serialize into NULL",
                Box::new(|| fmi2SerializeFMUstate(fmu.c, sp, ptr::null_mut(), size)),
                &["fmi2SerializeFMUstate", "serializedState is NULL"],
            ),
            (
                "serialize into a short buffer",
                Box::new(|| fmi2SerializeFMUstate(fmu.c, sp, bp, size - 1)),
                &["fmi2SerializeFMUstate", "too small"],
            ),
            (
                "deserialize NULL bytes",
                Box::new(|| fmi2DeSerializeFMUstate(fmu.c, ptr::null(), size, &mut ptr::null_mut())),
                &["fmi2DeSerializeFMUstate", "serializedState is NULL"],
            ),
            (
                "deserialize into NULL",
                Box::new(|| fmi2DeSerializeFMUstate(fmu.c, bp, size, ptr::null_mut())),
                &["fmi2DeSerializeFMUstate", "FMUstate pointer is NULL"],
            ),
            (
                "set a foreign pointer",
                Box::new(|| {
                    let mut junk = [0u64; 16];
                    fmi2SetFMUstate(fmu.c, junk.as_mut_ptr() as fmi2FMUstate)
                }),
                &["fmi2SetFMUstate", "not a live state"],
            ),
        ];
        for (what, call, parts) in cases {
            assert_eq!(call(), Error, "{what}");
            assert_contains(&fmu.one_message(Error), parts);
        }
        // The state itself is untouched and still usable.
        assert_eq!(fmi2SerializeFMUstate(fmu.c, s, buf.as_mut_ptr(), size), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
}

/// Runs `fmu` for `n` steps of 0.1 from `t0` with a varying input; returns all outputs, step by step.
fn run(fmu: &Fmu, t0: f64, n: usize) -> Vec<Vec<f64>> {
    let mut t = t0;
    let mut out = Vec::new();
    for k in 0..n {
        assert_eq!(fmu.set_real(&[VR_U], &[(k as f64 * 0.7).sin()]), OK);
        assert_eq!(fmu.step(t, 0.1), OK, "{:?}", fmu.log.take());
        t += 0.1;
        out.push(fmu.outputs());
    }
    out
}

fn serialize(fmu: &Fmu, s: fmi2FMUstate) -> Vec<u8> {
    unsafe {
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), OK);
        let mut buf = vec![0u8; size + 16];
        assert_eq!(fmi2SerializeFMUstate(fmu.c, s, buf.as_mut_ptr() as *mut c_char, buf.len()), OK);
        buf.truncate(size);
        buf
    }
}

#[test]
fn serialized_state_continues_identically_in_a_fresh_instance() {
    let a = Fmu::new("writer");
    a.init_with(0.0, &[(VR_T, 0.7), (VR_GAIN, 1.5)]);
    run(&a, 0.0, 5);
    let t_s = {
        let mut t = 0.0;
        unsafe { assert_eq!(fmi2GetRealStatus(a.c, LAST_SUCCESSFUL_TIME, &mut t), OK) };
        t
    };
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(a.c, &mut s), OK) };
    let bytes = serialize(&a, s);
    assert_eq!(&bytes[..8], b"FMI2RSST");
    let expected = run(&a, t_s, 20);
    drop(a); // the writer is gone; its in-memory state `s` lives on

    // The in-memory state restores into another instance of the same FMU.
    let m = Fmu::new("memory");
    unsafe {
        assert_eq!(fmi2SetFMUstate(m.c, s), OK);
        assert_eq!(run(&m, t_s, 3)[..], expected[..3]);
        assert_eq!(fmi2FreeFMUstate(m.c, &mut s), OK);
        assert!(s.is_null());
    }
    assert!(m.log.take().is_empty());
    drop(m);

    let b = Fmu::new("reader");
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2DeSerializeFMUstate(b.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s), OK);
        assert!(!s.is_null());
        assert_eq!(fmi2SetFMUstate(b.c, s), OK);
        // The tunable gain and fixed T came along.
        assert_eq!(b.get_real(&[VR_T, VR_GAIN]).1, vec![0.7, 1.5]);
        let actual = run(&b, t_s, 20);
        for (k, (e, a)) in expected.iter().zip(&actual).enumerate() {
            for (x, y) in e.iter().zip(a) {
                assert_eq!(x.to_bits(), y.to_bits(), "step {k}: {e:?} vs {a:?}");
            }
        }
        // The same bytes re-serialize identically.
        let again = serialize(&b, s);
        assert_eq!(again, bytes);
        // Deserializing into an existing state reuses it.
        let old = s;
        assert_eq!(fmi2DeSerializeFMUstate(b.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s), OK);
        assert_eq!(s, old);
        assert_eq!(fmi2FreeFMUstate(b.c, &mut s), OK);
        assert!(s.is_null());
    }
    assert!(b.log.take().is_empty());

    // The generic functions behind the symbols do the same.
    let c = Fmu::new("generic");
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(
            fmi2::ffi::deserialize_fmu_state::<Toy>(c.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s),
            OK
        );
        assert_eq!(fmi2::ffi::set_fmu_state::<Toy>(c.c, s), OK);
        assert_eq!(fmi2::ffi::do_step::<Toy>(c.c, t_s, 0.1, 1), OK);
        assert_eq!(fmi2::ffi::free_fmu_state::<Toy>(c.c, &mut s), OK);
    }
}

#[test]
fn bad_serialized_bytes_are_refused() {
    let fmu = Fmu::new("bytes");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    let good = serialize(&fmu, s);
    let guid_len = guid().len();
    let payload_at = 16 + guid_len + 8;
    let n = good.len();

    let deserialize = |bytes: &[u8]| -> (fmi2Status, String) {
        let mut out: fmi2FMUstate = ptr::null_mut();
        let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut out) };
        assert!(out.is_null(), "no state on failure");
        (status, fmu.one_message(status))
    };

    // One byte flipped, at offsets in every field.
    let flips: &[(&str, usize, &[&str])] = &[
        ("magic", 0, &["bad magic"]),
        ("magic end", 7, &["bad magic"]),
        ("format version", 8, &["format version"]),
        ("GUID length", 12, &["serialized FMU state"]),
        ("GUID length high byte", 15, &["truncated"]),
        ("GUID", 16, &["belongs to the FMU with GUID"]),
        ("GUID end", 16 + guid_len - 1, &["belongs to the FMU with GUID"]),
        ("payload length", 16 + guid_len, &["serialized FMU state"]),
        ("payload start", payload_at, &["checksum"]),
        ("payload middle", payload_at + (n - 32 - payload_at) / 2, &["checksum"]),
        ("checksum start", n - 32, &["checksum"]),
        ("checksum end", n - 1, &["checksum"]),
    ];
    for (what, at, parts) in flips {
        let mut bad = good.clone();
        bad[*at] ^= 0x5a;
        let (status, message) = deserialize(&bad);
        assert_eq!(status, Error, "{what}");
        assert_contains(&message, &["fmi2DeSerializeFMUstate: "]);
        assert_contains(&message, parts);
    }
    // And every other offset, with every single-bit flip of it: never accepted.
    for at in 0..n {
        for bit in 0..8 {
            let mut bad = good.clone();
            bad[at] ^= 1 << bit;
            assert_eq!(deserialize(&bad).0, Error, "bit {bit} of byte {at}");
        }
    }

    // Truncated at several lengths, and extended.
    for len in [0, 1, 7, 8, 12, 16, 16 + guid_len, payload_at, n - 32, n - 1] {
        let (status, message) = deserialize(&good[..len]);
        assert_eq!(status, Error, "length {len}");
        assert_contains(&message, &["fmi2DeSerializeFMUstate: ", "truncated"]);
    }
    let mut long = good.clone();
    long.push(0);
    let (status, message) = deserialize(&long);
    assert_eq!(status, Error);
    assert_contains(&message, &["1 unexpected trailing bytes"]);

    // Wrong magic.
    let mut bad = good.clone();
    bad[..8].copy_from_slice(b"NOTMAGIC");
    let (status, message) = deserialize(&bad);
    assert_eq!(status, Error);
    assert_contains(&message, &["not a serialized FMU state", "bad magic"]);

    // A well-formed state of another FMU (another GUID, valid checksum).
    let other_guid = "{12345678-0000-0000-0000-000000000000}";
    let snapshot = fmi2::snapshot::Snapshot::<Toy> {
        state: fmi2::state::State::StepComplete,
        time: 0.0,
        last_successful_time: 0.0,
        stop_time: None,
        outputs_stale: true,
        model: Toy::new(),
    };
    let foreign = fmi2::snapshot::serialize(other_guid, &snapshot).unwrap();
    let (status, message) = deserialize(&foreign);
    assert_eq!(status, Error);
    assert_contains(&message, &["belongs to the FMU with GUID", other_guid, &guid()]);
    // The same snapshot with our GUID is accepted: only the GUID was wrong.
    let ours = fmi2::snapshot::serialize(&guid(), &snapshot).unwrap();
    let mut out: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2DeSerializeFMUstate(fmu.c, ours.as_ptr() as *const c_char, ours.len(), &mut out), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut out), OK);
    }

    // After all that, the good bytes still work and the instance is fine.
    let (status, _) = {
        let mut out: fmi2FMUstate = ptr::null_mut();
        let st = unsafe { fmi2DeSerializeFMUstate(fmu.c, good.as_ptr() as *const c_char, good.len(), &mut out) };
        unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut out), OK) };
        (st, ())
    };
    assert_eq!(status, OK);
    assert_eq!(fmu.step(0.1, 0.1), OK);
    unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK) };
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
// fmi2GetString.
// ---------------------------------------------------------------------------

#[test]
fn get_string_pointers_stay_valid_until_the_next_call() {
    let fmu = Fmu::new("strings");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.set_strings(&[VR_LABEL], &["first label"]), OK);
    let vrs = [VR_LABEL, VR_LABEL, VR_LABEL];
    let mut ptrs: [fmi2String; 3] = [ptr::null(); 3];
    unsafe {
        assert_eq!(fmi2GetString(fmu.c, vrs.as_ptr(), 3, ptrs.as_mut_ptr()), OK);
        // Other calls in between (Real, Integer, Set, DoStep) do not invalidate them.
        assert_eq!(fmu.get_real(&[VR_U, VR_X]).0, OK);
        assert_eq!(fmu.integer(VR_MODE), 0);
        assert_eq!(fmu.set_real(&[VR_U], &[1.0]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 0.1), OK);
        // A failing fmi2GetString does not either.
        let mut junk: fmi2String = ptr::null();
        assert_eq!(fmi2GetString(fmu.c, &VR_U, 1, &mut junk), Error);
        fmu.log.take();
        for p in ptrs {
            assert!(!p.is_null());
            assert_eq!(CStr::from_ptr(p).to_str().unwrap(), "first label");
        }
    }
    // A later call returns fresh, equally valid pointers.
    assert_eq!(fmu.string(VR_LABEL), "first label");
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

// ---------------------------------------------------------------------------
// Hardening: foreign instances, crafted states, capped messages.
// ---------------------------------------------------------------------------

/// What an instance of another FMU of this project looks like to this library: the plain-C
/// header (made by that library's copy of the layer, so with its library tag), then Rust data
/// this library must never read.
#[repr(C)]
struct ForeignInstance {
    header: fmi2::identity::Header,
    _rest: [u64; 64],
}

/// A foreign instance logging into `log` under `name`, from library `library`, model `M`.
fn foreign<M: 'static>(log: &Log, name: &str, library: usize) -> (Box<ForeignInstance>, fmi2::logging::Logger) {
    let logger = fmi2::logging::Logger::new(Some(logger()), log as *const Log as *mut c_void, name, false);
    let mut header = fmi2::identity::Header::new::<M>("OtherModel", &logger);
    header.library = library;
    // The rest is poison: reading it as an `Instance<Toy>` would crash or misbehave.
    (Box::new(ForeignInstance { header, _rest: [0xdead_beef_dead_beef; 64] }), logger)
}

#[test]
fn an_instance_of_another_fmu_is_refused_with_a_message_through_its_own_logger() {
    let log = Box::<Log>::default();
    let ours = Fmu::new("ours");
    ours.init();
    // Another library (another address of the layer's tag static), and another model in this
    // very binary: both refused.
    let other_library = fmi2::identity::library() ^ 0x10;
    let cases = [foreign::<Toy>(&log, "plant", other_library), foreign::<u8>(&log, "plant", fmi2::identity::library())];
    for (inst, _logger) in &cases {
        let c = &**inst as *const ForeignInstance as fmi2Component;
        unsafe {
            assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), Error);
            let mut v = 0.0;
            assert_eq!(fmi2GetReal(c, &VR_X, 1, &mut v), Error);
            assert_eq!(v, 0.0, "nothing written");
            assert_eq!(fmi2Reset(c), Error);
            fmi2FreeInstance(c);
        }
        let entries = log.take();
        assert_eq!(entries.len(), 4, "{entries:#?}");
        for (e, function) in entries.iter().zip(["fmi2DoStep", "fmi2GetReal", "fmi2Reset", "fmi2FreeInstance"]) {
            assert_eq!((e.status, e.instance.as_str(), e.category.as_str()), (Error, "plant", "logStatusError"));
            assert_contains(
                &e.message,
                &[function, "instance 'plant' is an instance of OtherModel from another FMU library, not of Toy"],
            );
        }
        // Not freed, not touched.
        assert_eq!(inst.header.magic, fmi2::identity::INSTANCE_MAGIC);
        assert!(inst._rest.iter().all(|&w| w == 0xdead_beef_dead_beef));
    }
    // A freed or never-made one is refused silently.
    let (mut dead, _l) = foreign::<Toy>(&log, "dead", fmi2::identity::library());
    dead.header.magic = 0;
    unsafe { assert_eq!(fmi2DoStep(&mut *dead as *mut ForeignInstance as fmi2Component, 0.0, 0.1, 1), Error) };
    assert!(log.take().is_empty());
    // Our own instance is unaffected.
    assert_eq!(ours.step(0.0, 0.1), OK);
    assert!(ours.log.take().is_empty());
}

#[test]
fn a_state_of_another_fmu_is_refused() {
    let fmu = Fmu::new("states");
    fmu.init();
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    // The same bytes as one of our states, but tagged by another library.
    let b = s as *mut fmi2::snapshot::Boxed<Toy>;
    unsafe {
        let library = (*b).library;
        (*b).library ^= 0x10;
        assert_eq!(fmi2SetFMUstate(fmu.c, s), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetFMUstate", "a state of another FMU library"]);
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), Error);
        fmu.log.take();
        (*b).library = library;
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
}

/// A snapshot of `fmu` after `edit`, serialized with a valid checksum.
fn crafted(fmu: &Fmu, edit: impl Fn(&mut fmi2::snapshot::Snapshot<Toy>)) -> Vec<u8> {
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    let mut snapshot = unsafe { (*(s as *mut fmi2::snapshot::Boxed<Toy>)).snapshot.clone() };
    unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK) };
    edit(&mut snapshot);
    fmi2::snapshot::serialize(&guid(), &snapshot).unwrap()
}

#[test]
fn crafted_states_with_a_valid_checksum_are_validated_before_they_replace_the_live_one() {
    let fmu = Fmu::new("crafted");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    let before = fmu.outputs();
    type Edit = fn(&mut fmi2::snapshot::Snapshot<Toy>);
    let cases: &[(&str, Edit, &[&str])] = &[
        ("NaN state", |s| s.model.x = f64::NAN, &["toy.x = NaN is not finite"]),
        ("infinite output", |s| s.model.y = f64::INFINITY, &["toy.y = inf is not finite"]),
        ("parameter out of range", |s| s.model.t = 0.0, &["'T' = 0 is outside its allowed range [1e-6, +inf]"]),
        ("NaN input", |s| s.model.u = f64::NAN, &["'u' = NaN is not finite"]),
        ("integer out of range", |s| s.model.mode = 7, &["'mode' = 7 is outside its allowed range [0, 1]"]),
        ("invariant", |s| s.model.label = String::new(), &["label \"\" is not one its setter accepts"]),
        ("time", |s| s.time = f64::NAN, &["its time NaN is not finite"]),
        ("stop time", |s| s.stop_time = Some(f64::INFINITY), &["its stopTime inf is not finite"]),
    ];
    for (what, edit, parts) in cases {
        let bytes = crafted(&fmu, edit);
        let mut s: fmi2FMUstate = ptr::null_mut();
        let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s) };
        assert_eq!(status, Error, "{what}");
        assert!(s.is_null(), "{what}: no state on failure");
        let message = fmu.one_message(Error);
        assert_contains(&message, &["fmi2DeSerializeFMUstate: serialized FMU state refused: "]);
        assert_contains(&message, parts);
        // The same candidate as an in-memory state: fmi2SetFMUstate refuses it too.
        let mut good: fmi2FMUstate = ptr::null_mut();
        unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut good), OK) };
        unsafe { edit(&mut (*(good as *mut fmi2::snapshot::Boxed<Toy>)).snapshot) };
        assert_eq!(unsafe { fmi2SetFMUstate(fmu.c, good) }, Error, "{what}");
        let message = fmu.one_message(Error);
        assert_contains(&message, &["fmi2SetFMUstate: FMU state refused: "]);
        assert_contains(&message, parts);
        unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut good), OK) };
        // The instance kept its state.
        assert_eq!(fmu.outputs(), before, "{what}");
    }
    // The unedited state is accepted, and the run goes on.
    let bytes = crafted(&fmu, |_| {});
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
    assert_eq!(fmu.step(0.1, 0.1), OK);
    assert!(fmu.log.take().is_empty());
}

#[test]
fn huge_arguments_give_capped_messages() {
    let token = "!".repeat(10_000_000);
    let fmu = Fmu::new("huge");
    assert_eq!(fmu.set_strings(&[VR_LABEL], &[&token]), Error);
    let message = fmu.one_message(Error);
    assert!(message.len() <= fmi2::logging::MAX_MESSAGE, "{} bytes", message.len());
    assert_contains(&message, &["fmi2SetString: 'label' rejected: label !!!", "... (10000000 bytes) must not contain"]);
    // A huge unknown log category, and many huge ones.
    let names = [cstr(&token), cstr(&"a ".repeat(5_000_000))];
    for name in &names {
        let p = [name.as_ptr()];
        assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, 1, 1, p.as_ptr()) }, Error);
        let message = fmu.one_message(Error);
        assert!(message.len() <= fmi2::logging::MAX_MESSAGE, "{} bytes", message.len());
        assert_contains(&message, &["fmi2SetDebugLogging: unknown log category", "bytes"]);
    }
    // A huge instance name is passed cut, in the trace and as the instanceName of every message.
    let named = Fmu::with_logging(&"n".repeat(10_000_000), true);
    assert_eq!(named.set_real(&[VR_X], &[1.0]), Error);
    let entries = named.log.take();
    assert!(!entries.is_empty());
    for e in &entries {
        assert!(e.instance.len() < 2 * fmi2::logging::MAX_TOKEN && e.instance.ends_with("... (10000000 bytes)"));
        assert!(e.message.len() <= fmi2::logging::MAX_MESSAGE);
    }
    // Numbers are short.
    named.init();
    assert_eq!(named.step(0.0, 1e300), Error);
    let entries = named.log.take();
    let refused = entries.iter().find(|e| e.status == Error).expect("an error message");
    assert_contains(&refused.message, &["step from t = 0 by 1e300 s refused"]);
}

/// Set in the environment of the child process of
/// [`a_panic_inside_an_fmi_call_is_logged_and_nothing_reaches_stderr`].
const PANIC_CHILD: &str = "FMI2_ABI_PANIC_CHILD";

/// The child's part: panics inside FMI calls (logged through the callback), then one outside.
#[test]
fn panic_child() {
    if std::env::var_os(PANIC_CHILD).is_none() {
        return;
    }
    let fmu = Fmu::new("child");
    assert!(fmi2::panics::installed(), "the hook is installed by fmi2Instantiate");
    fmu.init_with(0.0, &[(VR_U, PANIC_INPUT)]);
    for k in 0..3 {
        assert_eq!(fmu.step(0.0, 0.5), Error);
        let m = fmu.one_message(Error);
        assert_contains(&m, &["fmi2DoStep: internal error (toy panics on purpose at t = 0, at ", "abi.rs:"]);
        println!("logged {k}: {m}");
        unsafe { assert_eq!(fmi2Reset(fmu.c), OK) };
        fmu.init_with(0.0, &[(VR_U, PANIC_INPUT)]);
    }
    // A panic outside FMI calls goes to the previous hook (the default one prints it).
    let outside = std::panic::catch_unwind(|| panic!("a panic outside any FMI call"));
    assert!(outside.is_err());
    println!("child done");
}

#[test]
fn a_panic_inside_an_fmi_call_is_logged_and_nothing_reaches_stderr() {
    if !cfg!(unix) {
        return; // the hook is installed only where the library can be pinned
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "panic_child", "--nocapture", "--test-threads=1"])
        .env(PANIC_CHILD, "1")
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(stdout.contains("logged 2: fmi2DoStep: internal error") && stdout.contains("child done"), "{stdout}");
    assert!(!stderr.contains("toy panics on purpose"), "stderr:\n{stderr}");
    assert!(stderr.contains("a panic outside any FMI call"), "the previous hook still runs outside: {stderr}");
}

/// A model whose declaration breaks the rules: an output depending on a variable that does not
/// exist.
#[derive(Clone, Serialize, Deserialize, Debug, PartialEq)]
struct Broken {
    x: f64,
}

impl Model for Broken {
    fn info() -> ModelInfo {
        ModelInfo { model_name: "Broken", model_identifier: "Broken", ..Toy::info() }
    }

    fn variables() -> Vec<Variable<Self>> {
        vec![Variable::<Broken>::output("x", "Depends on nothing declared", None, |m| m.x).depends_on(&["nope"])]
    }

    fn new() -> Self {
        Broken { x: 0.0 }
    }

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        Ok(())
    }

    fn do_step(&mut self, _time: f64, _step: f64) -> Result<(), fmi2::StepError> {
        Ok(())
    }
}

#[test]
fn a_description_that_breaks_the_rules_is_refused_at_instantiation_with_the_reason_logged() {
    let written = fmi2::description::written::<Broken>();
    let why = written.as_ref().as_ref().expect_err("the description is invalid");
    assert_contains(why, &["cannot be built", "nope"]);
    let log = Box::<Log>::default();
    let cb = callbacks(&log, true);
    let (n, g) = (cstr("broken"), cstr("{00000000-0000-0000-0000-000000000000}"));
    let c = unsafe { fmi2::ffi::instantiate::<Broken>(n.as_ptr(), 1, g.as_ptr(), ptr::null(), &*cb, 0, 0) };
    assert!(c.is_null());
    let entries = log.take();
    assert_eq!(entries.len(), 1, "{entries:#?}");
    assert_contains(&entries[0].message, &["fmi2Instantiate", "cannot be built", "nope"]);
    // The valid model's description is written once and shared: the same string every time.
    let (a, b) = (fmi2::description::written::<Toy>(), fmi2::description::written::<Toy>());
    assert!(std::sync::Arc::ptr_eq(&a, &b));
    assert_eq!(a.as_ref().as_ref().unwrap().guid, guid());
}
