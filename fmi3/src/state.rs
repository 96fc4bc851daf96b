//! The FMI 3.0 Co-Simulation state machine (standard, section 4.2), without Event Mode,
//! Configuration Mode or intermediate updates (`hasEventMode`, `providesIntermediateUpdate` are
//! false; there are no structural parameters).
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
            // Model Exchange states of the FMI 2.0 layer: a 3.0 instance (Co-Simulation) never
            // reaches them (an FMU state in one of them is refused by a Co-Simulation instance).
            Inner::EventMode | Inner::ContinuousTimeMode => State::Error,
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
}

impl Call {
    /// Whether the standard allows this call in `state` (for an FMU without Event Mode and
    /// Configuration Mode). `fmi3SetDebugLogging`, `fmi3Reset`, `fmi3FreeInstance` and the FMU
    /// state functions are allowed in every state.
    pub fn allowed_in(self, state: State) -> bool {
        use State::*;
        match self {
            Call::EnterInitializationMode => state == Instantiated,
            Call::ExitInitializationMode => state == InitializationMode,
            Call::Terminate => matches!(state, StepMode | StepDiscarded),
            Call::GetValues => state != Instantiated,
            Call::SetValues => matches!(state, Instantiated | InitializationMode | StepMode),
            Call::DoStep => state == StepMode,
        }
    }

    /// What the importer may do instead, for the message of a refused call.
    pub fn hint(self, state: State) -> &'static str {
        match (self, state) {
            (Call::DoStep, State::StepDiscarded) => {
                "the previous step was discarded: set an earlier FMU state (fmi3SetFMUState), or terminate or reset"
            }
            (Call::DoStep, State::InitializationMode) => "call fmi3ExitInitializationMode first",
            (Call::DoStep | Call::ExitInitializationMode | Call::GetValues, State::Instantiated) => {
                "call fmi3EnterInitializationMode first"
            }
            (_, State::Terminated) => "the instance is terminated: fmi3Reset or fmi3FreeInstance",
            (_, State::Error) => "the instance is in the error state: fmi3Reset or fmi3SetFMUState recover it",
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
        let all = [Instantiated, InitializationMode, StepMode, StepDiscarded, Terminated, Error];
        let table: &[(Call, &[State])] = &[
            (Call::EnterInitializationMode, &[Instantiated]),
            (Call::ExitInitializationMode, &[InitializationMode]),
            (Call::Terminate, &[StepMode, StepDiscarded]),
            (Call::GetValues, &[InitializationMode, StepMode, StepDiscarded, Terminated, Error]),
            (Call::SetValues, &[Instantiated, InitializationMode, StepMode]),
            (Call::DoStep, &[StepMode]),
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
        ];
        for s in inner {
            for (c3, c2) in pairs {
                assert!(!c3.allowed_in(State::of(s)) || c2.allowed_in(s), "{c3:?} / {c2:?} in {s:?}");
            }
        }
    }
}
