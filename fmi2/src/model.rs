//! What a model provides to the FMI layer.

use crate::variables::Variable;
use model_description::DefaultExperiment;
use serde::{de::DeserializeOwned, Serialize};

/// Why a model did not take a step.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The step was attempted and cannot be completed (integration failure,
    /// non-finite result): `fmi2Discard`. The instance then only reports its
    /// status, or is reset, restored or terminated.
    Discard(String),
    /// The step was refused before anything was computed, because of its
    /// arguments (a step size beyond what the model accepts): `fmi2Error`,
    /// and the instance stays where it was, as for any refused call.
    Refused(String),
}

impl From<String> for StepError {
    fn from(message: String) -> Self {
        StepError::Discard(message)
    }
}

impl From<&str> for StepError {
    fn from(message: &str) -> Self {
        StepError::Discard(message.to_string())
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

/// A co-simulation model, in safe Rust and without any C.
///
/// The layer owns the call sequence, the argument checks and the value
/// references; the model owns its numbers. `Clone` gives `fmi2GetFMUstate`,
/// `Serialize`/`Deserialize` give `fmi2SerializeFMUstate`: everything a model
/// needs to continue a run must be in the value itself.
pub trait Model: Clone + Serialize + DeserializeOwned + 'static {
    /// Name, identifier, description, default experiment.
    fn info() -> ModelInfo;

    /// Every variable, in the order of the model description. Value
    /// references are the positions in this list.
    fn variables() -> Vec<Variable<Self>>;

    /// A fresh instance holding the start values of every variable (the
    /// model description's `start` attributes are read from it).
    fn new() -> Self;

    /// Called by `fmi2ExitInitializationMode`: check the parameters as a
    /// whole (each one is already within its declared min/max) and set up the
    /// initial state. An `Err` message names the offending parameter and its
    /// allowed range; the instance then stays in initialization mode.
    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String>;

    /// Advance from `time` to `time + step` with the inputs held. On `Err`
    /// the layer reports `fmi2Discard` ([`StepError::Discard`], what a
    /// `String` error converts into) or `fmi2Error` ([`StepError::Refused`]);
    /// either way the model must leave its state as it was.
    fn do_step(&mut self, time: f64, step: f64) -> Result<(), StepError>;

    /// Bring output values up to date with the current state and inputs.
    /// The layer calls it before outputs are read after anything changed.
    fn update_outputs(&mut self) {}

    /// Whether `self`, a candidate state from `fmi2DeSerializeFMUstate` or
    /// `fmi2SetFMUstate`, may replace the live one: `Err` says what is wrong
    /// (a non-finite number, a parameter its own checks refuse, a broken
    /// invariant) and the call fails with `fmi2Error`, the instance keeping
    /// its state. The layer has already checked every parameter and input
    /// against its declared range. Every state the model reaches through the
    /// FMI calls must pass. [`crate::finite::all_finite`] helps. Default: `Ok`.
    fn validate_state(&self) -> Result<(), String> {
        Ok(())
    }
}
