//! The FMI 3.0 state machines: Co-Simulation (standard, section 4.2) without Event Mode,
//! Configuration Mode or intermediate updates (`hasEventMode`, `providesIntermediateUpdate` are
//! false; there are no structural parameters), and Model Exchange (section 3.2) for a model that
//! declares continuous states: Event Mode after initialization and when the importer asks, and
//! Continuous-Time Mode, without event indicators, time events or discrete states.
//!
//! The instance itself is an `fmi2::instance::Instance` (one implementation of values, checks and
//! FMU states for both APIs); its state is read through [`State::of`], so that an FMU state
//! restored by `fmi3SetFMUState` brings the 3.0 state with it.

use fmi2::state::State as Inner;

/// Where an FMI 3.0 Co-Simulation instance is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepMode,
    /// After `fmi3DoStep` returned `fmi3Discard`: the outputs can be read, an FMU state set, the
    /// instance terminated or reset, but not stepped (the standard's `StepDiscarded`).
    StepDiscarded,
    Terminated,
    /// Model Exchange: Event Mode (after `fmi3ExitInitializationMode`, `fmi3EnterEventMode`).
    EventMode,
    /// Model Exchange: Continuous-Time Mode (after `fmi3EnterContinuousTimeMode`).
    ContinuousTimeMode,
    /// After an internal error (a panic caught at the C boundary): only `fmi3Reset`,
    /// `fmi3SetFMUState`, `fmi3FreeInstance` and reads for diagnosis.
    Error,
}

impl State {
    /// The 3.0 state of an instance whose layer state is `inner`.
    pub fn of(inner: Inner) -> State {
        match inner {
            Inner::Instantiated => State::Instantiated,
            Inner::InitializationMode => State::InitializationMode,
            Inner::StepComplete => State::StepMode,
            Inner::StepFailed => State::StepDiscarded,
            Inner::Terminated => State::Terminated,
            Inner::Error => State::Error,
            // Model Exchange (a Co-Simulation instance never reaches them: an FMU state in one of
            // them is refused by a Co-Simulation instance).
            Inner::EventMode => State::EventMode,
            Inner::ContinuousTimeMode => State::ContinuousTimeMode,
        }
    }
}

/// The FMI 3.0 functions whose legality depends on the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    GetValues,
    SetValues,
    DoStep,
    /// Model Exchange: `fmi3EnterEventMode`.
    EnterEventMode,
    /// Model Exchange: `fmi3UpdateDiscreteStates`.
    UpdateDiscreteStates,
    /// Model Exchange: `fmi3EnterContinuousTimeMode`.
    EnterContinuousTimeMode,
    /// Model Exchange: `fmi3CompletedIntegratorStep`.
    CompletedIntegratorStep,
    /// Model Exchange: `fmi3SetTime`.
    SetTime,
    /// Model Exchange: `fmi3SetContinuousStates`.
    SetContinuousStates,
    /// Model Exchange: `fmi3GetContinuousStateDerivatives`, `fmi3GetEventIndicators`,
    /// `fmi3GetContinuousStates`.
    GetContinuous,
    /// Model Exchange: `fmi3GetNominalsOfContinuousStates`.
    GetNominals,
}

impl Call {
    /// Whether the standard allows this call in `state` (for an FMU without Configuration Mode,
    /// and without Event Mode in Co-Simulation). `fmi3SetDebugLogging`, `fmi3Reset`,
    /// `fmi3FreeInstance`, the FMU state functions and `fmi3GetNumberOf*` are allowed in every
    /// state. Which interface the instance serves is checked before (an ME function on a
    /// Co-Simulation instance is refused whatever its state).
    pub fn allowed_in(self, state: State) -> bool {
        use State::*;
        match self {
            Call::EnterInitializationMode => state == Instantiated,
            Call::ExitInitializationMode => state == InitializationMode,
            Call::Terminate => matches!(state, StepMode | StepDiscarded | EventMode | ContinuousTimeMode),
            Call::GetValues => state != Instantiated,
            Call::SetValues => {
                matches!(state, Instantiated | InitializationMode | StepMode | EventMode | ContinuousTimeMode)
            }
            Call::DoStep => state == StepMode,
            Call::EnterEventMode | Call::CompletedIntegratorStep | Call::SetContinuousStates => {
                state == ContinuousTimeMode
            }
            Call::UpdateDiscreteStates | Call::EnterContinuousTimeMode => state == EventMode,
            Call::SetTime => matches!(state, EventMode | ContinuousTimeMode),
            Call::GetContinuous => {
                matches!(state, InitializationMode | EventMode | ContinuousTimeMode | Terminated | Error)
            }
            Call::GetNominals => {
                matches!(state, Instantiated | InitializationMode | EventMode | ContinuousTimeMode | Terminated)
            }
        }
    }

    /// What the importer may do instead, for the message of a refused call.
    pub fn hint(self, state: State) -> &'static str {
        match (self, state) {
            (Call::DoStep, State::StepDiscarded) => {
                "the previous step was discarded: set an earlier FMU state (fmi3SetFMUState), or terminate or reset"
            }
            (Call::DoStep, State::InitializationMode) => "call fmi3ExitInitializationMode first",
            (Call::SetContinuousStates | Call::CompletedIntegratorStep | Call::EnterEventMode, State::EventMode) => {
                "call fmi3EnterContinuousTimeMode first"
            }
            (Call::UpdateDiscreteStates | Call::EnterContinuousTimeMode, State::ContinuousTimeMode) => {
                "call fmi3EnterEventMode first"
            }
            (
                Call::SetTime
                | Call::SetContinuousStates
                | Call::CompletedIntegratorStep
                | Call::EnterEventMode
                | Call::UpdateDiscreteStates
                | Call::EnterContinuousTimeMode,
                State::InitializationMode,
            ) => "call fmi3ExitInitializationMode first (it enters Event Mode)",
            (Call::DoStep | Call::ExitInitializationMode | Call::GetValues, State::Instantiated) => {
                "call fmi3EnterInitializationMode first"
            }
            (_, State::Terminated) => "the instance is terminated: fmi3Reset or fmi3FreeInstance",
            (_, State::Error) => "the instance is in the error state: fmi3Reset or fmi3SetFMUState recover it",
            (_, State::EventMode | State::ContinuousTimeMode) => {
                "see the standard's Model Exchange state machine (section 3.2)"
            }
            _ => "see the standard's state machine (section 4.2)",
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
            StepMode,
            StepDiscarded,
            Terminated,
            EventMode,
            ContinuousTimeMode,
            Error,
        ];
        let table: &[(Call, &[State])] = &[
            (Call::EnterInitializationMode, &[Instantiated]),
            (Call::ExitInitializationMode, &[InitializationMode]),
            (Call::Terminate, &[StepMode, StepDiscarded, EventMode, ContinuousTimeMode]),
            (
                Call::GetValues,
                &[InitializationMode, StepMode, StepDiscarded, Terminated, EventMode, ContinuousTimeMode, Error],
            ),
            (Call::SetValues, &[Instantiated, InitializationMode, StepMode, EventMode, ContinuousTimeMode]),
            (Call::DoStep, &[StepMode]),
            // Model Exchange (section 3.2), without event indicators, time events or discrete
            // states.
            (Call::EnterEventMode, &[ContinuousTimeMode]),
            (Call::UpdateDiscreteStates, &[EventMode]),
            (Call::EnterContinuousTimeMode, &[EventMode]),
            (Call::CompletedIntegratorStep, &[ContinuousTimeMode]),
            (Call::SetTime, &[EventMode, ContinuousTimeMode]),
            (Call::SetContinuousStates, &[ContinuousTimeMode]),
            (Call::GetContinuous, &[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]),
            (Call::GetNominals, &[Instantiated, InitializationMode, EventMode, ContinuousTimeMode, Terminated]),
        ];
        for (call, allowed) in table {
            for s in all {
                assert_eq!(call.allowed_in(s), allowed.contains(&s), "{call:?} in {s:?}");
            }
        }
    }

    /// Every 3.0 call is allowed in a state only where the layer's own (FMI 2.0) table allows
    /// the call the instance makes for it, so the layer's check never refuses what this one let
    /// through (its messages would name FMI 2.0 states).
    #[test]
    fn no_looser_than_the_layer() {
        use fmi2::state::Call as C2;
        let inner = [
            Inner::Instantiated,
            Inner::InitializationMode,
            Inner::StepComplete,
            Inner::StepFailed,
            Inner::Terminated,
            Inner::Error,
            Inner::EventMode,
            Inner::ContinuousTimeMode,
        ];
        let pairs = [
            (Call::EnterInitializationMode, C2::SetupExperiment),
            (Call::EnterInitializationMode, C2::EnterInitializationMode),
            (Call::ExitInitializationMode, C2::ExitInitializationMode),
            (Call::Terminate, C2::Terminate),
            (Call::GetValues, C2::GetValues),
            (Call::SetValues, C2::SetValues),
            (Call::DoStep, C2::DoStep),
            (Call::DoStep, C2::GetStatus),
            (Call::EnterEventMode, C2::EnterEventMode),
            (Call::UpdateDiscreteStates, C2::NewDiscreteStates),
            (Call::EnterContinuousTimeMode, C2::EnterContinuousTimeMode),
            (Call::CompletedIntegratorStep, C2::CompletedIntegratorStep),
            (Call::SetTime, C2::SetTime),
            (Call::SetContinuousStates, C2::SetContinuousStates),
            (Call::GetContinuous, C2::GetContinuous),
            (Call::GetNominals, C2::GetNominals),
        ];
        for s in inner {
            for (c3, c2) in pairs {
                assert!(!c3.allowed_in(State::of(s)) || c2.allowed_in(s), "{c3:?} / {c2:?} in {s:?}");
            }
        }
    }
}
