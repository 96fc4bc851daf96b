//! A generic FMI 2.0 Co-Simulation layer.
//!
//! A model implements the safe [`Model`] trait and declares its variables
//! once, as a list of [`Variable`]s with accessor functions; one line,
//! [`export_fmi2!`], then produces every C function of the FMI 2.0
//! Co-Simulation API for it, and [`description::model_description`] turns the
//! same declaration into `modelDescription.xml`, so binary and description
//! cannot drift apart.
//!
//! A model that also declares its continuous states ([`Model::continuous_states`] and the methods
//! after it) offers FMI 2.0 Model Exchange from the same binary: `export_fmi2!(ModelExchange: M)`
//! adds its functions, the instance follows the Model Exchange state machine ([`state`]: Event
//! Mode, Continuous-Time Mode) when instantiated with `fmi2ModelExchange`, and the description has
//! a `ModelExchange` element beside `CoSimulation`, the `derivative` attributes and
//! `ModelStructure/Derivatives`. Without states nothing of this appears: Co-Simulation only.
//!
//! # Layers
//!
//! The modules form layers, from the leaves up to the C boundary. A module refers
//! (`use crate::…`, paths, doc links) only to modules of lower layers, so there is no import
//! cycle; the test `tests/layering.rs` checks it against this list.
//!
//! 0. Leaves, which import nothing from the crate:
//!    - [`ctypes`]: the C types of the standard headers (`fmi2Status`, `fmi2Component`, the
//!      callback functions, …);
//!    - [`state`]: the standard's state machine;
//!    - [`variables`]: the declaration of a model's variables and their accessors;
//!    - [`finite`]: a check for non-finite numbers anywhere in a model's state;
//!    - [`panics`]: the panic hook that keeps panics inside FMI calls off the
//!      host's stderr (their message goes to the instance's logger).
//! 1. [`logging`]: logging through the importer's callback (on [`ctypes`]).
//! 2. On the logger:
//!    - [`model`]: what a model provides, and the [`Context`] it gets at every call (time,
//!      logger);
//!    - [`identity`]: how an instance or FMU state of this library is told from one of
//!      another FMU (each library tags its own).
//! 3. On the model:
//!    - [`description`]: the model description of a model, from its variable list;
//!    - [`snapshot`]: FMU states and their serialized form;
//!    - [`harness`]: drives a model in safe Rust for its own tests.
//! 4. [`instance`]: one FMU instance in safe Rust: the state machine, argument checks,
//!    value-reference dispatch, logging and FMU states.
//! 5. [`ffi`]: per FMI function, a generic `unsafe fn` that checks pointers, catches panics
//!    and hands over to the instance.
//! 6. [`export`]: the [`export_fmi2!`] macro, the `extern "C"` symbols over [`ffi`].
//!
//! This root only declares the modules and re-exports what a model needs.
//!
//! Every piece of model state lives in the instance, so any number of
//! instances, with different parameters, run side by side. The only global
//! things are per library and hold no model state: the address of a static
//! that tags this library's instances ([`identity`]) and the panic hook
//! ([`panics`]).

pub mod ctypes;
pub mod description;
pub mod export;
pub mod ffi;
pub mod finite;
pub mod harness;
pub mod identity;
pub mod instance;
pub mod logging;
pub mod model;
pub mod panics;
pub mod snapshot;
pub mod state;
pub mod variables;

pub use model::{Context, ContinuousState, Model, ModelError, ModelInfo, COPYRIGHT, LICENSE};
pub use model_description;
pub use variables::Variable;
