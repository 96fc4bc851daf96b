//! The model description, taken from the built library and read back with the reader of the
//! `model-description` crate, as the text the documentation and the SSP files show.

use model_description::{ReadDescription, StartValue, TypeAttributes};
use std::os::raw::c_char;
use std::path::Path;
/// What the documentation and the archive need from a description.
pub struct Description {
    pub model_name: String,
    pub model_identifier: String,
    pub description: String,
    pub guid: String,
    /// Whether the model offers Model Exchange besides Co-Simulation.
    pub model_exchange: bool,
    pub generation_tool: String,
    pub default_experiment: Vec<(String, String)>,
    pub variables: Vec<Variable>,
}

impl Description {
    /// The variable called `name`, if the model has one.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

#[derive(Clone)]
pub struct Variable {
    pub name: String,
    pub causality: String,
    pub variability: String,
    pub description: String,
    pub type_name: String,
    pub unit: String,
    pub start: String,
    pub min: String,
    pub max: String,
}

type DescribeFn = unsafe extern "C" fn(*mut c_char, usize) -> usize;

/// Loads `lib` and asks it for its `modelDescription.xml`.
pub fn from_library(lib: &Path) -> Result<String, String> {
    from_library_symbol(lib, "fmi2rsModelDescription")
}

/// Loads `lib` and asks it for its FMI 3.0 `modelDescription.xml` (`fmi3rsModelDescription`,
/// exported by `fmi3::export_fmi3!`).
pub fn fmi3_from_library(lib: &Path) -> Result<String, String> {
    from_library_symbol(lib, "fmi3rsModelDescription")
}

fn from_library_symbol(lib: &Path, symbol: &str) -> Result<String, String> {
    // SAFETY: loading our own FMU library runs no initialisers with side
    // effects; the symbol has the signature the fmi2 layer exports.
    unsafe {
        let library = libloading::Library::new(lib).map_err(|e| format!("cannot load {}: {e}", lib.display()))?;
        let describe: libloading::Symbol<DescribeFn> = library
            .get(format!("{symbol}\0").as_bytes())
            .map_err(|e| format!("{} exports no {symbol}: {e}", lib.display()))?;
        let len = describe(std::ptr::null_mut(), 0);
        if len == 0 {
            return Err(format!("{} returned an empty model description", lib.display()));
        }
        let mut buf = vec![0u8; len + 1];
        describe(buf.as_mut_ptr() as *mut c_char, buf.len());
        buf.truncate(len);
        String::from_utf8(buf).map_err(|e| format!("model description is not UTF-8: {e}"))
    }
}

/// Reads the parts of `xml` the packaging needs.
pub fn parse(xml: &str) -> Result<Description, String> {
    let ReadDescription { description: md, guid } = model_description::from_xml(xml)?;
    let e = md.default_experiment;
    Ok(Description {
        model_name: md.model_name,
        model_identifier: md.co_simulation.model_identifier,
        description: md.description,
        guid,
        model_exchange: md.model_exchange.is_some(),
        generation_tool: md.generation_tool,
        default_experiment: [("startTime", e.start_time), ("stopTime", e.stop_time), ("stepSize", e.step_size)]
            .into_iter()
            .map(|(name, x)| (name.to_string(), real(x)))
            .collect(),
        variables: md.variables.into_iter().map(variable).collect(),
    })
}

/// The text of `v`'s attributes, as `modelDescription.xml` writes them (empty where it has none).
///
/// An Enumeration variable shows no type and no start: the documentation and the SSP files have
/// always been made so, and this keeps them byte for byte as they were (showing the type and
/// the start value there is a change of its own).
fn variable(v: model_description::ScalarVariable) -> Variable {
    let number = |x: Option<String>| x.unwrap_or_default();
    let (type_name, unit, min, max) = match &v.attributes {
        TypeAttributes::Real { unit, min, max } => {
            ("Real", unit.unwrap_or_default(), number(min.map(real)), number(max.map(real)))
        }
        TypeAttributes::Integer { min, max } => {
            ("Integer", "", number(min.map(|x| x.to_string())), number(max.map(|x| x.to_string())))
        }
        TypeAttributes::Boolean => ("Boolean", "", String::new(), String::new()),
        TypeAttributes::String => ("String", "", String::new(), String::new()),
        TypeAttributes::Enumeration { .. } => ("", "", String::new(), String::new()),
    };
    let start = match (&v.attributes, v.start) {
        (TypeAttributes::Enumeration { .. }, _) | (_, None) => String::new(),
        (_, Some(StartValue::Real(x))) => real(x),
        (_, Some(StartValue::Integer(x))) => x.to_string(),
        (_, Some(StartValue::Boolean(b))) => b.to_string(),
        (_, Some(StartValue::String(s))) => s,
    };
    Variable {
        name: v.name,
        causality: v.causality.name().to_string(),
        variability: v.variability.name().to_string(),
        description: v.description,
        type_name: type_name.to_string(),
        unit: unit.to_string(),
        start,
        min,
        max,
    }
}

/// A Real as `modelDescription.xml` writes it: the shortest text that reads back to `x`.
fn real(x: f64) -> String {
    format!("{x}")
}
