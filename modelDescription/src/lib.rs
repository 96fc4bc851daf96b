//! The FMI 2.0 model description as typed Rust data.
//!
//! A model declares its variables once (in the FMI layer, next to the code
//! that reads and writes them); this crate turns that declaration into the
//! `modelDescription.xml` that importers read. It knows nothing of C, of
//! shared libraries or of any particular model.
//!
//! - [`types`]: the declaration: variables, capabilities, default experiment.
//! - [`units`]: SI unit definitions for the unit names the models use.
//! - [`rules`]: the standard's consistency rules (causality, variability,
//!   initial, start values), checked before anything is written.
//! - [`xml`]: serialization with quick-xml and serde, and the content GUID.

pub mod rules;
pub mod types;
pub mod units;
pub mod xml;

pub use types::*;
pub use units::{si_unit, BaseUnit, Unit};
pub use xml::{content_guid, to_xml};
