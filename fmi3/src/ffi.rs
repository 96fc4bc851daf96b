//! The C entry points of FMI 3.0: one generic function per function of `fmi3Functions.h`, which
//! the `export_fmi3!` macro wraps in an `extern "C"` symbol.
//!
//! As in the `fmi2` layer, each function turns raw pointers into references and slices, refusing
//! NULL where the standard does not allow it, and runs the body under `catch_unwind`: no panic
//! crosses into the importer; a panic puts the instance into its error state and returns
//! `fmi3Error`, with the message logged through `fmi3LogMessageCallback`. An instance or FMU state
//! of the FMI 2.0 API (of the same library) is not one of this API and is refused.

#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use crate::ctypes::*;
use crate::description;
use crate::instance::{self, Kind};
use fmi2::ffi::{c_str, slice, slice_mut};
use fmi2::identity::{self, api_model_tag, Header, INSTANCE_MAGIC, STATE_MAGIC};
use fmi2::instance::{Instance, Value};
use fmi2::logging::{self, Logger, Num};
use fmi2::panics;
use fmi2::snapshot::{self, Boxed};
use fmi2::state::{Api, State};
use fmi2::variables::Access;
use fmi2::Model;
use std::ffi::{CStr, CString};
use std::os::raw::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

pub fn version() -> *const c_char {
    c"3.0".as_ptr()
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    panics::take().unwrap_or_else(|| panics::payload_text(payload))
}

/// The instance behind `c`, if it is a live FMI 3.0 instance of this library and model (see
/// `fmi2::identity` for what can be told apart). A live FMI 2.0 instance of this project (this
/// library's or another's) is refused with a message through the FMI 2.0 logger it was given;
/// an FMI 3.0 instance of another library is refused without one (its header carries no 3.0
/// logger), as is anything else.
unsafe fn instance<'a, M: Model>(c: fmi3Instance, function: &str) -> Option<&'a mut Instance<M>> {
    if c.is_null() {
        return None;
    }
    // SAFETY: every instance of this project starts with a repr(C) `Header`; the rest is
    // trusted only when the header says the instance is an FMI 3.0 one of this library and model.
    let header = &*(c as *const Header);
    if header.is_ours_for::<M>(Api::Fmi3) {
        return Some(&mut *(c as *mut Instance<M>));
    }
    if header.magic == INSTANCE_MAGIC && header.logger.is_some() {
        let message = format!(
            "{function}: this instance of {} is not an FMI 3.0 instance of {}: refused (an FMI 2.0 instance is \
             called with the fmi2 functions only)",
            header.model_identifier(),
            M::info().model_identifier
        );
        logging::emit_raw(
            header.logger,
            header.environment,
            header.instance_name,
            fmi2::ctypes::fmi2Status::Error,
            "logStatusError",
            &message,
        );
    }
    None
}

/// Runs `body` on the instance behind `c`, catching panics.
unsafe fn with_instance<M: Model>(
    c: fmi3Instance,
    function: &str,
    body: impl FnOnce(&mut Instance<M>) -> fmi3Status,
) -> fmi3Status {
    let _in_call = panics::InCall::enter();
    let Some(inst) = instance::<M>(c, function) else {
        return fmi3Status::Error;
    };
    let raw: *mut Instance<M> = inst;
    match catch_unwind(AssertUnwindSafe(|| body(&mut *raw))) {
        Ok(status) => status,
        Err(payload) => {
            let message = panic_message(payload.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                let inst = &mut *raw;
                inst.state = State::Error;
                instance::fail(
                    inst,
                    fmi3Status::Error,
                    &format!("{function}: internal error ({message}); the instance is now in the error state: fmi3Reset or fmi3SetFMUState recover it"),
                );
            }));
            fmi3Status::Error
        }
    }
}

/// `fmi3InstantiateCoSimulation`. Refused (NULL, with the reason logged through `log`): a NULL or
/// empty name, another instantiation token, Event Mode asked for (`hasEventMode` is false),
/// intermediate variables asked for (`providesIntermediateUpdate` is false).
pub unsafe fn instantiate_co_simulation<M: Model>(
    name: fmi3String,
    token: fmi3String,
    _resources: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required_intermediate: *const fmi3ValueReference,
    n_required_intermediate: usize,
    environment: fmi3InstanceEnvironment,
    log: Option<fmi3LogMessageCallback>,
    _intermediate_update: Option<fmi3IntermediateUpdateCallback>,
) -> fmi3Instance {
    instantiate::<M>("fmi3InstantiateCoSimulation", false, name, token, logging_on, environment, log, || {
        if event_mode_used != 0 {
            return Some("eventModeUsed is true, but this FMU has no Event Mode (hasEventMode = false)".into());
        }
        if n_required_intermediate > 0 {
            return Some(format!(
                "{n_required_intermediate} requiredIntermediateVariables asked for, but this FMU provides no \
                 intermediate update (providesIntermediateUpdate = false)"
            ));
        }
        None
    })
}

/// `fmi3InstantiateModelExchange`, for a model that declares continuous states. Refused (NULL,
/// with the reason logged through `log`): a model without continuous states (Co-Simulation
/// only), a NULL or empty name, another instantiation token.
pub unsafe fn instantiate_model_exchange<M: Model>(
    name: fmi3String,
    token: fmi3String,
    _resources: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log: Option<fmi3LogMessageCallback>,
) -> fmi3Instance {
    instantiate::<M>("fmi3InstantiateModelExchange", true, name, token, logging_on, environment, log, || {
        M::continuous_states().is_empty().then(|| {
            format!(
                "{} implements Co-Simulation only (fmi3InstantiateCoSimulation): it declares no continuous states",
                M::info().model_identifier
            )
        })
    })
}

/// The checks both instantiation functions make (`function`: its name), and the new instance
/// (`model_exchange`: for Model Exchange); `refused` gives the reason the interface's own
/// arguments are refused, if any.
unsafe fn instantiate<M: Model>(
    function: &str,
    model_exchange: bool,
    name: fmi3String,
    token: fmi3String,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log: Option<fmi3LogMessageCallback>,
    refused: impl FnOnce() -> Option<String>,
) -> fmi3Instance {
    panics::install();
    let _in_call = panics::InCall::enter();
    let made = catch_unwind(AssertUnwindSafe(|| {
        let f = function;
        let instance_name =
            if name.is_null() { None } else { Some(CStr::from_ptr(name).to_string_lossy().into_owned()) };
        let logger = Logger::new_fmi3(log, environment, instance_name.as_deref().unwrap_or("?"), logging_on != 0);
        let refuse = |why: String| {
            logger.status(fmi2::ctypes::fmi2Status::Error, &format!("{f}: {why}"));
            ptr::null_mut()
        };
        match instance_name.as_deref() {
            None => return refuse("instanceName is NULL".into()),
            Some("") => return refuse("instanceName is empty".into()),
            Some(_) => {}
        }
        if let Some(why) = refused() {
            return refuse(why);
        }
        let written = description::written::<M>();
        let expected = match written.as_ref() {
            Ok(w) => w.token.clone(),
            Err(why) => return refuse(why.clone()),
        };
        let given = match c_str(token, "instantiationToken", f) {
            Ok(g) => g,
            Err(e) => return refuse(e.trim_start_matches(&format!("{f}: ")).to_string()),
        };
        if given != expected {
            return refuse(format!("instantiationToken mismatch: the importer expects {given}, this binary is {expected} (modelDescription.xml and binary are from different builds)"));
        }
        let mut inst = Box::new(Instance::<M>::new_for(Api::Fmi3, expected, logger.clone(), logging_on != 0));
        inst.model_exchange = model_exchange;
        inst.logger.call(&format!("{f}: instance '{}' of {}", inst.logger.instance_name(), M::info().model_identifier));
        Box::into_raw(inst) as fmi3Instance
    }));
    made.unwrap_or_else(|_| {
        panics::take();
        ptr::null_mut()
    })
}

/// `fmi3InstantiateScheduledExecution`: this FMU does not implement Scheduled Execution; NULL,
/// with the reason logged through `log`.
pub unsafe fn instantiate_other<M: Model>(
    function: &str,
    name: fmi3String,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log: Option<fmi3LogMessageCallback>,
) -> fmi3Instance {
    panics::install();
    let _in_call = panics::InCall::enter();
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let instance_name = if name.is_null() { "?".into() } else { CStr::from_ptr(name).to_string_lossy() };
        let logger = Logger::new_fmi3(log, environment, &instance_name, logging_on != 0);
        let offers = if M::continuous_states().is_empty() {
            "Co-Simulation only (fmi3InstantiateCoSimulation)"
        } else {
            "Co-Simulation and Model Exchange (fmi3InstantiateCoSimulation, fmi3InstantiateModelExchange)"
        };
        logger.status(
            fmi2::ctypes::fmi2Status::Error,
            &format!("{function}: {} implements {offers}", M::info().model_identifier),
        );
    }));
    ptr::null_mut()
}

pub unsafe fn free_instance<M: Model>(c: fmi3Instance) {
    let _in_call = panics::InCall::enter();
    if let Some(inst) = instance::<M>(c, "fmi3FreeInstance") {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            inst.logger.call("fmi3FreeInstance");
            inst.header.magic = 0;
            drop(Box::from_raw(inst as *mut Instance<M>));
        }));
    }
}

pub unsafe fn set_debug_logging<M: Model>(
    c: fmi3Instance,
    on: fmi3Boolean,
    n: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    with_instance::<M>(c, "fmi3SetDebugLogging", |inst| {
        let f = "fmi3SetDebugLogging";
        let names = match slice(categories, n, "categories", f, "its size is").and_then(|cats| {
            cats.iter().map(|p| c_str(*p, "a category name", f).map(str::to_string)).collect::<Result<Vec<_>, _>>()
        }) {
            Ok(names) => names,
            Err(e) => return instance::fail(inst, fmi3Status::Error, &e),
        };
        inst.set_debug_logging(on != 0, &names).into()
    })
}

pub unsafe fn enter_initialization_mode<M: Model>(
    c: fmi3Instance,
    tol_defined: fmi3Boolean,
    tol: f64,
    start: f64,
    stop_defined: fmi3Boolean,
    stop: f64,
) -> fmi3Status {
    with_instance::<M>(c, "fmi3EnterInitializationMode", |inst| {
        if inst.logger.traces_calls() {
            inst.logger.call(&format!(
                "fmi3EnterInitializationMode(toleranceDefined={tol_defined}, tolerance={}, startTime={}, stopTimeDefined={stop_defined}, stopTime={})",
                Num(tol),
                Num(start),
                Num(stop)
            ));
        }
        instance::enter_initialization_mode(
            inst,
            (tol_defined != 0).then_some(tol),
            start,
            (stop_defined != 0).then_some(stop),
        )
    })
}

pub unsafe fn exit_initialization_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    with_instance::<M>(c, "fmi3ExitInitializationMode", |inst| {
        inst.logger.call("fmi3ExitInitializationMode");
        instance::exit_initialization_mode(inst)
    })
}

pub unsafe fn terminate<M: Model>(c: fmi3Instance) -> fmi3Status {
    with_instance::<M>(c, "fmi3Terminate", |inst| {
        inst.logger.call("fmi3Terminate");
        instance::terminate(inst)
    })
}

pub unsafe fn reset<M: Model>(c: fmi3Instance) -> fmi3Status {
    with_instance::<M>(c, "fmi3Reset", |inst| {
        inst.logger.call("fmi3Reset");
        inst.reset().into()
    })
}

/// The value reference of `time` in the description of `M`.
fn time_vr<M: Model>() -> u32 {
    match description::written::<M>().as_ref() {
        Ok(w) => w.time_vr,
        // No description: no instance either (instantiation refuses it).
        Err(_) => u32::MAX,
    }
}

/// `Err` naming the mismatch unless `n_values == n_vrs` (every variable is a scalar).
fn scalar_count(n_vrs: usize, n_values: usize, function: &str) -> Result<(), String> {
    if n_values == n_vrs {
        Ok(())
    } else {
        Err(format!(
            "{function}: nValues = {n_values} differs from nValueReferences = {n_vrs}: every variable of this FMU is a scalar"
        ))
    }
}

/// The shared body of the `fmi3Get*` functions of the types this layer has.
unsafe fn get_typed<M: Model, T>(
    c: fmi3Instance,
    function: &str,
    kind: Kind,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *mut T,
    n_values: usize,
    read: impl Fn(Option<(&Access<M>, &M)>, f64, &mut Vec<CString>) -> T,
) -> fmi3Status {
    with_instance::<M>(c, function, |inst| {
        let pair = scalar_count(n, n_values, function)
            .and_then(|()| slice(vr, n, "valueReferences", function, "its size is"))
            .and_then(|v| Ok((v, slice_mut(value, n, "values", function, "its size is")?)));
        let (vrs, out) = match pair {
            Ok(pair) => pair,
            Err(e) => return instance::fail(inst, fmi3Status::Error, &e),
        };
        let status = instance::get_values(inst, kind, function, vrs, time_vr::<M>(), |i, var, now, strings| {
            out[i] = read(var, now, strings)
        });
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("{function}(vr={vrs:?}) -> {status:?}"));
        }
        status
    })
}

pub unsafe fn get_float64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *mut f64,
    n_values: usize,
) -> fmi3Status {
    get_typed::<M, f64>(c, "fmi3GetFloat64", Kind::Float64, vr, n, value, n_values, |var, now, _| match var {
        Some((Access::Real { get, .. }, m)) => get(m),
        None => now,
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_int32<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *mut i32,
    n_values: usize,
) -> fmi3Status {
    get_typed::<M, i32>(c, "fmi3GetInt32", Kind::Int32, vr, n, value, n_values, |var, _, _| match var {
        Some((Access::Integer { get, .. }, m)) => get(m),
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_int64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *mut i64,
    n_values: usize,
) -> fmi3Status {
    get_typed::<M, i64>(c, "fmi3GetInt64", Kind::Int64, vr, n, value, n_values, |var, _, _| match var {
        Some((Access::Integer { get, .. }, m)) => i64::from(get(m)),
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_boolean<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *mut fmi3Boolean,
    n_values: usize,
) -> fmi3Status {
    get_typed::<M, fmi3Boolean>(c, "fmi3GetBoolean", Kind::Boolean, vr, n, value, n_values, |var, _, _| match var {
        Some((Access::Boolean { get, .. }, m)) => get(m) as fmi3Boolean,
        _ => unreachable!("checked by get_values"),
    })
}

pub unsafe fn get_string<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *mut fmi3String,
    n_values: usize,
) -> fmi3Status {
    get_typed::<M, fmi3String>(c, "fmi3GetString", Kind::String, vr, n, value, n_values, |var, _, strings| match var {
        Some((Access::String { get, .. }, m)) => Instance::<M>::keep_string(strings, &get(m)),
        _ => unreachable!("checked by get_values"),
    })
}

/// The shared body of the `fmi3Set*` functions of the types this layer has.
unsafe fn set_typed<'v, M: Model, T: Copy>(
    c: fmi3Instance,
    function: &str,
    kind: Kind,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *const T,
    n_values: usize,
    convert: impl Fn(T) -> Result<Value<'v>, String>,
) -> fmi3Status {
    with_instance::<M>(c, function, |inst| {
        let converted = scalar_count(n, n_values, function)
            .and_then(|()| slice(vr, n, "valueReferences", function, "its size is"))
            .and_then(|vrs| {
                let values = slice(value, n, "values", function, "its size is")?;
                let values = values.iter().map(|v| convert(*v)).collect::<Result<Vec<_>, _>>()?;
                Ok((vrs, values))
            });
        let (vrs, values) = match converted {
            Ok(pair) => pair,
            Err(e) => return instance::fail(inst, fmi3Status::Error, &e),
        };
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("{function}(vr={vrs:?})"));
        }
        instance::set_values(inst, kind, function, vrs, &values)
    })
}

pub unsafe fn set_float64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *const f64,
    n_values: usize,
) -> fmi3Status {
    set_typed::<M, f64>(c, "fmi3SetFloat64", Kind::Float64, vr, n, value, n_values, |x| Ok(Value::Real(x)))
}

pub unsafe fn set_int32<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *const i32,
    n_values: usize,
) -> fmi3Status {
    set_typed::<M, i32>(c, "fmi3SetInt32", Kind::Int32, vr, n, value, n_values, |x| Ok(Value::Integer(x)))
}

pub unsafe fn set_int64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *const i64,
    n_values: usize,
) -> fmi3Status {
    set_typed::<M, i64>(c, "fmi3SetInt64", Kind::Int64, vr, n, value, n_values, |x| {
        i32::try_from(x)
            .map(Value::Integer)
            .map_err(|_| format!("fmi3SetInt64: {x} is no item of any enumeration of this FMU (items are 32-bit)"))
    })
}

pub unsafe fn set_boolean<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *const fmi3Boolean,
    n_values: usize,
) -> fmi3Status {
    set_typed::<M, fmi3Boolean>(c, "fmi3SetBoolean", Kind::Boolean, vr, n, value, n_values, |x| {
        Ok(Value::Boolean(x != 0))
    })
}

pub unsafe fn set_string<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    value: *const fmi3String,
    n_values: usize,
) -> fmi3Status {
    set_typed::<M, fmi3String>(c, "fmi3SetString", Kind::String, vr, n, value, n_values, |p| {
        c_str(p, "a string value", "fmi3SetString").map(Value::String)
    })
}

/// `fmi3Get<type>`/`fmi3Set<type>` of a type no variable of this FMU has (`Float32`, the 8-, 16-
/// and unsigned integers, `Binary`, `Clock`): in a state that allows the call, an empty request
/// is `fmi3OK` and any value reference is refused, naming it.
pub unsafe fn no_such_type<M: Model>(
    c: fmi3Instance,
    function: &str,
    type_name: &str,
    get: bool,
    vr: *const fmi3ValueReference,
    n: usize,
) -> fmi3Status {
    with_instance::<M>(c, function, |inst| {
        let call = if get { crate::state::Call::GetValues } else { crate::state::Call::SetValues };
        if let Err(s) = instance::check_sequence(inst, call, function) {
            return s;
        }
        match slice(vr, n, "valueReferences", function, "its size is") {
            Err(e) => instance::fail(inst, fmi3Status::Error, &e),
            Ok([]) => fmi3Status::OK,
            Ok([first, ..]) => instance::fail(
                inst,
                fmi3Status::Error,
                &format!("{function}: value reference {first} is no {type_name} variable: this FMU has no {type_name} variables"),
            ),
        }
    })
}

pub unsafe fn do_step<M: Model>(
    c: fmi3Instance,
    t: f64,
    h: f64,
    _no_set_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut f64,
) -> fmi3Status {
    with_cs_instance::<M>(c, "fmi3DoStep", |inst| {
        for (p, what) in [
            (event_handling_needed.is_null(), "eventHandlingNeeded"),
            (terminate_simulation.is_null(), "terminateSimulation"),
            (early_return.is_null(), "earlyReturn"),
            (last_successful_time.is_null(), "lastSuccessfulTime"),
        ] {
            if p {
                return instance::fail(inst, fmi3Status::Error, &format!("fmi3DoStep: argument '{what}' is NULL"));
            }
        }
        // Written first, so that they hold defined values whatever happens (a caught panic too).
        *event_handling_needed = 0;
        *early_return = 0;
        *terminate_simulation = 0;
        *last_successful_time = inst.time;
        let outcome = instance::do_step(inst, t, h);
        *terminate_simulation = outcome.terminate as fmi3Boolean;
        *last_successful_time = outcome.last_successful_time;
        outcome.status
    })
}

/// Runs `body` on the Co-Simulation instance behind `c`; a Model Exchange instance is refused
/// (`fmi3Error`, logged).
unsafe fn with_cs_instance<M: Model>(
    c: fmi3Instance,
    function: &str,
    body: impl FnOnce(&mut Instance<M>) -> fmi3Status,
) -> fmi3Status {
    with_instance::<M>(c, function, |inst| {
        if inst.model_exchange {
            return instance::fail(
                inst,
                fmi3Status::Error,
                &format!("{function}: this instance was instantiated for Model Exchange, not Co-Simulation"),
            );
        }
        body(inst)
    })
}

// -- Model Exchange ---------------------------------------------------------------------------

/// Runs `body` on the Model Exchange instance behind `c`; a Co-Simulation instance is refused
/// (`fmi3Error`, logged, naming `cs_reason` when the function has a Co-Simulation meaning this
/// FMU does not provide), as is a NULL or foreign pointer.
unsafe fn with_me_instance<M: Model>(
    c: fmi3Instance,
    function: &str,
    body: impl FnOnce(&mut Instance<M>) -> fmi3Status,
) -> fmi3Status {
    with_instance::<M>(c, function, |inst| {
        if !inst.model_exchange {
            let message = match function {
                "fmi3EnterEventMode" | "fmi3UpdateDiscreteStates" => format!(
                    "{function} is not supported: hasEventMode is false: this FMU has no Event Mode in \
                     Co-Simulation (this instance was instantiated for Co-Simulation)"
                ),
                _ => format!("{function}: this instance was instantiated for Co-Simulation, not Model Exchange"),
            };
            return instance::fail(inst, fmi3Status::Error, &message);
        }
        let status = body(inst);
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("{function} -> {status:?}"));
        }
        status
    })
}

pub unsafe fn enter_event_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    with_me_instance::<M>(c, "fmi3EnterEventMode", instance::enter_event_mode)
}

pub unsafe fn update_discrete_states<M: Model>(
    c: fmi3Instance,
    discrete_states_need_update: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    nominals_changed: *mut fmi3Boolean,
    values_changed: *mut fmi3Boolean,
    next_event_time_defined: *mut fmi3Boolean,
    next_event_time: *mut f64,
) -> fmi3Status {
    let f = "fmi3UpdateDiscreteStates";
    with_me_instance::<M>(c, f, |inst| {
        for (null, what) in [
            (discrete_states_need_update.is_null(), "discreteStatesNeedUpdate"),
            (terminate_simulation.is_null(), "terminateSimulation"),
            (nominals_changed.is_null(), "nominalsOfContinuousStatesChanged"),
            (values_changed.is_null(), "valuesOfContinuousStatesChanged"),
            (next_event_time_defined.is_null(), "nextEventTimeDefined"),
            (next_event_time.is_null(), "nextEventTime"),
        ] {
            if null {
                return instance::fail(inst, fmi3Status::Error, &format!("{f}: argument '{what}' is NULL"));
            }
        }
        match instance::update_discrete_states(inst) {
            Ok(u) => {
                *discrete_states_need_update = u.discrete_states_need_update as fmi3Boolean;
                *terminate_simulation = u.terminate_simulation as fmi3Boolean;
                *nominals_changed = u.nominals_of_continuous_states_changed as fmi3Boolean;
                *values_changed = u.values_of_continuous_states_changed as fmi3Boolean;
                *next_event_time_defined = u.next_event_time.is_some() as fmi3Boolean;
                *next_event_time = u.next_event_time.unwrap_or(0.0);
                fmi3Status::OK
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn enter_continuous_time_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    with_me_instance::<M>(c, "fmi3EnterContinuousTimeMode", instance::enter_continuous_time_mode)
}

pub unsafe fn completed_integrator_step<M: Model>(
    c: fmi3Instance,
    _no_set_prior: fmi3Boolean,
    enter_event_mode: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
) -> fmi3Status {
    let f = "fmi3CompletedIntegratorStep";
    with_me_instance::<M>(c, f, |inst| {
        for (null, what) in
            [(enter_event_mode.is_null(), "enterEventMode"), (terminate_simulation.is_null(), "terminateSimulation")]
        {
            if null {
                return instance::fail(inst, fmi3Status::Error, &format!("{f}: argument '{what}' is NULL"));
            }
        }
        match instance::completed_integrator_step(inst) {
            Ok((event, terminate)) => {
                *enter_event_mode = event as fmi3Boolean;
                *terminate_simulation = terminate as fmi3Boolean;
                fmi3Status::OK
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn set_time<M: Model>(c: fmi3Instance, t: f64) -> fmi3Status {
    with_me_instance::<M>(c, "fmi3SetTime", |inst| {
        if inst.logger.traces_calls() {
            inst.logger.call(&format!("fmi3SetTime(time={})", Num(t)));
        }
        instance::set_time(inst, t)
    })
}

pub unsafe fn set_continuous_states<M: Model>(c: fmi3Instance, x: *const f64, nx: usize) -> fmi3Status {
    let f = "fmi3SetContinuousStates";
    with_me_instance::<M>(c, f, |inst| match slice(x, nx, "continuousStates", f, "nContinuousStates =") {
        Ok(x) => instance::set_continuous_states(inst, x),
        Err(e) => instance::fail(inst, fmi3Status::Error, &e),
    })
}

/// `fmi3GetContinuousStateDerivatives` (`derivatives`) or `fmi3GetContinuousStates`.
pub unsafe fn get_continuous<M: Model>(c: fmi3Instance, x: *mut f64, nx: usize, derivatives: bool) -> fmi3Status {
    let (f, what) = if derivatives {
        ("fmi3GetContinuousStateDerivatives", "derivatives")
    } else {
        ("fmi3GetContinuousStates", "continuousStates")
    };
    with_me_instance::<M>(c, f, |inst| match slice_mut(x, nx, what, f, "nContinuousStates =") {
        Ok(out) => instance::get_continuous(inst, out, derivatives),
        Err(e) => instance::fail(inst, fmi3Status::Error, &e),
    })
}

pub unsafe fn get_event_indicators<M: Model>(c: fmi3Instance, _z: *mut f64, ni: usize) -> fmi3Status {
    with_me_instance::<M>(c, "fmi3GetEventIndicators", |inst| instance::get_event_indicators(inst, ni))
}

pub unsafe fn get_nominals<M: Model>(c: fmi3Instance, x: *mut f64, nx: usize) -> fmi3Status {
    let f = "fmi3GetNominalsOfContinuousStates";
    with_me_instance::<M>(c, f, |inst| match slice_mut(x, nx, "nominals", f, "nContinuousStates =") {
        Ok(out) => instance::get_nominals(inst, out),
        Err(e) => instance::fail(inst, fmi3Status::Error, &e),
    })
}

/// `fmi3GetNumberOfContinuousStates` (`states`) or `fmi3GetNumberOfEventIndicators` (always 0):
/// in every state of a Model Exchange instance.
pub unsafe fn get_number_of<M: Model>(c: fmi3Instance, n: *mut usize, states: bool) -> fmi3Status {
    let f = if states { "fmi3GetNumberOfContinuousStates" } else { "fmi3GetNumberOfEventIndicators" };
    with_me_instance::<M>(c, f, |inst| {
        if n.is_null() {
            let what = if states { "nContinuousStates" } else { "nEventIndicators" };
            return instance::fail(inst, fmi3Status::Error, &format!("{f}: argument '{what}' is NULL"));
        }
        *n = if states { M::continuous_states().len() } else { 0 };
        fmi3Status::OK
    })
}

/// A function of an interface or capability this FMU declares it does not provide: logs why,
/// `fmi3Error`.
pub unsafe fn unsupported<M: Model>(c: fmi3Instance, function: &str, why: &str) -> fmi3Status {
    with_instance::<M>(c, function, |inst| {
        instance::fail(inst, fmi3Status::Error, &format!("{function} is not supported: {why}"))
    })
}

// -- FMU states -------------------------------------------------------------------------------

/// The tag of the FMI 3.0 FMU states of `M` (not those of its 2.0 instances).
fn state_tag<M: Model>() -> u64 {
    api_model_tag::<M>(Api::Fmi3)
}

/// The live snapshot behind an `fmi3FMUState`, if it is one of this library and model's 3.0 API.
unsafe fn boxed<'a, M: Model>(s: fmi3FMUState) -> Option<&'a mut Boxed<M>> {
    if s.is_null() {
        return None;
    }
    // SAFETY: the first three fields of a `Boxed` are plain C, checked before the rest is trusted.
    let head = &*(s as *const [u64; 3]);
    let ours = head[0] == STATE_MAGIC && head[1] as usize == identity::library() && head[2] == state_tag::<M>();
    ours.then(|| &mut *(s as *mut Boxed<M>))
}

fn new_boxed<M: Model>(guid: &str, snapshot: snapshot::Snapshot<M>) -> fmi3FMUState {
    let b = Boxed {
        tag: STATE_MAGIC,
        library: identity::library(),
        model: state_tag::<M>(),
        guid: guid.to_string(),
        snapshot,
    };
    Box::into_raw(Box::new(b)) as fmi3FMUState
}

unsafe fn store_state<M: Model>(inst: &Instance<M>, out: *mut fmi3FMUState, snapshot: snapshot::Snapshot<M>) {
    match boxed::<M>(*out) {
        Some(existing) if existing.guid == inst.guid => existing.snapshot = snapshot,
        _ => *out = new_boxed(&inst.guid, snapshot),
    }
}

unsafe fn our_state<'a, M: Model>(
    inst: &Instance<M>,
    s: fmi3FMUState,
    function: &str,
) -> Result<&'a snapshot::Snapshot<M>, fmi3Status> {
    match boxed::<M>(s) {
        None if s.is_null() => Err(instance::fail(inst, fmi3Status::Error, &format!("{function}: FMUState is NULL"))),
        None if *(s as *const u64) == STATE_MAGIC => Err(instance::fail(
            inst,
            fmi3Status::Error,
            &format!("{function}: FMUState is a state of another FMU library or of the FMI 2.0 interface, not an FMI 3.0 state of this FMU"),
        )),
        None => Err(instance::fail(
            inst,
            fmi3Status::Error,
            &format!("{function}: FMUState is not a live state of this FMU (freed, or from another FMU)"),
        )),
        Some(b) if b.guid != inst.guid => Err(instance::fail(
            inst,
            fmi3Status::Error,
            &format!("{function}: FMUState belongs to the FMU with instantiation token {}", b.guid),
        )),
        Some(b) => Ok(&b.snapshot),
    }
}

pub unsafe fn get_fmu_state<M: Model>(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
    with_instance::<M>(c, "fmi3GetFMUState", |inst| {
        inst.logger.call("fmi3GetFMUState");
        if s.is_null() {
            return instance::fail(inst, fmi3Status::Error, "fmi3GetFMUState: FMUState pointer is NULL");
        }
        store_state(inst, s, inst.snapshot());
        fmi3Status::OK
    })
}

pub unsafe fn set_fmu_state<M: Model>(c: fmi3Instance, s: fmi3FMUState) -> fmi3Status {
    with_instance::<M>(c, "fmi3SetFMUState", |inst| {
        inst.logger.call("fmi3SetFMUState");
        match our_state(inst, s, "fmi3SetFMUState") {
            Ok(snapshot) => match inst.validate(snapshot) {
                Ok(()) => {
                    inst.restore(snapshot);
                    fmi3Status::OK
                }
                Err(e) => instance::fail(inst, fmi3Status::Error, &format!("fmi3SetFMUState: FMU state refused: {e}")),
            },
            Err(status) => status,
        }
    })
}

pub unsafe fn free_fmu_state<M: Model>(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
    with_instance::<M>(c, "fmi3FreeFMUState", |inst| {
        inst.logger.call("fmi3FreeFMUState");
        if s.is_null() {
            return instance::fail(inst, fmi3Status::Error, "fmi3FreeFMUState: FMUState pointer is NULL");
        }
        if (*s).is_null() {
            return fmi3Status::OK;
        }
        match boxed::<M>(*s) {
            Some(b) => {
                b.tag = 0;
                drop(Box::from_raw(b as *mut Boxed<M>));
                *s = ptr::null_mut();
                fmi3Status::OK
            }
            None => {
                instance::fail(inst, fmi3Status::Error, "fmi3FreeFMUState: FMUState is not a live state of this FMU")
            }
        }
    })
}

pub unsafe fn serialized_fmu_state_size<M: Model>(c: fmi3Instance, s: fmi3FMUState, size: *mut usize) -> fmi3Status {
    with_instance::<M>(c, "fmi3SerializedFMUStateSize", |inst| {
        let f = "fmi3SerializedFMUStateSize";
        if size.is_null() {
            return instance::fail(inst, fmi3Status::Error, &format!("{f}: size pointer is NULL"));
        }
        match our_state(inst, s, f).map(|snapshot| inst.serialize(snapshot)) {
            Ok(Ok(bytes)) => {
                *size = bytes.len();
                fmi3Status::OK
            }
            Ok(Err(e)) => instance::fail(inst, fmi3Status::Error, &format!("{f}: {e}")),
            Err(status) => status,
        }
    })
}

pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi3Instance,
    s: fmi3FMUState,
    out: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    with_instance::<M>(c, "fmi3SerializeFMUState", |inst| {
        let f = "fmi3SerializeFMUState";
        if out.is_null() {
            return instance::fail(inst, fmi3Status::Error, &format!("{f}: serializedState is NULL"));
        }
        let bytes = match our_state(inst, s, f).map(|snapshot| inst.serialize(snapshot)) {
            Ok(Ok(bytes)) => bytes,
            Ok(Err(e)) => return instance::fail(inst, fmi3Status::Error, &format!("{f}: {e}")),
            Err(status) => return status,
        };
        if size < bytes.len() {
            return instance::fail(
                inst,
                fmi3Status::Error,
                &format!("{f}: buffer of {size} bytes is too small for {} bytes", bytes.len()),
            );
        }
        ptr::copy_nonoverlapping(bytes.as_ptr(), out, bytes.len());
        fmi3Status::OK
    })
}

pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi3Instance,
    bytes: *const fmi3Byte,
    size: usize,
    s: *mut fmi3FMUState,
) -> fmi3Status {
    with_instance::<M>(c, "fmi3DeserializeFMUState", |inst| {
        let f = "fmi3DeserializeFMUState";
        if s.is_null() {
            return instance::fail(inst, fmi3Status::Error, &format!("{f}: FMUState pointer is NULL"));
        }
        if bytes.is_null() {
            return instance::fail(inst, fmi3Status::Error, &format!("{f}: serializedState is NULL"));
        }
        let data = std::slice::from_raw_parts(bytes, size);
        match inst.deserialize(data) {
            Ok(snapshot) => {
                store_state(inst, s, snapshot);
                fmi3Status::OK
            }
            Err(e) => instance::fail(inst, fmi3Status::Error, &format!("{f}: {e}")),
        }
    })
}

/// Writes the generated FMI 3.0 `modelDescription.xml` into `buf`, snprintf-style.
pub unsafe fn model_description_xml<M: Model>(buf: *mut c_char, len: usize) -> usize {
    panics::install();
    let _in_call = panics::InCall::enter();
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
