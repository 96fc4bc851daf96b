//! A generic FMI 3.0 layer, Co-Simulation and (for a model that declares continuous states)
//! Model Exchange, beside the `fmi2` one and on top of it.
//!
//! A model written for `fmi2` (its safe [`fmi2::Model`] and its one declaration of variables)
//! gets the FMI 3.0 C API from one more line, [`export_fmi3!`], in the same shared library as
//! `fmi2::export_fmi2!`; [`description::written`] turns the same declaration into the 3.0
//! `modelDescription.xml` (`model_description::fmi3`).
//!
//! What is version-agnostic is `fmi2`'s and is used as it is: the model trait, the variables and
//! their accessors, the instance with its values, range and finiteness checks, the run, the
//! logger (which reaches the importer through `fmi3LogMessageCallback` for a 3.0 instance), FMU
//! states and their serialized form, the identity checks and the panic hook. An instance of this
//! API is an `fmi2::instance::Instance` made with `Api::Fmi3`: its messages name the 3.0
//! functions, and its tag differs from a 2.0 instance's, so neither API accepts the other's
//! instances or FMU states. The serialized form is the same (a state serialized through one API
//! deserializes through the other: one model, one engine).
//!
//! What is 3.0's is here:
//!
//! 0. [`ctypes`], [`state`]: the C types of `fmi3PlatformTypes.h`/`fmi3FunctionTypes.h`; the 3.0
//!    Co-Simulation state machine without Event Mode (Instantiated, InitializationMode,
//!    StepMode, StepDiscarded, Terminated) and the Model Exchange one (Instantiated,
//!    InitializationMode, EventMode, ContinuousTimeMode, Terminated), read off the layer's state.
//! 1. [`description`]: the 3.0 model description and instantiation token of a model.
//! 2. [`instance`]: the 3.0 call sequence and argument checks (3.0 types of the value references,
//!    `time`, what may be set when) in front of the layer's instance.
//! 3. [`ffi`]: per function of `fmi3Functions.h`, a generic `unsafe fn`: pointers, panics,
//!    the instance.
//! 4. [`export`]: the [`export_fmi3!`] macro, every symbol of `fmi3Functions.h`.
//!
//! Model Exchange reuses the layer's own (FMI 2.0) Model Exchange machinery, as Co-Simulation
//! does its step: the instance is made with `model_exchange` set, and its continuous states,
//! derivatives, nominals and time go through the same methods, behind the 3.0 state machine and
//! argument checks. There are no event indicators, time events or discrete states:
//! `fmi3UpdateDiscreteStates` asks for nothing.
//!
//! Declared and not provided (`fmi3Error` or NULL, with the reason logged): Model Exchange for a
//! model without continuous states, Scheduled Execution, Event Mode in Co-Simulation, early
//! return and intermediate update, Configuration Mode,
//! clocks, directional and adjoint derivatives, output derivatives, per-element dependencies, and
//! the variable types no variable of the layer has (`Float32`, the 8-, 16-bit and unsigned
//! integers, `Binary`).

pub mod ctypes;
pub mod description;
pub mod export;
pub mod ffi;
pub mod instance;
pub mod state;
