//! The C entry points: one generic function per FMI function, which the `export_fmi2!` macro
//! wraps in an `extern "C"` symbol. The C types they take are those of [`crate::ctypes`].
//!
//! Each function here turns raw pointers into references and slices, refusing
//! NULL where the standard does not allow it, and runs the body under
//! `catch_unwind`: no panic ever crosses into the importer. A panic puts the
//! instance into the error state (from which `fmi2Reset` or
//! `fmi2SetFMUstate` recover) and returns `fmi2Error` with the message logged
//! through the instance's logger; the panic hook of [`crate::panics`] keeps it
//! off the host's stderr.

#![allow(clippy::missing_safety_doc)]

use crate::ctypes::*;
use crate::description;
use crate::identity::{self, Header, INSTANCE_MAGIC, STATE_MAGIC};
use crate::instance::{Instance, Value};
use crate::logging::{self, Logger, Num};
use crate::model::Model;
use crate::panics;
use crate::snapshot::{self, Boxed};
use crate::state::State;
use crate::variables::{Access, BaseType};
use std::ffi::CStr;
use std::os::raw::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// The message of a panic just caught: what the hook stored (with the
/// location), else the payload's text.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    panics::take().unwrap_or_else(|| panics::payload_text(payload))
}

/// The instance behind `c`, if `c` is a live instance of this library and
/// model. A live instance of another FMU of this project is refused with a
/// message logged through the logger that instance was given; anything else
/// silently (see [`crate::identity`] for what can be told apart).
unsafe fn instance<'a, M: Model>(c: fmi2Component, function: &str) -> Option<&'a mut Instance<M>> {
    if c.is_null() {
        return None;
    }
    // SAFETY: every instance of this project starts with a repr(C) `Header`
    // (the first field of the repr(C) `Instance`); the rest is trusted only
    // when the header says the instance is ours. A pointer to anything else
    // is read as a header: see the module documentation of `identity`.
    let header = &*(c as *const Header);
    if header.is_ours::<M>() {
        return Some(&mut *(c as *mut Instance<M>));
    }
    if header.magic == INSTANCE_MAGIC {
        let message = format!(
            "{function}: instance '{}' is an instance of {} from another FMU library, not of {}: refused \
             (call each FMU's functions with its own instances only)",
            logging::cut_token(&if header.instance_name.is_null() {
                "?".into()
            } else {
                CStr::from_ptr(header.instance_name).to_string_lossy()
            }),
            header.model_identifier(),
            M::info().model_identifier
        );
        logging::emit_raw(
            header.logger,
            header.environment,
            header.instance_name,
            fmi2Status::Error,
            "logStatusError",
            &message,
        );
    }
    None
}

/// Runs `body` on the instance behind `c`, catching panics.
unsafe fn with_instance<M: Model>(
    c: fmi2Component,
    function: &str,
    body: impl FnOnce(&mut Instance<M>) -> fmi2Status,
) -> fmi2Status {
    let _in_call = panics::InCall::enter();
    let Some(inst) = instance::<M>(c, function) else {
        return fmi2Status::Error;
    };
    let raw: *mut Instance<M> = inst;
    match catch_unwind(AssertUnwindSafe(|| body(&mut *raw))) {
        Ok(status) => status,
        Err(payload) => {
            let message = panic_message(payload.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                let inst = &mut *raw;
                inst.state = State::Error;
                inst.fail(
                    fmi2Status::Error,
                    &format!("{function}: internal error ({message}); the instance is now in the error state: fmi2Reset or fmi2SetFMUstate recover it"),
                );
            }));
            fmi2Status::Error
        }
    }
}

/// The `n` elements at `p` (argument `what` of `function`): empty for `n = 0` whatever `p`;
/// refused when `p` is NULL, the message giving the count as `count n` (`"nvr ="` for the
/// value references of FMI 2.0, `"nx ="` for the continuous states). The `fmi3` layer checks its
/// arguments with these too.
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str, function: &str, count: &str) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err(null_but_sized(what, function, count, n))
    } else {
        Ok(std::slice::from_raw_parts(p, n))
    }
}

/// [`slice()`] for an argument the function writes.
pub unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    what: &str,
    function: &str,
    count: &str,
) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err(null_but_sized(what, function, count, n))
    } else {
        Ok(std::slice::from_raw_parts_mut(p, n))
    }
}

fn null_but_sized(what: &str, function: &str, count: &str, n: usize) -> String {
    format!("{function}: argument '{what}' is NULL but {count} {n}")
}

/// The C string at `p` (argument `what` of `function`): refused when NULL or not UTF-8.
pub unsafe fn c_str<'a>(p: *const c_char, what: &str, function: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{function}: {what} is NULL"));
    }
    CStr::from_ptr(p).to_str().map_err(|_| format!("{function}: {what} is not valid UTF-8"))
}

pub unsafe fn instantiate<M: Model>(
    name: fmi2String,
    kind: c_int,
    guid: fmi2String,
    _resources: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    panics::install();
    let _in_call = panics::InCall::enter();
    let made = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return ptr::null_mut();
        }
        let f = &*functions;
        let instance_name =
            if name.is_null() { None } else { Some(CStr::from_ptr(name).to_string_lossy().into_owned()) };
        let logger =
            Logger::new(f.logger, f.component_environment, instance_name.as_deref().unwrap_or("?"), logging_on != 0);
        let refuse = |why: String| {
            logger.status(fmi2Status::Error, &format!("fmi2Instantiate: {why}"));
            ptr::null_mut()
        };
        match instance_name.as_deref() {
            None => return refuse("instanceName is NULL".into()),
            Some("") => return refuse("instanceName is empty".into()),
            Some(_) => {}
        }
        let offers_me = !M::continuous_states().is_empty();
        if kind == FMI2_MODEL_EXCHANGE && !offers_me {
            return refuse(format!("fmuType {kind} requested, but this FMU implements Co-Simulation (fmuType 1) only"));
        }
        if kind != FMI2_CO_SIMULATION && kind != FMI2_MODEL_EXCHANGE {
            return refuse(format!(
                "fmuType {kind} requested, but this FMU implements Co-Simulation (fmuType 1){}",
                if offers_me { " and Model Exchange (fmuType 0)" } else { " only" }
            ));
        }
        let written = description::written::<M>();
        let expected = match written.as_ref() {
            Ok(w) => w.guid.clone(),
            Err(why) => return refuse(why.clone()),
        };
        let given = match c_str(guid, "fmuGUID", "fmi2Instantiate") {
            Ok(g) => g,
            Err(e) => return refuse(e.trim_start_matches("fmi2Instantiate: ").to_string()),
        };
        if given != expected {
            return refuse(format!("GUID mismatch: the importer expects {given}, this binary is {expected} (modelDescription.xml and binary are from different builds)"));
        }
        let mut inst = Box::new(Instance::<M>::new(expected, logger.clone(), logging_on != 0));
        inst.model_exchange = kind == FMI2_MODEL_EXCHANGE;
        inst.logger.call(&format!(
            "fmi2Instantiate: instance '{}' of {}",
            inst.logger.instance_name(),
            M::info().model_identifier
        ));
        Box::into_raw(inst) as fmi2Component
    }));
    made.unwrap_or_else(|_| {
        panics::take(); // no instance to log it through
        ptr::null_mut()
    })
}

pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    let _in_call = panics::InCall::enter();
    if let Some(inst) = instance::<M>(c, "fmi2FreeInstance") {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            inst.logger.call("fmi2FreeInstance");
            inst.header.magic = 0;
            drop(Box::from_raw(inst as *mut Instance<M>));
        }));
    }
}

pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetDebugLogging", |inst| {
        let f = "fmi2SetDebugLogging";
        if n > 0 && categories.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{f}: argument 'categories' is NULL but nCategories = {n}"));
        }
        let names = match slice(categories, n, "categories", f, "nvr =").and_then(|cats| {
            cats.iter().map(|p| c_str(*p, "a category name", f).map(str::to_string)).collect::<Result<Vec<_>, _>>()
        }) {
            Ok(names) => names,
            Err(e) => return inst.fail(fmi2Status::Error, &e),
        };
        inst.set_debug_logging(on != 0, &names)
    })
}

pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    tol_defined: fmi2Boolean,
    tol: f64,
    start: f64,
    stop_defined: fmi2Boolean,
    stop: f64,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetupExperiment", |inst| {
        if inst.logger.traces_calls() {
            inst.logger.call(&format!(
                "fmi2SetupExperiment(toleranceDefined={tol_defined}, tolerance={}, startTime={}, stopTimeDefined={stop_defined}, stopTime={})",
                Num(tol),
                Num(start),
                Num(stop)
            ));
        }
        inst.setup_experiment((tol_defined != 0).then_some(tol), start, (stop_defined != 0).then_some(stop))
    })
}

pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2EnterInitializationMode", |inst| {
        inst.logger.call("fmi2EnterInitializationMode");
        inst.enter_initialization_mode()
    })
}

pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2ExitInitializationMode", |inst| {
        inst.logger.call("fmi2ExitInitializationMode");
        inst.exit_initialization_mode()
    })
}

pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2Terminate", |inst| {
        inst.logger.call("fmi2Terminate");
        inst.terminate()
    })
}

pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2Reset", |inst| {
        inst.logger.call("fmi2Reset");
        inst.reset()
    })
}

/// The shared body of the four `fmi2Get*` functions.
unsafe fn get_typed<M: Model, T>(
    c: fmi2Component,
    function: &str,
    base: BaseType,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut T,
    read: impl Fn(&Access<M>, &M, &mut Vec<std::ffi::CString>) -> T,
) -> fmi2Status {
    with_instance::<M>(c, function, |inst| {
        let (vrs, out) = match slice(vr, n, "vr", function, "nvr =")
            .and_then(|v| Ok((v, slice_mut(value, n, "value", function, "nvr =")?)))
        {
            Ok(pair) => pair,
            Err(e) => return inst.fail(fmi2Status::Error, &e),
        };
        let status =
            inst.get_values(base, function, vrs, |i, access, model, strings| out[i] = read(access, model, strings));
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("{function}(vr={vrs:?}) -> {status:?}"));
        }
        status
    })
}

pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut f64,
) -> fmi2Status {
    get_typed::<M, f64>(c, "fmi2GetReal", BaseType::Real, vr, n, value, |a, m, _| match a {
        Access::Real { get, .. } => get(m),
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut c_int,
) -> fmi2Status {
    get_typed::<M, c_int>(c, "fmi2GetInteger", BaseType::Integer, vr, n, value, |a, m, _| match a {
        Access::Integer { get, .. } => get(m),
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    get_typed::<M, fmi2Boolean>(c, "fmi2GetBoolean", BaseType::Boolean, vr, n, value, |a, m, _| match a {
        Access::Boolean { get, .. } => get(m) as fmi2Boolean,
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    get_typed::<M, fmi2String>(c, "fmi2GetString", BaseType::String, vr, n, value, |a, m, strings| match a {
        Access::String { get, .. } => Instance::<M>::keep_string(strings, &get(m)),
        _ => unreachable!("checked by get_values"),
    })
}

/// The shared body of the four `fmi2Set*` functions.
unsafe fn set_typed<'v, M: Model, T: Copy>(
    c: fmi2Component,
    function: &str,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const T,
    convert: impl Fn(T) -> Result<Value<'v>, String>,
) -> fmi2Status {
    with_instance::<M>(c, function, |inst| {
        let converted = slice(vr, n, "vr", function, "nvr =").and_then(|vrs| {
            let values = slice(value, n, "value", function, "nvr =")?;
            let values = values.iter().map(|v| convert(*v)).collect::<Result<Vec<_>, _>>()?;
            Ok((vrs, values))
        });
        let (vrs, values) = match converted {
            Ok(pair) => pair,
            Err(e) => return inst.fail(fmi2Status::Error, &e),
        };
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("{function}(vr={vrs:?})"));
        }
        inst.set_values(function, vrs, &values)
    })
}

pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const f64,
) -> fmi2Status {
    set_typed::<M, f64>(c, "fmi2SetReal", vr, n, value, |x| Ok(Value::Real(x)))
}

pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const c_int,
) -> fmi2Status {
    set_typed::<M, c_int>(c, "fmi2SetInteger", vr, n, value, |x| Ok(Value::Integer(x)))
}

pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    set_typed::<M, fmi2Boolean>(c, "fmi2SetBoolean", vr, n, value, |x| Ok(Value::Boolean(x != 0)))
}

pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    set_typed::<M, fmi2String>(c, "fmi2SetString", vr, n, value, |p| {
        c_str(p, "a string value", "fmi2SetString").map(Value::String)
    })
}

pub unsafe fn do_step<M: Model>(c: fmi2Component, t: f64, h: f64, _no_set_prior: fmi2Boolean) -> fmi2Status {
    with_instance::<M>(c, "fmi2DoStep", |inst| {
        let status = inst.do_step(t, h);
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("fmi2DoStep(t={}, h={}) -> {status:?}", Num(t), Num(h)));
        }
        status
    })
}

// --- Model Exchange ------------------------------------------------------------------------------

/// Runs `body` on the Model Exchange instance behind `c`; a Co-Simulation instance is refused
/// (`fmi2Error`, logged), as is a NULL or foreign pointer.
unsafe fn with_me_instance<M: Model>(
    c: fmi2Component,
    function: &str,
    body: impl FnOnce(&mut Instance<M>) -> fmi2Status,
) -> fmi2Status {
    with_instance::<M>(c, function, |inst| {
        if !inst.model_exchange {
            return inst.fail(
                fmi2Status::Error,
                &format!("{function}: this instance was instantiated for Co-Simulation, not Model Exchange"),
            );
        }
        let status = body(inst);
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("{function} -> {status:?}"));
        }
        status
    })
}

pub unsafe fn enter_event_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    with_me_instance::<M>(c, "fmi2EnterEventMode", |inst| inst.enter_event_mode())
}

pub unsafe fn new_discrete_states<M: Model>(c: fmi2Component, info: *mut fmi2EventInfo) -> fmi2Status {
    let f = "fmi2NewDiscreteStates";
    with_me_instance::<M>(c, f, |inst| {
        if info.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{f}: argument 'fmi2eventInfo' is NULL"));
        }
        match inst.new_discrete_states() {
            Ok(i) => {
                *info = i;
                fmi2Status::OK
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn enter_continuous_time_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    with_me_instance::<M>(c, "fmi2EnterContinuousTimeMode", |inst| inst.enter_continuous_time_mode())
}

pub unsafe fn completed_integrator_step<M: Model>(
    c: fmi2Component,
    _no_set_prior: fmi2Boolean,
    enter_event_mode: *mut fmi2Boolean,
    terminate_simulation: *mut fmi2Boolean,
) -> fmi2Status {
    let f = "fmi2CompletedIntegratorStep";
    with_me_instance::<M>(c, f, |inst| {
        if enter_event_mode.is_null() || terminate_simulation.is_null() {
            return inst
                .fail(fmi2Status::Error, &format!("{f}: argument 'enterEventMode' or 'terminateSimulation' is NULL"));
        }
        match inst.completed_integrator_step() {
            Ok((event, terminate)) => {
                *enter_event_mode = event as fmi2Boolean;
                *terminate_simulation = terminate as fmi2Boolean;
                fmi2Status::OK
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn set_time<M: Model>(c: fmi2Component, t: f64) -> fmi2Status {
    with_me_instance::<M>(c, "fmi2SetTime", |inst| inst.set_time(t))
}

pub unsafe fn set_continuous_states<M: Model>(c: fmi2Component, x: *const f64, nx: usize) -> fmi2Status {
    let f = "fmi2SetContinuousStates";
    with_me_instance::<M>(c, f, |inst| match slice(x, nx, "x", f, "nx =") {
        Ok(x) => inst.set_continuous_states(x),
        Err(e) => inst.fail(fmi2Status::Error, &e),
    })
}

/// `fmi2GetDerivatives` (`derivatives`) or `fmi2GetContinuousStates`.
pub unsafe fn get_continuous<M: Model>(c: fmi2Component, x: *mut f64, nx: usize, derivatives: bool) -> fmi2Status {
    let f = if derivatives { "fmi2GetDerivatives" } else { "fmi2GetContinuousStates" };
    with_me_instance::<M>(c, f, |inst| {
        match slice_mut(x, nx, if derivatives { "derivatives" } else { "x" }, f, "nx =") {
            Ok(out) => inst.get_continuous(out, derivatives),
            Err(e) => inst.fail(fmi2Status::Error, &e),
        }
    })
}

pub unsafe fn get_event_indicators<M: Model>(c: fmi2Component, _z: *mut f64, ni: usize) -> fmi2Status {
    with_me_instance::<M>(c, "fmi2GetEventIndicators", |inst| inst.get_event_indicators(ni))
}

pub unsafe fn get_nominals<M: Model>(c: fmi2Component, x: *mut f64, nx: usize) -> fmi2Status {
    let f = "fmi2GetNominalsOfContinuousStates";
    with_me_instance::<M>(c, f, |inst| match slice_mut(x, nx, "x_nominal", f, "nx =") {
        Ok(out) => inst.get_nominals(out),
        Err(e) => inst.fail(fmi2Status::Error, &e),
    })
}

/// A function the FMU declares it does not support: logs why, `fmi2Error`.
pub unsafe fn unsupported<M: Model>(c: fmi2Component, function: &str, why: &str) -> fmi2Status {
    with_instance::<M>(c, function, |inst| inst.fail(fmi2Status::Error, &format!("{function} is not supported: {why}")))
}

/// The live snapshot behind an `fmi2FMUstate`, if it is one of this library and model.
unsafe fn boxed<'a, M: Model>(s: fmi2FMUstate) -> Option<&'a mut Boxed<M>> {
    if s.is_null() {
        return None;
    }
    // SAFETY: as for instances: the first three fields are plain C, checked
    // before the rest is trusted (see `identity`).
    let head = &*(s as *const [u64; 3]);
    let ours =
        head[0] == STATE_MAGIC && head[1] as usize == identity::library() && head[2] == identity::model_tag::<M>();
    ours.then(|| &mut *(s as *mut Boxed<M>))
}

/// Whether `s` is a live FMU state of another FMU of this project.
unsafe fn foreign_state(s: fmi2FMUstate) -> bool {
    !s.is_null() && *(s as *const u64) == STATE_MAGIC
}

fn new_boxed<M: Model>(guid: &str, snapshot: snapshot::Snapshot<M>) -> fmi2FMUstate {
    let b = Boxed {
        tag: STATE_MAGIC,
        library: identity::library(),
        model: identity::model_tag::<M>(),
        guid: guid.to_string(),
        snapshot,
    };
    Box::into_raw(Box::new(b)) as fmi2FMUstate
}

/// Stores `snapshot` in `*out`: into the state already there if it is ours, else a new one.
unsafe fn store_state<M: Model>(inst: &Instance<M>, out: *mut fmi2FMUstate, snapshot: snapshot::Snapshot<M>) {
    match boxed::<M>(*out) {
        Some(existing) if existing.guid == inst.guid => existing.snapshot = snapshot,
        _ => *out = new_boxed(&inst.guid, snapshot),
    }
}

/// The snapshot behind `s` if it is a live state of this very FMU.
unsafe fn our_state<'a, M: Model>(
    inst: &Instance<M>,
    s: fmi2FMUstate,
    function: &str,
) -> Result<&'a snapshot::Snapshot<M>, fmi2Status> {
    match boxed::<M>(s) {
        None if s.is_null() => Err(inst.fail(fmi2Status::Error, &format!("{function}: FMUstate is NULL"))),
        None if foreign_state(s) => Err(inst.fail(
            fmi2Status::Error,
            &format!("{function}: FMUstate is a state of another FMU library, not of this FMU"),
        )),
        None => Err(inst.fail(
            fmi2Status::Error,
            &format!("{function}: FMUstate is not a live state of this FMU (freed, or from another FMU)"),
        )),
        Some(b) if b.guid != inst.guid => {
            Err(inst.fail(fmi2Status::Error, &format!("{function}: FMUstate belongs to the FMU with GUID {}", b.guid)))
        }
        Some(b) => Ok(&b.snapshot),
    }
}

pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    with_instance::<M>(c, "fmi2GetFMUstate", |inst| {
        inst.logger.call("fmi2GetFMUstate");
        if s.is_null() {
            return inst.fail(fmi2Status::Error, "fmi2GetFMUstate: FMUstate pointer is NULL");
        }
        store_state(inst, s, inst.snapshot());
        fmi2Status::OK
    })
}

pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetFMUstate", |inst| {
        inst.logger.call("fmi2SetFMUstate");
        match our_state(inst, s, "fmi2SetFMUstate") {
            Ok(snapshot) => match inst.validate(snapshot) {
                Ok(()) => {
                    inst.restore(snapshot);
                    fmi2Status::OK
                }
                Err(e) => inst.fail(fmi2Status::Error, &format!("fmi2SetFMUstate: FMU state refused: {e}")),
            },
            Err(status) => status,
        }
    })
}

pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    with_instance::<M>(c, "fmi2FreeFMUstate", |inst| {
        inst.logger.call("fmi2FreeFMUstate");
        if s.is_null() {
            return inst.fail(fmi2Status::Error, "fmi2FreeFMUstate: FMUstate pointer is NULL");
        }
        if (*s).is_null() {
            return fmi2Status::OK;
        }
        match boxed::<M>(*s) {
            Some(b) => {
                b.tag = 0;
                drop(Box::from_raw(b as *mut Boxed<M>));
                *s = ptr::null_mut();
                fmi2Status::OK
            }
            None => inst.fail(fmi2Status::Error, "fmi2FreeFMUstate: FMUstate is not a live state of this FMU"),
        }
    })
}

pub unsafe fn serialized_fmu_state_size<M: Model>(c: fmi2Component, s: fmi2FMUstate, size: *mut usize) -> fmi2Status {
    with_instance::<M>(c, "fmi2SerializedFMUstateSize", |inst| {
        let f = "fmi2SerializedFMUstateSize";
        if size.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{f}: size pointer is NULL"));
        }
        let bytes = match our_state(inst, s, f) {
            Ok(snapshot) => inst.serialize(snapshot),
            Err(status) => return status,
        };
        match bytes {
            Ok(bytes) => {
                *size = bytes.len();
                fmi2Status::OK
            }
            Err(e) => inst.fail(fmi2Status::Error, &format!("{f}: {e}")),
        }
    })
}

pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    s: fmi2FMUstate,
    out: *mut c_char,
    size: usize,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SerializeFMUstate", |inst| {
        let f = "fmi2SerializeFMUstate";
        if out.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{f}: serializedState is NULL"));
        }
        let bytes = match our_state(inst, s, f).map(|snapshot| inst.serialize(snapshot)) {
            Ok(Ok(bytes)) => bytes,
            Ok(Err(e)) => return inst.fail(fmi2Status::Error, &format!("{f}: {e}")),
            Err(status) => return status,
        };
        if size < bytes.len() {
            return inst.fail(
                fmi2Status::Error,
                &format!("{f}: buffer of {size} bytes is too small for {} bytes", bytes.len()),
            );
        }
        ptr::copy_nonoverlapping(bytes.as_ptr(), out as *mut u8, bytes.len());
        fmi2Status::OK
    })
}

pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    bytes: *const c_char,
    size: usize,
    s: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2DeSerializeFMUstate", |inst| {
        let f = "fmi2DeSerializeFMUstate";
        if s.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{f}: FMUstate pointer is NULL"));
        }
        if bytes.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{f}: serializedState is NULL"));
        }
        let data = std::slice::from_raw_parts(bytes as *const u8, size);
        match inst.deserialize(data) {
            Ok(snapshot) => {
                store_state(inst, s, snapshot);
                fmi2Status::OK
            }
            Err(e) => inst.fail(fmi2Status::Error, &format!("{f}: {e}")),
        }
    })
}

unsafe fn status_query<M: Model, T>(
    c: fmi2Component,
    function: &str,
    kind: c_int,
    out: *mut T,
    answer: impl FnOnce(&Instance<M>, c_int) -> Option<Result<T, fmi2Status>>,
) -> fmi2Status {
    with_instance::<M>(c, function, |inst| {
        if out.is_null() {
            return inst.fail(fmi2Status::Error, &format!("{function}: value pointer is NULL"));
        }
        match answer(inst, kind) {
            Some(Ok(v)) => {
                *out = v;
                fmi2Status::OK
            }
            Some(Err(status)) => status,
            None => inst.fail(
                fmi2Status::Discard,
                &format!("{function}: status kind {kind} is not available (fmi2DoStep is synchronous)"),
            ),
        }
    })
}

pub unsafe fn get_status<M: Model>(c: fmi2Component, kind: c_int, v: *mut fmi2Status) -> fmi2Status {
    status_query::<M, fmi2Status>(c, "fmi2GetStatus", kind, v, |_, _| None)
}

pub unsafe fn get_real_status<M: Model>(c: fmi2Component, kind: c_int, v: *mut f64) -> fmi2Status {
    status_query::<M, f64>(c, "fmi2GetRealStatus", kind, v, |inst, kind| {
        (kind == FMI2_LAST_SUCCESSFUL_TIME).then(|| inst.last_successful_time())
    })
}

pub unsafe fn get_integer_status<M: Model>(c: fmi2Component, kind: c_int, v: *mut c_int) -> fmi2Status {
    status_query::<M, c_int>(c, "fmi2GetIntegerStatus", kind, v, |_, _| None)
}

pub unsafe fn get_boolean_status<M: Model>(c: fmi2Component, kind: c_int, v: *mut fmi2Boolean) -> fmi2Status {
    status_query::<M, fmi2Boolean>(c, "fmi2GetBooleanStatus", kind, v, |inst, kind| {
        (kind == FMI2_TERMINATED).then(|| inst.terminated().map(|t| t as fmi2Boolean))
    })
}

pub unsafe fn get_string_status<M: Model>(c: fmi2Component, kind: c_int, v: *mut fmi2String) -> fmi2Status {
    status_query::<M, fmi2String>(c, "fmi2GetStringStatus", kind, v, |_, _| None)
}

/// Writes the generated `modelDescription.xml` into `buf`, snprintf-style.
pub unsafe fn model_description_xml<M: Model>(buf: *mut c_char, len: usize) -> usize {
    panics::install();
    let _in_call = panics::InCall::enter();
    // A description that breaks the rules has no XML: the empty string (fmi2Instantiate logs why).
    let xml = catch_unwind(|| description::written::<M>().as_ref().as_ref().map_or(String::new(), |w| w.xml.clone()))
        .unwrap_or_else(|_| {
            panics::take();
            String::new()
        });
    if !buf.is_null() && len > 0 {
        let n = xml.len().min(len - 1);
        ptr::copy_nonoverlapping(xml.as_ptr(), buf as *mut u8, n);
        *buf.add(n) = 0;
    }
    xml.len()
}
