//! One FMI 3.0 instance in safe Rust: the 3.0 call sequence and argument checks in front of the
//! layer's instance (`fmi2::instance::Instance`, made with `Api::Fmi3`), which holds the model,
//! its values and their checks, the run and the FMU states for both APIs.
//!
//! Every function checks what FMI 3.0 asks (the state machine of [`crate::state`], the 3.0 type
//! of each value reference, `time` as the independent variable, what may be set in the state)
//! with messages in 3.0 terms, before it hands over to the layer's instance, whose own checks
//! (ranges, finiteness, the model's refusals) then name the 3.0 function. A refused call changes
//! nothing and logs why.

use crate::ctypes::fmi3Status;
use crate::state::{Call, State};
use fmi2::ctypes::fmi2Status;
use fmi2::instance::{Instance, Value};
use fmi2::logging::Num;
use fmi2::model_description::Causality;
use fmi2::variables::{Access, Variable};
use fmi2::Model;
use std::ffi::CString;

/// The FMI 3.0 type a value reference is read and written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Float64,
    Int32,
    /// An `Enumeration`, read and written with `fmi3GetInt64`/`fmi3SetInt64` (FMI 3.0, 2.4.7.5).
    Int64,
    Boolean,
    String,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Float64 => "Float64",
            Kind::Int32 => "Int32",
            Kind::Int64 => "Int64 (an Enumeration)",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
        }
    }

    /// The 3.0 type of variable `v`.
    pub fn of<M>(v: &Variable<M>) -> Kind {
        match &v.access {
            Access::Real { .. } => Kind::Float64,
            Access::Integer { enumeration: None, .. } => Kind::Int32,
            Access::Integer { enumeration: Some(_), .. } => Kind::Int64,
            Access::Boolean { .. } => Kind::Boolean,
            Access::String { .. } => Kind::String,
        }
    }
}

/// The 3.0 state of `inst`.
pub fn state<M: Model>(inst: &Instance<M>) -> State {
    State::of(inst.state)
}

/// `Err(fmi3Error)`, logged, unless `call` is allowed in the state of `inst`.
pub fn check_sequence<M: Model>(inst: &Instance<M>, call: Call, function: &str) -> Result<(), fmi3Status> {
    let s = state(inst);
    if call.allowed_in(s) {
        Ok(())
    } else {
        Err(fail(inst, fmi3Status::Error, &format!("{function}: not allowed in state {s:?}: {}", call.hint(s))))
    }
}

/// Logs `message` for a call that returns `status`, and returns it.
pub fn fail<M: Model>(inst: &Instance<M>, status: fmi3Status, message: &str) -> fmi3Status {
    let two = match status {
        fmi3Status::OK => fmi2Status::OK,
        fmi3Status::Warning => fmi2Status::Warning,
        fmi3Status::Discard => fmi2Status::Discard,
        fmi3Status::Error => fmi2Status::Error,
        fmi3Status::Fatal => fmi2Status::Fatal,
    };
    inst.fail(two, message);
    status
}

/// `fmi3EnterInitializationMode`: the experiment (FMI 2.0's `fmi2SetupExperiment`), then
/// initialization mode.
pub fn enter_initialization_mode<M: Model>(
    inst: &mut Instance<M>,
    tolerance: Option<f64>,
    start: f64,
    stop: Option<f64>,
) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::EnterInitializationMode, "fmi3EnterInitializationMode") {
        return s;
    }
    match inst.setup_experiment(tolerance, start, stop) {
        fmi2Status::OK => inst.enter_initialization_mode().into(),
        refused => refused.into(),
    }
}

pub fn exit_initialization_mode<M: Model>(inst: &mut Instance<M>) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::ExitInitializationMode, "fmi3ExitInitializationMode") {
        return s;
    }
    inst.exit_initialization_mode().into()
}

pub fn terminate<M: Model>(inst: &mut Instance<M>) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::Terminate, "fmi3Terminate") {
        return s;
    }
    inst.terminate().into()
}

/// `Err`, logged, unless every one of `vrs` is a variable of type `kind` (or `time`, when
/// `time_vr` is `Some`: reads only).
fn check_kinds<M: Model>(
    inst: &Instance<M>,
    kind: Kind,
    vrs: &[u32],
    time_vr: Option<u32>,
    function: &str,
) -> Result<(), fmi3Status> {
    let variables = inst.variables();
    for &vr in vrs {
        if time_vr == Some(vr) {
            continue;
        }
        let why = match variables.get(vr as usize) {
            Some(v) if Kind::of(v) == kind => continue,
            Some(v) => {
                format!("value reference {vr} is '{}', a {}, not a {}", v.name, Kind::of(v).name(), kind.name())
            }
            None if vr == variables.len() as u32 => {
                format!("value reference {vr} is 'time', the independent variable: it is read with fmi3GetFloat64 and cannot be set")
            }
            None => format!("unknown value reference {vr} (this FMU has {} variables and time)", variables.len()),
        };
        return Err(fail(inst, fmi3Status::Error, &format!("{function}: {why}")));
    }
    Ok(())
}

/// `fmi3GetFloat64` and friends: `read` stores the value of the variable with the value
/// reference at position `i` of `vrs` (`None`: `time`) at position `i` of the caller's array.
pub fn get_values<M: Model>(
    inst: &mut Instance<M>,
    kind: Kind,
    function: &str,
    vrs: &[u32],
    time_vr: u32,
    mut read: impl FnMut(usize, Option<(&Access<M>, &M)>, f64, &mut Vec<CString>),
) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::GetValues, function) {
        return s;
    }
    let time = (kind == Kind::Float64).then_some(time_vr);
    if let Err(s) = check_kinds(inst, kind, vrs, time, function) {
        return s;
    }
    let now = inst.time;
    // The variables' values through the layer (which refreshes the outputs and refuses
    // non-finite ones), then `time` where it was asked for.
    let positions: Vec<usize> = (0..vrs.len()).filter(|&i| Some(vrs[i]) != time).collect();
    let model_vrs: Vec<u32> = positions.iter().map(|&i| vrs[i]).collect();
    let base = inst.variables().get(model_vrs.first().copied().unwrap_or(u32::MAX) as usize).map(|v| v.base_type());
    if let Some(base) = base {
        let status = inst.get_values(base, function, &model_vrs, |j, access, model, strings| {
            read(positions[j], Some((access, model)), now, strings)
        });
        if status != fmi2Status::OK {
            return status.into();
        }
    }
    let mut strings = Vec::new();
    for (i, &vr) in vrs.iter().enumerate() {
        if Some(vr) == time {
            read(i, None, now, &mut strings);
        }
    }
    fmi3Status::OK
}

/// `Err`, logged, unless every variable of `vrs` may be set in the state of `inst` (FMI 3.0,
/// section 2.4.7: inputs, and parameters before the end of initialization or tunable ones after).
fn check_settable<M: Model>(inst: &Instance<M>, vrs: &[u32], function: &str) -> Result<(), fmi3Status> {
    let s = state(inst);
    for &vr in vrs {
        let v = &inst.variables()[vr as usize];
        let allowed = match s {
            State::Instantiated | State::InitializationMode => v.settable_before_init(),
            // Model Exchange, Continuous-Time Mode: the inputs only (tunable parameters in Event
            // Mode, FMI 3.0 section 3.2.1).
            State::ContinuousTimeMode => v.causality == Causality::Input,
            _ => v.settable_after_init(),
        };
        if !allowed {
            let why = match v.causality {
                Causality::Output => "it is an output".to_string(),
                Causality::Parameter if s == State::ContinuousTimeMode && v.settable_after_init() => {
                    "it is a tunable parameter, set in Event Mode only (fmi3EnterEventMode)".to_string()
                }
                Causality::Parameter => {
                    format!("it is a {} parameter, set only before fmi3ExitInitializationMode", v.variability.name())
                }
                other => format!("its causality is {}", other.name()),
            };
            return Err(fail(
                inst,
                fmi3Status::Error,
                &format!("{function}: cannot set '{}' in state {s:?}: {why}", v.name),
            ));
        }
    }
    Ok(())
}

/// `fmi3SetFloat64` and friends. All values are checked before any is applied (by the layer:
/// ranges, finiteness, enumeration items, the model's refusals).
pub fn set_values<M: Model>(
    inst: &mut Instance<M>,
    kind: Kind,
    function: &str,
    vrs: &[u32],
    values: &[Value],
) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::SetValues, function) {
        return s;
    }
    if let Err(s) = check_kinds(inst, kind, vrs, None, function) {
        return s;
    }
    if let Err(s) = check_settable(inst, vrs, function) {
        return s;
    }
    inst.set_values(function, vrs, values).into()
}

/// What `fmi3DoStep` reports besides its status.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    pub status: fmi3Status,
    /// The model ends the simulation (`terminateSimulation`).
    pub terminate: bool,
    /// The time the FMU reached: the end of the step, or its start if the step was discarded or
    /// refused (`lastSuccessfulTime`).
    pub last_successful_time: f64,
}

/// `fmi3DoStep`: the step of the layer; no Event Mode and no early return, so
/// `eventHandlingNeeded` and `earlyReturn` are always false.
pub fn do_step<M: Model>(inst: &mut Instance<M>, t: f64, h: f64) -> StepOutcome {
    if let Err(status) = check_sequence(inst, Call::DoStep, "fmi3DoStep") {
        return StepOutcome { status, terminate: false, last_successful_time: inst.time };
    }
    let status: fmi3Status = inst.do_step(t, h).into();
    // The step leaves the instance in Step Mode or StepDiscarded, where these are readable.
    let terminate = inst.terminated().unwrap_or(false);
    let last_successful_time = inst.last_successful_time().unwrap_or(inst.time);
    if inst.logger.traces_calls() {
        inst.logger.call(&format!(
            "fmi3DoStep(t={}, h={}) -> {status:?}, terminateSimulation={terminate}, lastSuccessfulTime={}",
            Num(t),
            Num(h),
            Num(last_successful_time)
        ));
    }
    StepOutcome { status, terminate, last_successful_time }
}

// --- Model Exchange ------------------------------------------------------------------------------

/// `fmi3EnterEventMode` (from Continuous-Time Mode).
pub fn enter_event_mode<M: Model>(inst: &mut Instance<M>) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::EnterEventMode, "fmi3EnterEventMode") {
        return s;
    }
    inst.enter_event_mode().into()
}

/// What `fmi3UpdateDiscreteStates` reports besides its status: the model has no discrete states,
/// event indicators or time events, so the event iteration ends at once and asks for nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscreteStatesUpdate {
    pub discrete_states_need_update: bool,
    pub terminate_simulation: bool,
    pub nominals_of_continuous_states_changed: bool,
    pub values_of_continuous_states_changed: bool,
    /// `Some(t)`: `nextEventTimeDefined` with `nextEventTime = t`.
    pub next_event_time: Option<f64>,
}

/// `fmi3UpdateDiscreteStates` (in Event Mode), through the layer's `fmi2NewDiscreteStates`.
pub fn update_discrete_states<M: Model>(inst: &mut Instance<M>) -> Result<DiscreteStatesUpdate, fmi3Status> {
    check_sequence(inst, Call::UpdateDiscreteStates, "fmi3UpdateDiscreteStates")?;
    let info = inst.new_discrete_states().map_err(fmi3Status::from)?;
    Ok(DiscreteStatesUpdate {
        discrete_states_need_update: info.new_discrete_states_needed != 0,
        terminate_simulation: info.terminate_simulation != 0,
        nominals_of_continuous_states_changed: info.nominals_of_continuous_states_changed != 0,
        values_of_continuous_states_changed: info.values_of_continuous_states_changed != 0,
        next_event_time: (info.next_event_time_defined != 0).then_some(info.next_event_time),
    })
}

/// `fmi3EnterContinuousTimeMode` (from Event Mode).
pub fn enter_continuous_time_mode<M: Model>(inst: &mut Instance<M>) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::EnterContinuousTimeMode, "fmi3EnterContinuousTimeMode") {
        return s;
    }
    inst.enter_continuous_time_mode().into()
}

/// `fmi3CompletedIntegratorStep`: `(enterEventMode, terminateSimulation)`, both false (no step
/// events).
pub fn completed_integrator_step<M: Model>(inst: &mut Instance<M>) -> Result<(bool, bool), fmi3Status> {
    check_sequence(inst, Call::CompletedIntegratorStep, "fmi3CompletedIntegratorStep")?;
    inst.completed_integrator_step().map_err(fmi3Status::from)
}

/// `fmi3SetTime`: any finite time.
pub fn set_time<M: Model>(inst: &mut Instance<M>, t: f64) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::SetTime, "fmi3SetTime") {
        return s;
    }
    inst.set_time(t).into()
}

/// `fmi3SetContinuousStates`: `x.len()` must be the number of states, every value finite.
pub fn set_continuous_states<M: Model>(inst: &mut Instance<M>, x: &[f64]) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::SetContinuousStates, "fmi3SetContinuousStates") {
        return s;
    }
    inst.set_continuous_states(x).into()
}

/// `fmi3GetContinuousStateDerivatives` (`derivatives`) or `fmi3GetContinuousStates` into `out`.
pub fn get_continuous<M: Model>(inst: &mut Instance<M>, out: &mut [f64], derivatives: bool) -> fmi3Status {
    let f = if derivatives { "fmi3GetContinuousStateDerivatives" } else { "fmi3GetContinuousStates" };
    if let Err(s) = check_sequence(inst, Call::GetContinuous, f) {
        return s;
    }
    inst.get_continuous(out, derivatives).into()
}

/// `fmi3GetEventIndicators`: the model has none, `n` must be 0.
pub fn get_event_indicators<M: Model>(inst: &mut Instance<M>, n: usize) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::GetContinuous, "fmi3GetEventIndicators") {
        return s;
    }
    inst.get_event_indicators(n).into()
}

/// `fmi3GetNominalsOfContinuousStates` into `out`.
pub fn get_nominals<M: Model>(inst: &mut Instance<M>, out: &mut [f64]) -> fmi3Status {
    if let Err(s) = check_sequence(inst, Call::GetNominals, "fmi3GetNominalsOfContinuousStates") {
        return s;
    }
    inst.get_nominals(out).into()
}
