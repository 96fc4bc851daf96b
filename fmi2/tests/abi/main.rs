//! The layer's C ABI and generic entry points, exercised the way an importer does, in one test
//! binary (one link of the layer and its toy models instead of one per file; the tests of every
//! module run in parallel, each with its own instances and log collector).

mod common;

mod arguments;
mod call_sequence;
mod description;
mod fmu_state;
mod identity;
mod lag;
mod logging;
mod model_api;
mod model_exchange;
mod tunable;
