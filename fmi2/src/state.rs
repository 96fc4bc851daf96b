//! The FMI 2.0 state machines: Co-Simulation (standard, section 4.2.4) and Model Exchange
//! (section 3.2.3, without event indicators or time events: Event Mode is entered after
//! initialization and when the importer asks).

use serde::{Deserialize, Serialize};

/// Where an instance is in its life. `fmi2DoStep` runs synchronously, so the
/// standard's `stepInProgress` and `stepCanceled` never occur.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    /// Model Exchange: Event Mode (after `fmi2ExitInitializationMode`, `fmi2EnterEventMode`).
    EventMode,
    /// Model Exchange: Continuous-Time Mode (after `fmi2EnterContinuousTimeMode`).
    ContinuousTimeMode,
}

/// The FMI functions whose legality depends on the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetValues,
    SetValues,
    FmuState,
    DoStep,
    GetStatus,
    /// Model Exchange: `fmi2EnterEventMode`.
    EnterEventMode,
    /// Model Exchange: `fmi2NewDiscreteStates`.
    NewDiscreteStates,
    /// Model Exchange: `fmi2EnterContinuousTimeMode`.
    EnterContinuousTimeMode,
    /// Model Exchange: `fmi2CompletedIntegratorStep`.
    CompletedIntegratorStep,
    /// Model Exchange: `fmi2SetTime`.
    SetTime,
    /// Model Exchange: `fmi2SetContinuousStates`.
    SetContinuousStates,
    /// Model Exchange: `fmi2GetDerivatives`, `fmi2GetEventIndicators`, `fmi2GetContinuousStates`.
    GetContinuous,
    /// Model Exchange: `fmi2GetNominalsOfContinuousStates`.
    GetNominals,
}

/// The C API an instance serves: FMI 2.0 (`export_fmi2!`) or FMI 3.0 (the `fmi3` crate, which
/// drives the same instance through its own state machine and names its functions in messages).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Api {
    Fmi2,
    Fmi3,
}

impl Api {
    /// The C name of `call` in this API, for messages (FMI 3.0 has no `fmi3SetupExperiment`: its
    /// arguments are those of `fmi3EnterInitializationMode`).
    pub fn name(self, call: Call) -> &'static str {
        match self {
            Api::Fmi2 => call.c_name(),
            Api::Fmi3 => match call {
                Call::SetDebugLogging => "fmi3SetDebugLogging",
                Call::SetupExperiment | Call::EnterInitializationMode => "fmi3EnterInitializationMode",
                Call::ExitInitializationMode => "fmi3ExitInitializationMode",
                Call::Terminate => "fmi3Terminate",
                Call::Reset => "fmi3Reset",
                Call::GetValues => "fmi3Get*",
                Call::SetValues => "fmi3Set*",
                Call::FmuState => "fmi3*FMUState",
                Call::DoStep => "fmi3DoStep",
                Call::GetStatus => "fmi3DoStep",
                Call::EnterEventMode => "fmi3EnterEventMode",
                Call::NewDiscreteStates => "fmi3UpdateDiscreteStates",
                Call::EnterContinuousTimeMode => "fmi3EnterContinuousTimeMode",
                Call::CompletedIntegratorStep => "fmi3CompletedIntegratorStep",
                Call::SetTime => "fmi3SetTime",
                Call::SetContinuousStates => "fmi3SetContinuousStates",
                Call::GetContinuous => "fmi3GetContinuousStateDerivatives/EventIndicators/ContinuousStates",
                Call::GetNominals => "fmi3GetNominalsOfContinuousStates",
            },
        }
    }
}

impl Call {
    /// The C name, for messages.
    pub fn c_name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetValues => "fmi2Get*",
            Call::SetValues => "fmi2Set*",
            Call::FmuState => "fmi2*FMUstate",
            Call::DoStep => "fmi2DoStep",
            Call::GetStatus => "fmi2Get*Status",
            Call::EnterEventMode => "fmi2EnterEventMode",
            Call::NewDiscreteStates => "fmi2NewDiscreteStates",
            Call::EnterContinuousTimeMode => "fmi2EnterContinuousTimeMode",
            Call::CompletedIntegratorStep => "fmi2CompletedIntegratorStep",
            Call::SetTime => "fmi2SetTime",
            Call::SetContinuousStates => "fmi2SetContinuousStates",
            Call::GetContinuous => "fmi2GetDerivatives/EventIndicators/ContinuousStates",
            Call::GetNominals => "fmi2GetNominalsOfContinuousStates",
        }
    }

    /// Whether the standard allows this call in `state`.
    pub fn allowed_in(self, state: State) -> bool {
        use State::*;
        match self {
            Call::SetDebugLogging | Call::Reset | Call::FmuState => true,
            Call::SetupExperiment | Call::EnterInitializationMode => state == Instantiated,
            Call::ExitInitializationMode => state == InitializationMode,
            Call::Terminate => matches!(state, StepComplete | StepFailed | EventMode | ContinuousTimeMode),
            Call::GetValues => state != Instantiated,
            Call::SetValues => {
                matches!(state, Instantiated | InitializationMode | StepComplete | EventMode | ContinuousTimeMode)
            }
            Call::DoStep => state == StepComplete,
            Call::GetStatus => matches!(state, StepComplete | StepFailed | Terminated),
            Call::EnterEventMode | Call::CompletedIntegratorStep | Call::SetContinuousStates => {
                state == ContinuousTimeMode
            }
            Call::NewDiscreteStates | Call::EnterContinuousTimeMode => state == EventMode,
            Call::SetTime => matches!(state, EventMode | ContinuousTimeMode),
            Call::GetContinuous => {
                matches!(state, InitializationMode | EventMode | ContinuousTimeMode | Terminated | Error)
            }
            Call::GetNominals => state != Error,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard's table, row by row: which states allow each call.
    #[test]
    fn matches_the_standard_table() {
        use State::*;
        let all = [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
            EventMode,
            ContinuousTimeMode,
        ];
        let table: &[(Call, &[State])] = &[
            (Call::SetupExperiment, &[Instantiated]),
            (Call::EnterInitializationMode, &[Instantiated]),
            (Call::ExitInitializationMode, &[InitializationMode]),
            (Call::Terminate, &[StepComplete, StepFailed, EventMode, ContinuousTimeMode]),
            (
                Call::GetValues,
                &[InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode],
            ),
            (Call::SetValues, &[Instantiated, InitializationMode, StepComplete, EventMode, ContinuousTimeMode]),
            // Model Exchange (section 3.2.3), without event indicators or time events.
            (Call::EnterEventMode, &[ContinuousTimeMode]),
            (Call::CompletedIntegratorStep, &[ContinuousTimeMode]),
            (Call::SetContinuousStates, &[ContinuousTimeMode]),
            (Call::NewDiscreteStates, &[EventMode]),
            (Call::EnterContinuousTimeMode, &[EventMode]),
            (Call::SetTime, &[EventMode, ContinuousTimeMode]),
            (Call::GetContinuous, &[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]),
            (
                Call::GetNominals,
                &[
                    Instantiated,
                    InitializationMode,
                    StepComplete,
                    StepFailed,
                    Terminated,
                    EventMode,
                    ContinuousTimeMode,
                ],
            ),
            (Call::DoStep, &[StepComplete]),
            (Call::GetStatus, &[StepComplete, StepFailed, Terminated]),
            (Call::Reset, &all),
            (Call::FmuState, &all),
        ];
        for (call, allowed) in table {
            for s in all {
                assert_eq!(call.allowed_in(s), allowed.contains(&s), "{call:?} in {s:?}");
            }
        }
    }
}
