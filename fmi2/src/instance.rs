//! One FMU instance: the state machine, argument checks, value-reference
//! dispatch and FMU states, in safe Rust. The `ffi` module above turns C pointers
//! into the slices these methods take.
//!
//! Every method returns the FMI status and logs the reason for anything but
//! `fmi2OK`. A rejected call changes nothing: arguments are checked in full
//! before the first value is written.

use crate::ctypes::fmi2Status;
use crate::identity::Header;
use crate::logging::{to_c_string, Logger, Num};
use crate::model::{Context, Model, ModelError};
use crate::snapshot::{self, Snapshot};
use crate::state::{Api, Call, State};
use crate::variables::{Access, BaseType, Variable};
use std::ffi::CString;

/// Relative tolerance on `currentCommunicationPoint` against the instance time.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// A value on its way into the model, by base type.
pub enum Value<'a> {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(&'a str),
}

impl Value<'_> {
    fn base_type(&self) -> BaseType {
        match self {
            Value::Real(_) => BaseType::Real,
            Value::Integer(_) => BaseType::Integer,
            Value::Boolean(_) => BaseType::Boolean,
            Value::String(_) => BaseType::String,
        }
    }
}

#[repr(C)]
pub struct Instance<M: Model> {
    /// First field, plain C, so that the `ffi` module above can check it before
    /// trusting the rest (see [`crate::identity`]).
    pub header: Header,
    /// The C API this instance serves (its functions' names in messages, its identity tag).
    pub api: Api,
    /// FMI 2.0 Model Exchange (`fmi2Instantiate` with `fmi2ModelExchange`): the importer's solver
    /// integrates the continuous states; `false`: Co-Simulation.
    pub model_exchange: bool,
    pub guid: String,
    pub logger: Logger,
    logging_on: bool,
    variables: Vec<Variable<M>>,
    pub state: State,
    pub time: f64,
    /// `startTime` of `fmi2SetupExperiment` (0 until it is called).
    start_time: f64,
    last_successful_time: f64,
    /// `stopTime` of `fmi2SetupExperiment`, if defined: no step may pass it.
    stop_time: Option<f64>,
    /// Whether the model asked to end the simulation ([`ModelError::Terminate`]).
    terminated: bool,
    outputs_stale: bool,
    pub model: M,
    /// The engine of the run: `Some` from `fmi2ExitInitializationMode` on.
    pub running: Option<M::Running>,
    /// Before that, the engine the outputs of initialization mode are computed from
    /// ([`Model::preview`]), built on the first read and kept until a parameter or the time
    /// changes (`None`: not built yet). A cache of `model` and the time, not part of FMU states.
    preview: Option<Option<M::Running>>,
    /// Keeps the strings returned by `fmi2GetString` alive until the next call.
    strings: Vec<CString>,
    /// The Real outputs, each checked finite after every step: their positions in `variables`
    /// and their getters (at hand in a short list: the variables themselves are large and
    /// scattered, and the check runs at every step).
    real_outputs: Vec<RealOutput<M>>,
}

/// A Real output: its position in the variables and its getter.
type RealOutput<M> = (usize, fn(&M) -> f64);

impl<M: Model> Instance<M> {
    pub fn new(guid: String, logger: Logger, logging_on: bool) -> Self {
        Self::new_for(Api::Fmi2, guid, logger, logging_on)
    }

    /// A new instance serving `api` (FMI 3.0: the `fmi3` crate, which checks its own call
    /// sequence before it calls the methods below).
    pub fn new_for(api: Api, guid: String, logger: Logger, logging_on: bool) -> Self {
        let logger = logger.with_model_categories(M::log_categories(), logging_on);
        let variables = M::variables();
        let real_outputs = (0..variables.len())
            .filter_map(|i| match variables[i].access {
                Access::Real { get, .. } if variables[i].causality == model_description::Causality::Output => {
                    Some((i, get))
                }
                _ => None,
            })
            .collect();
        Instance {
            header: Header::new_for::<M>(api, M::info().model_identifier, &logger),
            api,
            model_exchange: false,
            guid,
            logger,
            logging_on,
            variables,
            state: State::Instantiated,
            time: 0.0,
            start_time: 0.0,
            last_successful_time: 0.0,
            stop_time: None,
            terminated: false,
            outputs_stale: true,
            model: M::new(),
            running: None,
            preview: None,
            strings: Vec::new(),
            real_outputs,
        }
    }

    /// The variables, in the order of their value references.
    pub fn variables(&self) -> &[Variable<M>] {
        &self.variables
    }

    /// Logs `message` for a call that returns `status`, and returns it.
    pub fn fail(&self, status: fmi2Status, message: &str) -> fmi2Status {
        self.logger.status(status, message);
        status
    }

    fn check_sequence(&self, call: Call, function: &str) -> Result<(), fmi2Status> {
        if call.allowed_in(self.state) {
            Ok(())
        } else {
            Err(self.fail(
                fmi2Status::Error,
                &format!("{function}: illegal call sequence: not allowed in state {:?}", self.state),
            ))
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> fmi2Status {
        match self.logger.set_categories(on, categories) {
            Ok(()) => fmi2Status::OK,
            Err(e) => self.fail(fmi2Status::Error, &format!("{}: {e}", self.api.name(Call::SetDebugLogging))),
        }
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        let f = self.api.name(Call::SetupExperiment);
        if let Err(s) = self.check_sequence(Call::SetupExperiment, f) {
            return s;
        }
        if !start.is_finite() {
            return self.fail(fmi2Status::Error, &format!("{f}: startTime {} is not finite", Num(start)));
        }
        if let Some(stop) = stop {
            if !(stop >= start) {
                return self.fail(
                    fmi2Status::Error,
                    &format!("{f}: stopTime {} is before startTime {}", Num(stop), Num(start)),
                );
            }
        }
        if let Some(tol) = tolerance {
            self.logger.call(&format!(
                "{f}: tolerance {} noted; the integrator's tolerances are the parameters of this FMU",
                Num(tol)
            ));
        }
        self.time = start;
        self.start_time = start;
        self.last_successful_time = start;
        self.stop_time = stop;
        self.preview = None;
        self.outputs_stale = true;
        fmi2Status::OK
    }

    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.check_sequence(Call::EnterInitializationMode, self.api.name(Call::EnterInitializationMode))
        {
            return s;
        }
        self.state = State::InitializationMode;
        self.outputs_stale = true;
        fmi2Status::OK
    }

    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        let f = self.api.name(Call::ExitInitializationMode);
        if let Err(s) = self.check_sequence(Call::ExitInitializationMode, f) {
            return s;
        }
        let before = self.model.clone();
        let ctx = Context::new(self.time, self.start_time, &self.logger);
        let started = self.model.start(&ctx);
        let success = ctx.success_status();
        match started {
            Ok(running) => self.running = Some(running),
            Err(e) => {
                self.model = before;
                return self.fail(fmi2Status::Error, &format!("{f}: {}", e.message()));
            }
        }
        self.preview = None;
        self.state = if self.model_exchange { State::EventMode } else { State::StepComplete };
        self.last_successful_time = self.time;
        self.outputs_stale = true;
        success
    }

    pub fn terminate(&mut self) -> fmi2Status {
        if let Err(s) = self.check_sequence(Call::Terminate, self.api.name(Call::Terminate)) {
            return s;
        }
        self.state = State::Terminated;
        fmi2Status::OK
    }

    /// Back to the freshly instantiated state, start values included.
    pub fn reset(&mut self) -> fmi2Status {
        let mut logger = self.logger.clone();
        logger.restore_defaults(self.logging_on);
        let model_exchange = self.model_exchange;
        *self = Instance::new_for(self.api, std::mem::take(&mut self.guid), logger, self.logging_on);
        self.model_exchange = model_exchange;
        fmi2Status::OK
    }

    fn variable(&self, vr: u32, base: BaseType, function: &str) -> Result<&Variable<M>, fmi2Status> {
        match self.variables.get(vr as usize) {
            Some(v) if v.base_type() == base => Ok(v),
            Some(v) => Err(self.fail(
                fmi2Status::Error,
                &format!(
                    "{function}: value reference {vr} is '{}', a {}, not a {}",
                    v.name,
                    v.base_type().name(),
                    base.name()
                ),
            )),
            None => Err(self.fail(
                fmi2Status::Error,
                &format!("{function}: unknown value reference {vr} (this FMU has {} variables)", self.variables.len()),
            )),
        }
    }

    fn refresh_outputs(&mut self) {
        if !self.outputs_stale {
            return;
        }
        let ctx = Context::new(self.time, self.start_time, &self.logger);
        match &self.running {
            Some(running) if self.model_exchange => self.model.update_exchange_outputs(running, &ctx),
            Some(running) => self.model.update_outputs(running, &ctx),
            None => {
                let preview = self.preview.get_or_insert_with(|| self.model.preview(&ctx));
                match preview.as_ref() {
                    // Model Exchange: the outputs of its own kind from the start values on.
                    Some(engine) if self.model_exchange => self.model.update_exchange_outputs(engine, &ctx),
                    engine => self.model.initial_outputs(engine, &ctx),
                }
            }
        }
        self.outputs_stale = false;
    }

    /// `fmi2GetReal` and friends: `read` stores the value of variable `v` at
    /// position `i` of the caller's array.
    pub fn get_values(
        &mut self,
        base: BaseType,
        function: &str,
        vrs: &[u32],
        mut read: impl FnMut(usize, &Access<M>, &M, &mut Vec<CString>),
    ) -> fmi2Status {
        if let Err(s) = self.check_sequence(Call::GetValues, function) {
            return s;
        }
        for &vr in vrs {
            if let Err(s) = self.variable(vr, base, function) {
                return s;
            }
        }
        self.refresh_outputs();
        if base == BaseType::Real {
            if let Err(e) = self.finite_values(vrs) {
                return self.fail(fmi2Status::Error, &format!("{function}: {e}"));
            }
        }
        if base == BaseType::String {
            self.strings.clear();
        }
        for (i, &vr) in vrs.iter().enumerate() {
            read(i, &self.variables[vr as usize].access, &self.model, &mut self.strings);
        }
        fmi2Status::OK
    }

    /// `Err` naming the first of the Real variables `vrs` whose value is not finite: a value the
    /// model could not compute from what was set (in initialization mode, parameters that
    /// `fmi2ExitInitializationMode` would refuse as a whole) is refused, never passed on.
    fn finite_values(&self, vrs: &[u32]) -> Result<(), String> {
        for &vr in vrs {
            let v = &self.variables[vr as usize];
            if let Access::Real { get, .. } = &v.access {
                let x = get(&self.model);
                if !x.is_finite() {
                    return Err(format!(
                        "'{}' = {} is not finite in state {:?}: the values set do not define it{}",
                        v.name,
                        Num(x),
                        self.state,
                        if self.running.is_none() {
                            match self.api {
                                Api::Fmi2 => " (fmi2ExitInitializationMode checks the values set as a whole)",
                                Api::Fmi3 => " (fmi3ExitInitializationMode checks the values set as a whole)",
                            }
                        } else {
                            ""
                        }
                    ));
                }
            }
        }
        Ok(())
    }

    /// Keeps `s` alive until the next `fmi2GetString` and returns its pointer.
    pub fn keep_string(strings: &mut Vec<CString>, s: &str) -> *const std::os::raw::c_char {
        strings.push(to_c_string(s));
        strings.last().expect("just pushed").as_ptr()
    }

    fn check_value(&self, v: &Variable<M>, value: &Value, function: &str) -> Result<(), String> {
        let allowed = match self.state {
            State::Instantiated | State::InitializationMode => v.settable_before_init(),
            // Model Exchange, Continuous-Time Mode: inputs only (tunable parameters in Event Mode).
            State::ContinuousTimeMode => v.causality == model_description::Causality::Input,
            _ => v.settable_after_init(),
        };
        if !allowed {
            let why = match v.causality {
                _ if self.state == State::ContinuousTimeMode && v.settable_after_init() => {
                    "in Continuous-Time Mode only inputs can be set (tunable parameters in Event Mode)".to_string()
                }
                model_description::Causality::Output => "it is an output".to_string(),
                model_description::Causality::Parameter => format!(
                    "it is a {} parameter and can be set only before fmi2ExitInitializationMode",
                    format!("{:?}", v.variability).to_lowercase()
                ),
                other => format!("its causality is {other:?}"),
            };
            return Err(format!("{function}: cannot set '{}' in state {:?}: {why}", v.name, self.state));
        }
        match (&v.access, value) {
            (Access::Real { min, max, .. }, Value::Real(x)) => {
                if !x.is_finite() {
                    return Err(format!("{function}: '{}' = {} rejected: values must be finite", v.name, Num(*x)));
                }
                check_range(v.name, *x, *min, *max, function)?;
                check_accepted(v, *x, function)
            }
            (Access::Integer { enumeration: Some(t), .. }, Value::Integer(x)) => match t.item(*x) {
                Some(_) => Ok(()),
                None => Err(format!(
                    "{function}: '{}' = {x} is not an item of its enumeration {}: {}",
                    v.name,
                    t.name,
                    t.listing()
                )),
            },
            (Access::Integer { min, max, .. }, Value::Integer(x)) => {
                check_range(v.name, f64::from(*x), min.map(f64::from), max.map(f64::from), function)
            }
            _ => Ok(()),
        }
    }

    /// `fmi2SetReal` and friends. All values are checked before any is applied. Once the run has
    /// started, tunable parameters set by the call are handed to the engine ([`Model::retune`],
    /// once per call, after every value is written); if the model refuses them, the model is
    /// restored as it was and the call fails with `fmi2Error`.
    pub fn set_values(&mut self, function: &str, vrs: &[u32], values: &[Value]) -> fmi2Status {
        if let Err(s) = self.check_sequence(Call::SetValues, function) {
            return s;
        }
        for (&vr, value) in vrs.iter().zip(values) {
            let v = match self.variable(vr, value.base_type(), function) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(e) = self.check_value(v, value, function) {
                return self.fail(fmi2Status::Error, &e);
            }
        }
        // A parameter (anything but an input) changes what the preview engine is built from.
        if vrs.iter().any(|&vr| self.variables[vr as usize].causality != model_description::Causality::Input) {
            self.preview = None;
        }
        // A tunable parameter set while running goes on to the engine, which may refuse it.
        let retune = self.running.is_some()
            && vrs.iter().any(|&vr| {
                let v = &self.variables[vr as usize];
                v.causality == model_description::Causality::Parameter
                    && v.variability == model_description::Variability::Tunable
            });
        // Only a String setter or the engine can refuse a value after the checks above.
        let before = (retune || values.iter().any(|v| matches!(v, Value::String(_)))).then(|| self.model.clone());
        for (&vr, value) in vrs.iter().zip(values) {
            let v = &self.variables[vr as usize];
            let applied = match (&v.access, value) {
                (Access::Real { set: Some(set), .. }, Value::Real(x)) => {
                    set(&mut self.model, *x);
                    Ok(())
                }
                (Access::Integer { set: Some(set), .. }, Value::Integer(x)) => {
                    set(&mut self.model, *x);
                    Ok(())
                }
                (Access::Boolean { set: Some(set), .. }, Value::Boolean(x)) => {
                    set(&mut self.model, *x);
                    Ok(())
                }
                (Access::String { set: Some(set), .. }, Value::String(s)) => {
                    set(&mut self.model, s).map_err(|e| format!("{function}: '{}' rejected: {e}", v.name))
                }
                _ => Err(format!("{function}: '{}' has no setter", v.name)),
            };
            if let Err(e) = applied {
                if let Some(before) = before {
                    self.model = before;
                }
                return self.fail(fmi2Status::Error, &e);
            }
        }
        let mut status = fmi2Status::OK;
        if let (true, Some(running)) = (retune, self.running.as_mut()) {
            let ctx = Context::new(self.time, self.start_time, &self.logger);
            let retuned = self.model.retune(running, &ctx);
            status = ctx.success_status();
            if let Err(e) = retuned {
                if let Some(before) = before {
                    self.model = before;
                }
                return self
                    .fail(fmi2Status::Error, &format!("{function}: refused by the running model: {}", e.message()));
            }
        }
        self.outputs_stale = true;
        status
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> fmi2Status {
        let f = self.api.name(Call::DoStep);
        if let Err(s) = self.check_sequence(Call::DoStep, f) {
            return s;
        }
        if !(h > 0.0 && h.is_finite()) {
            return self.fail(
                fmi2Status::Error,
                &format!("{f}: communicationStepSize {} must be positive and finite", Num(h)),
            );
        }
        let tolerance = TIME_TOLERANCE * self.time.abs().max(h).max(1.0);
        if !t.is_finite() || (t - self.time).abs() > tolerance {
            return self.fail(
                fmi2Status::Error,
                &format!("{f}: currentCommunicationPoint {} does not match the FMU's time {}", Num(t), Num(self.time)),
            );
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + tolerance {
                return self.fail(
                    fmi2Status::Error,
                    &format!(
                        "{f}: the step from {} by {} s ends after stopTime {} set by {}",
                        Num(t),
                        Num(h),
                        Num(stop),
                        self.api.name(Call::SetupExperiment)
                    ),
                );
            }
        }
        let Some(running) = self.running.as_mut() else {
            // Unreachable: the engine exists in every state that allows a step (see `validate`).
            return self.fail(fmi2Status::Error, "{f}: internal error: the run has no engine");
        };
        // A model's own failures leave it as it was (see `Model::do_step`); a step whose outputs
        // come out non-finite is discarded as it stands (no copy of the model is made at every
        // step to put back): the instance is then in StepFailed, and `fmi2GetReal` refuses the
        // non-finite values.
        let ctx = Context::new(t, self.start_time, &self.logger);
        let stepped = self.model.do_step(running, &ctx, h).and_then(|()| {
            // Every Real output finite at the end of the step, or the step is discarded.
            self.model.update_outputs(running, &ctx);
            finite_outputs(&self.variables, &self.real_outputs, &self.model).map_err(ModelError::Discard)
        });
        let success = ctx.success_status();
        match stepped {
            Ok(()) => {
                self.time = t + h;
                self.last_successful_time = self.time;
                self.outputs_stale = false;
                success
            }
            Err(ModelError::Discard(e)) => {
                self.state = State::StepFailed;
                self.fail(fmi2Status::Discard, &format!("{f}: step from t = {} by {} s discarded: {e}", Num(t), Num(h)))
            }
            Err(ModelError::Terminate(e)) => {
                self.state = State::StepFailed;
                self.terminated = true;
                self.fail(fmi2Status::Discard, &format!("{f}: the model ends the simulation at t = {}: {e}", Num(t)))
            }
            Err(ModelError::Error(e)) => {
                self.fail(fmi2Status::Error, &format!("{f}: step from t = {} by {} s refused: {e}", Num(t), Num(h)))
            }
        }
    }

    // --- Model Exchange ----------------------------------------------------------------------

    /// `fmi2EnterEventMode` (from Continuous-Time Mode).
    pub fn enter_event_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.check_sequence(Call::EnterEventMode, self.api.name(Call::EnterEventMode)) {
            return s;
        }
        self.state = State::EventMode;
        fmi2Status::OK
    }

    /// `fmi2NewDiscreteStates`: the model has no discrete states, event indicators or time events,
    /// so the event iteration ends at once and asks for nothing.
    pub fn new_discrete_states(&mut self) -> Result<crate::ctypes::fmi2EventInfo, fmi2Status> {
        self.check_sequence(Call::NewDiscreteStates, self.api.name(Call::NewDiscreteStates))?;
        Ok(crate::ctypes::fmi2EventInfo::default())
    }

    /// `fmi2EnterContinuousTimeMode` (from Event Mode).
    pub fn enter_continuous_time_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.check_sequence(Call::EnterContinuousTimeMode, self.api.name(Call::EnterContinuousTimeMode))
        {
            return s;
        }
        self.state = State::ContinuousTimeMode;
        fmi2Status::OK
    }

    /// `fmi2CompletedIntegratorStep`: `(enterEventMode, terminateSimulation)`, both false (no step
    /// events; the description says `completedIntegratorStepNotNeeded`).
    pub fn completed_integrator_step(&mut self) -> Result<(bool, bool), fmi2Status> {
        self.check_sequence(Call::CompletedIntegratorStep, self.api.name(Call::CompletedIntegratorStep))?;
        self.last_successful_time = self.time;
        Ok((false, false))
    }

    /// `fmi2SetTime`: any finite time (a solver may evaluate the derivatives a little past
    /// `stopTime` or behind its last step; the model has no time events).
    pub fn set_time(&mut self, t: f64) -> fmi2Status {
        let f = self.api.name(Call::SetTime);
        if let Err(s) = self.check_sequence(Call::SetTime, f) {
            return s;
        }
        if !t.is_finite() {
            return self.fail(fmi2Status::Error, &format!("{f}: time {} is not finite", Num(t)));
        }
        let Some(running) = self.running.as_mut() else {
            return self.fail(fmi2Status::Error, &format!("{f}: internal error: the run has no engine"));
        };
        self.model.set_time(running, t);
        self.time = t;
        self.outputs_stale = true;
        fmi2Status::OK
    }

    /// The number of continuous states, or `fmi2Error` (logged) if `n` given by the importer for
    /// `function` is another.
    fn check_nx(&self, n: usize, function: &str) -> Result<(), fmi2Status> {
        // The argument's name in the API's header.
        let what = if self.api == Api::Fmi2 { "nx" } else { "nContinuousStates" };
        let nx = M::continuous_states().len();
        if n == nx {
            Ok(())
        } else {
            Err(self.fail(
                fmi2Status::Error,
                &format!("{function}: {what} = {n}, but this model has {nx} continuous states"),
            ))
        }
    }

    /// `fmi2SetContinuousStates`: `x.len()` must be the number of states, every value finite.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> fmi2Status {
        let f = self.api.name(Call::SetContinuousStates);
        if let Err(s) = self.check_sequence(Call::SetContinuousStates, f) {
            return s;
        }
        if let Err(s) = self.check_nx(x.len(), f) {
            return s;
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return self.fail(
                fmi2Status::Error,
                &format!(
                    "{f}: state {i} ('{}') = {} rejected: values must be finite",
                    M::continuous_states()[i].state,
                    Num(x[i])
                ),
            );
        }
        let Some(running) = self.running.as_mut() else {
            return self.fail(fmi2Status::Error, &format!("{f}: internal error: the run has no engine"));
        };
        if let Err(e) = self.model.set_continuous_states(running, x) {
            return self.fail(fmi2Status::Error, &format!("{f}: {e}"));
        }
        self.outputs_stale = true;
        fmi2Status::OK
    }

    /// `fmi2GetContinuousStates` (`derivatives = false`) or `fmi2GetDerivatives` (`true`) into `out`.
    pub fn get_continuous(&mut self, out: &mut [f64], derivatives: bool) -> fmi2Status {
        let f = match (self.api, derivatives) {
            (Api::Fmi2, true) => "fmi2GetDerivatives",
            (Api::Fmi2, false) => "fmi2GetContinuousStates",
            (Api::Fmi3, true) => "fmi3GetContinuousStateDerivatives",
            (Api::Fmi3, false) => "fmi3GetContinuousStates",
        };
        if let Err(s) = self.check_sequence(Call::GetContinuous, f) {
            return s;
        }
        if let Err(s) = self.check_nx(out.len(), f) {
            return s;
        }
        // The outputs first: a model's derivatives may read them ([`Model::derivatives`]).
        self.refresh_outputs();
        let Some(engine) = self.running.as_ref().or_else(|| self.preview.as_ref().and_then(|p| p.as_ref())) else {
            return self.fail(
                fmi2Status::Error,
                &format!(
                    "{f}: the parameters set do not define the states ({} checks them)",
                    self.api.name(Call::ExitInitializationMode)
                ),
            );
        };
        let mut values = vec![0.0; out.len()];
        if derivatives {
            self.model.derivatives(engine, &mut values);
        } else {
            self.model.get_continuous_states(engine, &mut values);
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return self.fail(
                fmi2Status::Error,
                &format!(
                    "{f}: value {i} ('{}') came out {}, not finite",
                    M::continuous_states()[i].state,
                    Num(values[i])
                ),
            );
        }
        out.copy_from_slice(&values);
        fmi2Status::OK
    }

    /// `fmi2GetEventIndicators`: the model has none, `ni` must be 0.
    pub fn get_event_indicators(&mut self, ni: usize) -> fmi2Status {
        let f = if self.api == Api::Fmi2 { "fmi2GetEventIndicators" } else { "fmi3GetEventIndicators" };
        if let Err(s) = self.check_sequence(Call::GetContinuous, f) {
            return s;
        }
        if ni != 0 {
            let what = if self.api == Api::Fmi2 { "ni" } else { "nEventIndicators" };
            return self
                .fail(fmi2Status::Error, &format!("{f}: {what} = {ni}, but this model has no event indicators"));
        }
        fmi2Status::OK
    }

    /// `fmi2GetNominalsOfContinuousStates` into `out`.
    pub fn get_nominals(&mut self, out: &mut [f64]) -> fmi2Status {
        let f = self.api.name(Call::GetNominals);
        if let Err(s) = self.check_sequence(Call::GetNominals, f) {
            return s;
        }
        if let Err(s) = self.check_nx(out.len(), f) {
            return s;
        }
        for (o, s) in out.iter_mut().zip(M::continuous_states()) {
            *o = s.nominal;
        }
        fmi2Status::OK
    }

    pub fn last_successful_time(&self) -> Result<f64, fmi2Status> {
        self.check_sequence(Call::GetStatus, if self.api == Api::Fmi2 { "fmi2GetRealStatus" } else { "fmi3DoStep" })?;
        Ok(self.last_successful_time)
    }

    pub fn terminated(&self) -> Result<bool, fmi2Status> {
        self.check_sequence(
            Call::GetStatus,
            if self.api == Api::Fmi2 { "fmi2GetBooleanStatus" } else { "fmi3DoStep" },
        )?;
        Ok(self.terminated)
    }

    pub fn snapshot(&self) -> Snapshot<M> {
        Snapshot {
            state: self.state,
            time: self.time,
            start_time: self.start_time,
            last_successful_time: self.last_successful_time,
            stop_time: self.stop_time,
            terminated: self.terminated,
            outputs_stale: self.outputs_stale,
            model: self.model.clone(),
            running: self.running.clone(),
        }
    }

    /// Whether `s` may replace this instance's state: its times are finite,
    /// every parameter and input holds a finite value inside its declared
    /// range (an enumeration one of its items), and the model accepts it
    /// ([`Model::validate_state`]). A state this layer wrote always passes; a
    /// crafted one (bytes with a recomputed checksum) may not.
    pub fn validate(&self, s: &Snapshot<M>) -> Result<(), String> {
        for (what, t) in
            [("time", s.time), ("start time", s.start_time), ("last successful time", s.last_successful_time)]
        {
            if !t.is_finite() {
                return Err(format!("its {what} {} is not finite", Num(t)));
            }
        }
        if let Some(stop) = s.stop_time {
            if !stop.is_finite() {
                return Err(format!("its stopTime {} is not finite", Num(stop)));
            }
        }
        for v in &self.variables {
            let checked = match &v.access {
                Access::Real { get, set: Some(_), min, max, .. } => {
                    let x = get(&s.model);
                    if x.is_finite() {
                        check_range(v.name, x, *min, *max, "").and_then(|()| check_accepted(v, x, ""))
                    } else {
                        Err(format!("'{}' = {} is not finite", v.name, Num(x)))
                    }
                }
                Access::Integer { get, set: Some(_), enumeration: Some(t), .. } => {
                    let x = get(&s.model);
                    match t.item(x) {
                        Some(_) => Ok(()),
                        None => Err(format!("'{}' = {x} is not an item of its enumeration {}", v.name, t.name)),
                    }
                }
                Access::Integer { get, set: Some(_), min, max, .. } => {
                    check_range(v.name, f64::from(get(&s.model)), min.map(f64::from), max.map(f64::from), "")
                }
                _ => Ok(()),
            };
            checked.map_err(|e| e.trim_start_matches(": ").to_string())?;
        }
        let me_state = matches!(s.state, State::EventMode | State::ContinuousTimeMode);
        let cs_state = matches!(s.state, State::StepComplete | State::StepFailed);
        if me_state && !self.model_exchange || cs_state && self.model_exchange {
            return Err(format!(
                "it is a state of {} (state {:?}) and this instance is one of {}",
                if me_state { "Model Exchange" } else { "Co-Simulation" },
                s.state,
                if self.model_exchange { "Model Exchange" } else { "Co-Simulation" }
            ));
        }
        let started = me_state || matches!(s.state, State::StepComplete | State::StepFailed | State::Terminated);
        let before = matches!(s.state, State::Instantiated | State::InitializationMode);
        if started && s.running.is_none() || before && s.running.is_some() {
            return Err(format!(
                "in state {:?} the run {} an engine",
                s.state,
                if started { "must have" } else { "cannot have" }
            ));
        }
        s.model.validate_state(s.running.as_ref())
    }

    pub fn restore(&mut self, s: &Snapshot<M>) {
        self.state = s.state;
        self.time = s.time;
        self.start_time = s.start_time;
        self.last_successful_time = s.last_successful_time;
        self.stop_time = s.stop_time;
        self.terminated = s.terminated;
        self.outputs_stale = s.outputs_stale;
        self.model = s.model.clone();
        self.running = s.running.clone();
        self.preview = None;
    }

    pub fn serialize(&self, s: &Snapshot<M>) -> Result<Vec<u8>, String> {
        snapshot::serialize(&self.guid, s)
    }

    /// The snapshot in `bytes`, refused unless it is intact and [`Instance::validate`] accepts it.
    pub fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot<M>, String> {
        let s = snapshot::deserialize(&self.guid, bytes)?;
        self.validate(&s).map_err(|e| format!("serialized FMU state refused: {e}"))?;
        Ok(s)
    }
}

/// `Err` naming the first of the Real outputs `outputs` (of `variables`) whose value in `model` is
/// not finite (checked after every step).
fn finite_outputs<M>(variables: &[Variable<M>], outputs: &[RealOutput<M>], model: &M) -> Result<(), String> {
    for &(i, get) in outputs {
        let x = get(model);
        if !x.is_finite() {
            return Err(format!("the output '{}' came out {}, not finite", variables[i].name, Num(x)));
        }
    }
    Ok(())
}

/// The check of [`Variable::accepting`], if `v` has one.
fn check_accepted<M>(v: &Variable<M>, x: f64, function: &str) -> Result<(), String> {
    match v.accepts {
        Some(check) => check(x).map_err(|why| format!("{function}: '{}' = {} rejected: {why}", v.name, Num(x))),
        None => Ok(()),
    }
}

fn check_range(name: &str, x: f64, min: Option<f64>, max: Option<f64>, function: &str) -> Result<(), String> {
    let below = min.is_some_and(|lo| x < lo);
    let above = max.is_some_and(|hi| x > hi);
    if below || above {
        let lo = min.map_or("-inf".to_string(), |v| Num(v).to_string());
        let hi = max.map_or("+inf".to_string(), |v| Num(v).to_string());
        return Err(format!("{function}: '{name}' = {} is outside its allowed range [{lo}, {hi}]", Num(x)));
    }
    Ok(())
}
