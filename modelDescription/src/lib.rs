//! The FMI 2.0 model description as typed Rust data.
//!
//! A model declares its variables once (in the FMI layer, next to the code
//! that reads and writes them); this crate turns that declaration into the
//! `modelDescription.xml` that importers read, and reads such a file back
//! into the same types (for the tools that take a description out of a
//! built FMU). It knows nothing of C, of shared libraries or of any
//! particular model.
//!
//! - [`types`]: the declaration: variables, capabilities, default experiment.
//! - [`units`]: SI unit definitions for the unit names the models use.
//! - [`rules`]: the standard's consistency rules (causality, variability,
//!   initial, start values), checked before anything is written.
//! - `schema` (private): the XML schema as serde structs, shared by the writer and the reader.
//! - [`xml`]: serialization with quick-xml and serde, and the content GUID.
//! - [`read`]: parsing `modelDescription.xml` back, with errors that name what is malformed.
//! - [`fmi3`]: the FMI 3.0 `modelDescription.xml` of the same declaration (written only).

pub mod fmi3;
pub mod read;
pub mod rules;
mod schema;
pub mod types;
pub mod units;
pub mod xml;

pub use read::{check_round_trip, from_xml, ReadDescription};
pub use types::*;
pub use units::{si_unit, BaseUnit, Unit};
pub use xml::{content_guid, to_xml};
