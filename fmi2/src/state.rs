//! The FMI 2.0 Co-Simulation state machine (standard, section 4.2.4).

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
        }
    }

    /// Whether the standard allows this call in `state`.
    pub fn allowed_in(self, state: State) -> bool {
        use State::*;
        match self {
            Call::SetDebugLogging | Call::Reset | Call::FmuState => true,
            Call::SetupExperiment | Call::EnterInitializationMode => state == Instantiated,
            Call::ExitInitializationMode => state == InitializationMode,
            Call::Terminate => matches!(state, StepComplete | StepFailed),
            Call::GetValues => state != Instantiated,
            Call::SetValues => matches!(state, Instantiated | InitializationMode | StepComplete),
            Call::DoStep => state == StepComplete,
            Call::GetStatus => matches!(state, StepComplete | StepFailed | Terminated),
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
        let all = [Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error];
        let table: &[(Call, &[State])] = &[
            (Call::SetupExperiment, &[Instantiated]),
            (Call::EnterInitializationMode, &[Instantiated]),
            (Call::ExitInitializationMode, &[InitializationMode]),
            (Call::Terminate, &[StepComplete, StepFailed]),
            (Call::GetValues, &[InitializationMode, StepComplete, StepFailed, Terminated, Error]),
            (Call::SetValues, &[Instantiated, InitializationMode, StepComplete]),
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
