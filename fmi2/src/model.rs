//! What a model provides to the FMI layer.

use crate::logging::Logger;
use crate::variables::Variable;
use model_description::DefaultExperiment;
use serde::{de::DeserializeOwned, Serialize};
use std::cell::Cell;

/// Why a model call did not complete. Whatever the variant, the model leaves its state (and the
/// running engine) as it was before the call.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// The step was attempted and cannot be completed (integration failure, non-finite result):
    /// `fmi2DoStep` returns `fmi2Discard` and the instance then only reports its status, or is
    /// reset, restored or terminated.
    Discard(String),
    /// The call is refused before anything is computed, because of its arguments or of the
    /// parameters (a step size beyond what the model accepts, parameters that do not fit together):
    /// `fmi2Error`, and the instance stays where it was, as for any refused call.
    Error(String),
    /// The model asks to end the simulation (its end condition is met): `fmi2DoStep` returns
    /// `fmi2Discard`, `fmi2GetBooleanStatus(fmi2Terminated)` then reports true and
    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)` the start of the step, where the slave
    /// terminated (FMI 2.0, `fmi2StatusKind` `fmi2Terminated`). From [`Model::start`] it fails the
    /// call like [`ModelError::Error`].
    Terminate(String),
}

impl From<String> for ModelError {
    /// A plain message is a failed step: [`ModelError::Discard`].
    fn from(message: String) -> Self {
        ModelError::Discard(message)
    }
}

impl From<&str> for ModelError {
    fn from(message: &str) -> Self {
        ModelError::Discard(message.to_string())
    }
}

impl ModelError {
    /// The message, whatever the variant.
    pub fn message(&self) -> &str {
        match self {
            ModelError::Discard(m) | ModelError::Error(m) | ModelError::Terminate(m) => m,
        }
    }
}

/// The `copyright` of the models of this workspace (the attribute of `fmiModelDescription`),
/// declared once: every FMU's [`ModelInfo`] takes it from here.
pub const COPYRIGHT: &str = "Copyright (c) 2026 the tracked-vehicle-fmu contributors";

/// The `license` of the models of this workspace: the workspace's licence (`license` in
/// `Cargo.toml`), declared once next to the version.
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");

/// Static facts about a model, written into the model description.
#[derive(Clone, Debug)]
pub struct ModelInfo {
    pub model_name: &'static str,
    /// The archive's base name and the shared library's name.
    pub model_identifier: &'static str,
    pub description: &'static str,
    pub author: &'static str,
    pub version: &'static str,
    /// `copyright` of the description (this workspace's FMUs: [`COPYRIGHT`]).
    pub copyright: &'static str,
    /// `license` of the description (this workspace's FMUs: [`LICENSE`]).
    pub license: &'static str,
    pub default_experiment: DefaultExperiment,
}

/// One continuous state of a model that also offers FMI 2.0 Model Exchange
/// ([`Model::continuous_states`]): the Real variable that holds it, the Real variable of its time
/// derivative (declared by the model, usually a local appended to its variables), and its nominal
/// value (`fmi2GetNominalsOfContinuousStates`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuousState {
    pub state: &'static str,
    pub derivative: &'static str,
    pub nominal: f64,
}

/// A co-simulation model, in safe Rust and without any C.
///
/// The layer owns the call sequence, the argument checks, the value references, the time and the
/// logger; the model owns its numbers. A model lives in two phases:
///
/// - **configuration** (instantiated, initialization mode): the value of `Self` holds the
///   parameters, the inputs and the output values the importer reads. The outputs of
///   initialization mode are computed by [`Model::initial_outputs`] from an engine
///   [`Model::preview`] builds; the layer keeps that engine until a parameter (any variable but an
///   input) is set or the time changes, so it is built once, not at every read;
/// - **running** (from `fmi2ExitInitializationMode` on): [`Model::start`] checks the parameters
///   as a whole and creates the engine of the run, a [`Model::Running`] the layer holds and hands
///   to [`Model::do_step`] and [`Model::update_outputs`]. There is no "not initialised" case:
///   the layer calls these only with the engine. A tunable parameter the importer sets between
///   steps reaches the engine through [`Model::retune`].
///
/// Every call gets a [`Context`]: the current time, the start time and the logger (messages in
/// the model's own log categories, [`Model::log_categories`], filtered and capped by the layer).
///
/// `Clone` gives `fmi2GetFMUstate`, `Serialize`/`Deserialize` give `fmi2SerializeFMUstate`, of
/// the model and of its running engine together: everything a model needs to continue a run must
/// be in these two values.
pub trait Model: Clone + Serialize + DeserializeOwned + 'static {
    /// The engine of a run: created by [`Model::start`], held by the layer (and in its FMU
    /// states) until `fmi2Reset`. A model without one uses `()`.
    type Running: Clone + Serialize + DeserializeOwned + 'static;

    /// Name, identifier, description, default experiment.
    fn info() -> ModelInfo;

    /// Every variable, in the order of the model description. Value
    /// references are the positions in this list.
    fn variables() -> Vec<Variable<Self>>;

    /// A fresh instance holding the start values of every variable (the
    /// model description's `start` attributes are read from it).
    fn new() -> Self;

    /// The model's own log categories, `(name, description)`, written into the description's
    /// `LogCategories` after the layer's ones; messages logged with [`Context::log`] in one of them
    /// reach the importer while it is on. Like `logCalls`, they are on from instantiation when
    /// `loggingOn` is true, and `fmi2SetDebugLogging` switches them by name (or all with
    /// `logAll`). A name must differ from the layer's. Default: none.
    fn log_categories() -> &'static [(&'static str, &'static str)] {
        &[]
    }

    /// Called by `fmi2ExitInitializationMode`: check the parameters as a whole (each one is
    /// already within its declared min/max) and create the engine of the run, starting at
    /// `ctx.time()`. On `Err` (a message naming the offending parameter and its allowed range)
    /// the call returns `fmi2Error` and the instance stays in initialization mode, its model as it
    /// was (the layer restores it).
    fn start(&mut self, ctx: &Context) -> Result<Self::Running, ModelError>;

    /// The engine the outputs of initialization mode are computed from, built from the parameters
    /// without the checks of [`Model::start`] (`None`: none can be built from them; the outputs
    /// then show what [`Model::initial_outputs`] makes of that). Default: `None`.
    fn preview(&self, _ctx: &Context) -> Option<Self::Running> {
        None
    }

    /// Brings the output values of initialization mode up to date with the parameters and inputs,
    /// from the engine of [`Model::preview`]. The layer calls it before outputs are read after
    /// anything changed. Default: nothing.
    fn initial_outputs(&mut self, _preview: Option<&Self::Running>, _ctx: &Context) {}

    /// Advances `running` from `ctx.time()` (the communication point) to `ctx.time() + step`
    /// with the inputs held. On `Err` the layer reports `fmi2Discard` ([`ModelError::Discard`],
    /// what a `String` error converts into, or [`ModelError::Terminate`]) or `fmi2Error`
    /// ([`ModelError::Error`]); either way the model and `running` must be left as they were.
    fn do_step(&mut self, running: &mut Self::Running, ctx: &Context, step: f64) -> Result<(), ModelError>;

    /// Hands the running engine the tunable parameters the importer has just set: called by
    /// `fmi2SetReal` and friends after they have written one or more tunable parameters (each
    /// already within its declared min/max) while the run is on (from `fmi2ExitInitializationMode`
    /// on), once per call, before the outputs are read or the next `fmi2DoStep` advances
    /// `running`. Check the parameters as [`Model::start`] does and bring `running` into line, so
    /// that it works with the new values from the next step on. On `Err` (a message naming the
    /// offending parameter and its allowed range) the call returns `fmi2Error` and the layer
    /// restores the model as it was before the call; `running` must be left as it was (as by
    /// [`Model::do_step`]). Default: `Ok`, nothing (a model that reads its tunable parameters from
    /// `self` at each step needs nothing more).
    fn retune(&mut self, _running: &mut Self::Running, _ctx: &Context) -> Result<(), ModelError> {
        Ok(())
    }

    /// Brings output values up to date with the running engine and the current inputs. The layer
    /// calls it at the end of every step, and before outputs are read after anything changed.
    /// After a step every Real output must come out finite: else the layer discards the step
    /// (`fmi2Discard`, naming the output) as it stands, and `fmi2GetReal` refuses the non-finite
    /// values (no copy of the model is kept at every step to put back). Default: nothing.
    fn update_outputs(&mut self, _running: &Self::Running, _ctx: &Context) {}

    /// Whether `self` and `running` (its engine, `None` before `fmi2ExitInitializationMode`), a
    /// candidate state from `fmi2DeSerializeFMUstate` or `fmi2SetFMUstate`, may replace the live
    /// one: `Err` says what is wrong (a non-finite number, a parameter its own checks refuse, a
    /// broken invariant) and the call fails with `fmi2Error`, the instance keeping its state. The
    /// layer has already checked every parameter and input against its declared range, and that
    /// the engine is there exactly when the state says the run has started. Every state the model
    /// reaches through the FMI calls must pass. [`crate::finite::all_finite`] helps. Default: `Ok`.
    fn validate_state(&self, _running: Option<&Self::Running>) -> Result<(), String> {
        Ok(())
    }

    // --- Model Exchange (optional) ---------------------------------------------------------

    /// The continuous states, in the order of the state vector of FMI 2.0 Model Exchange. Empty
    /// (the default): the model offers Co-Simulation only, `fmi2Instantiate` refuses
    /// `fmi2ModelExchange` and the description has no `ModelExchange` element. A model that
    /// declares states implements the four methods below too; the same binary then offers both
    /// interfaces (`export_fmi2!(ModelExchange: Model)` beside `export_fmi2!(Model)`). Its engine ([`Model::Running`]) is the
    /// one of Co-Simulation, created by [`Model::start`]; under Model Exchange it is never stepped:
    /// the importer's solver sets its time and states.
    fn continuous_states() -> &'static [ContinuousState] {
        &[]
    }

    /// Writes the continuous states of `running` into `x` (`x.len()` is the number of states).
    fn get_continuous_states(&self, _running: &Self::Running, _x: &mut [f64]) {}

    /// Sets the continuous states of `running` to `x` (every value finite: the layer checked).
    /// `Err`: the values are refused (the call returns `fmi2Error`, `running` as it was).
    fn set_continuous_states(&mut self, _running: &mut Self::Running, _x: &[f64]) -> Result<(), String> {
        Err("this model has no continuous states".into())
    }

    /// Sets the time of `running` (`fmi2SetTime`, finite).
    fn set_time(&mut self, _running: &mut Self::Running, _time: f64) {}

    /// The time derivatives of the continuous states at the current time, states and inputs, into
    /// `dx` (`dx.len()` is the number of states). The layer calls
    /// [`Model::update_exchange_outputs`] first, so the output values are up to date.
    fn derivatives(&self, _running: &Self::Running, _dx: &mut [f64]) {}

    /// Under Model Exchange, brings the output values up to date with `running` and the inputs, in
    /// place of [`Model::update_outputs`] (whose values may belong to a communication step).
    /// Default: [`Model::update_outputs`].
    fn update_exchange_outputs(&mut self, running: &Self::Running, ctx: &Context) {
        self.update_outputs(running, ctx)
    }
}

/// What the layer tells a model at each call: the time, and a logger routed through the
/// importer's callback with the layer's category filtering and message caps.
pub struct Context<'a> {
    time: f64,
    start_time: f64,
    logger: &'a Logger,
    warned: Cell<bool>,
}

impl<'a> Context<'a> {
    /// A context at `time` for a run that started (or starts) at `start_time`, s.
    pub fn new(time: f64, start_time: f64, logger: &'a Logger) -> Self {
        Context { time, start_time, logger, warned: Cell::new(false) }
    }

    /// The current time, s: the communication point of `fmi2DoStep`, else the instance's time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The start time of the run (`startTime` of `fmi2SetupExperiment`), s.
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    /// Whether messages in the model's log category `category` reach the importer now (so that a
    /// model can skip formatting them). A category the model does not declare is never on.
    pub fn logs(&self, category: &str) -> bool {
        self.logger.model_category_on(category)
    }

    /// Logs `message` (debug information, status `fmi2OK`) in the model's log category
    /// `category`, if it is on.
    pub fn log(&self, category: &str, message: &str) {
        self.logger.model_message(category, message);
    }

    /// Logs a warning (category `logStatusWarning`); the call then returns `fmi2Warning` unless
    /// it fails.
    pub fn warn(&self, message: &str) {
        self.warned.set(true);
        self.logger.status(crate::ctypes::fmi2Status::Warning, message);
    }

    /// Whether [`Context::warn`] was called.
    pub fn warned(&self) -> bool {
        self.warned.get()
    }

    /// The status of a call that succeeded with this context: `fmi2Warning` if the model warned,
    /// else `fmi2OK`.
    pub(crate) fn success_status(&self) -> crate::ctypes::fmi2Status {
        if self.warned() {
            crate::ctypes::fmi2Status::Warning
        } else {
            crate::ctypes::fmi2Status::OK
        }
    }
}
