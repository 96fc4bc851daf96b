//! The model description, taken from the built library and read back.

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::os::raw::c_char;
use std::path::Path;

/// What the documentation and the archive need from a description.
pub struct Description {
    pub model_name: String,
    pub model_identifier: String,
    pub description: String,
    pub guid: String,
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
    // SAFETY: loading our own FMU library runs no initialisers with side
    // effects; the symbol has the signature the fmi2 layer exports.
    unsafe {
        let library = libloading::Library::new(lib).map_err(|e| format!("cannot load {}: {e}", lib.display()))?;
        let describe: libloading::Symbol<DescribeFn> = library
            .get(b"fmi2rsModelDescription\0")
            .map_err(|e| format!("{} exports no fmi2rsModelDescription: {e}", lib.display()))?;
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

fn attr(e: &BytesStart, name: &str) -> Result<String, String> {
    match e.try_get_attribute(name).map_err(|e| e.to_string())? {
        Some(a) => a.unescape_value().map(|v| v.into_owned()).map_err(|e| e.to_string()),
        None => Ok(String::new()),
    }
}

/// Reads the parts of `xml` the packaging needs.
pub fn parse(xml: &str) -> Result<Description, String> {
    let mut reader = Reader::from_str(xml);
    let mut md = Description {
        model_name: String::new(),
        model_identifier: String::new(),
        description: String::new(),
        guid: String::new(),
        generation_tool: String::new(),
        default_experiment: Vec::new(),
        variables: Vec::new(),
    };
    loop {
        let event = reader.read_event().map_err(|e| format!("model description XML: {e}"))?;
        let e = match &event {
            Event::Start(e) | Event::Empty(e) => e,
            Event::Eof => break,
            _ => continue,
        };
        match e.name().as_ref() {
            b"fmiModelDescription" => {
                md.model_name = attr(e, "modelName")?;
                md.description = attr(e, "description")?;
                md.guid = attr(e, "guid")?;
                md.generation_tool = attr(e, "generationTool")?;
            }
            b"CoSimulation" => md.model_identifier = attr(e, "modelIdentifier")?,
            b"DefaultExperiment" => {
                for a in ["startTime", "stopTime", "stepSize"] {
                    md.default_experiment.push((a.to_string(), attr(e, a)?));
                }
            }
            b"ScalarVariable" => md.variables.push(Variable {
                name: attr(e, "name")?,
                causality: attr(e, "causality")?,
                variability: attr(e, "variability")?,
                description: attr(e, "description")?,
                type_name: String::new(),
                unit: String::new(),
                start: String::new(),
                min: String::new(),
                max: String::new(),
            }),
            kind @ (b"Real" | b"Integer" | b"Boolean" | b"String") => {
                if let Some(v) = md.variables.last_mut() {
                    v.type_name = String::from_utf8_lossy(kind).into_owned();
                    v.unit = attr(e, "unit")?;
                    v.start = attr(e, "start")?;
                    v.min = attr(e, "min")?;
                    v.max = attr(e, "max")?;
                }
            }
            _ => {}
        }
    }
    if md.model_identifier.is_empty() {
        return Err("model description has no CoSimulation modelIdentifier".into());
    }
    Ok(md)
}
