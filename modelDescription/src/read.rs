//! Reading `modelDescription.xml` back into the typed declaration of [`crate::types`].
//!
//! quick-xml's serde deserializer fills the schema mirror of the private `schema` module, the same structs
//! the writer serializes; [`from_xml`] then converts every value, naming the variable and the
//! attribute of anything it cannot take. What the description holds besides the variables (unit
//! and type definitions, the model structure, the capabilities this crate does not let a
//! declaration choose) follows from the variables: it is rebuilt with the writer's own functions
//! and must be what the text says. A description that reads also passes [`crate::rules::check`],
//! so [`crate::to_xml`] writes it again; for one this crate wrote, byte for byte the same text.

use crate::schema::*;
use crate::types::*;
use crate::units::si_unit;
use std::borrow::Cow;
use std::str::FromStr;

/// A model description read from XML, with the GUID it carries (which [`crate::content_guid`]
/// gives again for a description this crate wrote and nobody edited).
#[derive(Clone, Debug, PartialEq)]
pub struct ReadDescription {
    pub description: ModelDescription,
    pub guid: String,
}

/// Reads `xml`, a whole `modelDescription.xml`. An `Err` says what is malformed or cannot be
/// held by [`ModelDescription`], naming the element, variable or attribute.
pub fn from_xml(xml: &str) -> Result<ReadDescription, String> {
    check_root(xml)?;
    let doc: Document =
        quick_xml::de::from_str(xml).map_err(|e| format!("modelDescription.xml does not fit the schema: {e}"))?;
    let description = description(&doc)?;
    let problems = crate::rules::check(&description);
    if !problems.is_empty() {
        return Err(format!("the model description breaks the standard's rules: {}", problems.join("; ")));
    }
    check_derived(&doc, &description)?;
    Ok(ReadDescription { description, guid: doc.guid })
}

/// The document is XML and its root element is `fmiModelDescription` (the deserializer itself
/// takes any root).
fn check_root(xml: &str) -> Result<(), String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    loop {
        match reader.read_event() {
            Err(e) => return Err(format!("modelDescription.xml is not well-formed XML: {e}")),
            Ok(Event::Start(e) | Event::Empty(e)) => {
                return match e.name().as_ref() {
                    b"fmiModelDescription" => Ok(()),
                    other => Err(format!(
                        "modelDescription.xml: the root element is <{}>, not <fmiModelDescription>",
                        String::from_utf8_lossy(other)
                    )),
                }
            }
            Ok(Event::Eof) => return Err("modelDescription.xml has no element".into()),
            Ok(_) => {}
        }
    }
}

/// `text` parsed as a `T`, or a message naming `what` it is.
fn parse<T: FromStr>(text: &str, what: &dyn Fn() -> String) -> Result<T, String> {
    text.trim().parse().map_err(|_| format!("{}: '{text}' is not a {}", what(), std::any::type_name::<T>()))
}

/// An `xs:boolean`.
fn boolean(text: &str, what: &dyn Fn() -> String) -> Result<bool, String> {
    match text.trim() {
        "true" | "1" => Ok(true),
        "false" | "0" => Ok(false),
        _ => Err(format!("{}: '{text}' is not true or false", what())),
    }
}

/// The value of an attribute enumeration (`causality`, `variability`, `initial`).
fn named<E: Copy>(
    text: &str,
    from_name: fn(&str) -> Option<E>,
    all: &[E],
    name: fn(E) -> &'static str,
    what: &dyn Fn() -> String,
) -> Result<E, String> {
    from_name(text).ok_or_else(|| {
        let known: Vec<&str> = all.iter().map(|e| name(*e)).collect();
        format!("{}: '{text}' is not one of {}", what(), known.join(", "))
    })
}

fn description(doc: &Document) -> Result<ModelDescription, String> {
    if doc.fmi_version != "2.0" {
        return Err(format!("fmiVersion is '{}': this reader reads FMI 2.0 only", doc.fmi_version));
    }
    let cs = &doc.co_simulation;
    let capability = |text: &str, name: &'static str| boolean(text, &|| format!("CoSimulation {name}"));
    let types = doc.type_definitions.types.iter().map(simple_type).collect::<Vec<_>>();
    let mut variables = doc
        .model_variables
        .variables
        .iter()
        .enumerate()
        .map(|(i, v)| variable(i + 1, v, &types))
        .collect::<Result<Vec<_>, _>>()?;
    let e = &doc.default_experiment;
    let time = |text: &str, name: &'static str| parse::<f64>(text, &|| format!("DefaultExperiment {name}"));
    let default_experiment = DefaultExperiment {
        start_time: time(&e.start_time, "startTime")?,
        stop_time: time(&e.stop_time, "stopTime")?,
        step_size: time(&e.step_size, "stepSize")?,
    };
    let model_exchange = model_exchange(doc)?;
    let states: Vec<u32> = model_exchange.iter().flat_map(|me| me.states.iter().map(|&(s, _)| s)).collect();
    for (unknown, initial) in [(&doc.model_structure.outputs, false), (&doc.model_structure.initial_unknowns, true)] {
        for u in &unknown.unknowns {
            dependencies(u, initial, &states, &mut variables)?;
        }
    }
    Ok(ModelDescription {
        model_name: doc.model_name.clone(),
        description: doc.description.clone(),
        author: doc.author.clone(),
        version: doc.version.clone(),
        copyright: doc.copyright.clone(),
        license: doc.license.clone(),
        generation_tool: doc.generation_tool.clone(),
        co_simulation: CoSimulationCapabilities {
            model_identifier: cs.model_identifier.clone(),
            can_handle_variable_communication_step_size: capability(
                &cs.can_handle_variable_communication_step_size,
                "canHandleVariableCommunicationStepSize",
            )?,
            can_get_and_set_fmu_state: capability(&cs.can_get_and_set_fmu_state, "canGetAndSetFMUstate")?,
            can_serialize_fmu_state: capability(&cs.can_serialize_fmu_state, "canSerializeFMUstate")?,
        },
        model_exchange,
        log_categories: doc
            .log_categories
            .categories
            .iter()
            .map(|c| LogCategory { name: c.name.clone(), description: c.description.clone() })
            .collect(),
        default_experiment,
        variables,
    })
}

fn simple_type(t: &SimpleTypeXml) -> SimpleType {
    let items = t
        .enumeration
        .items
        .iter()
        .map(|i| EnumerationItem {
            name: Cow::Owned(i.name.clone()),
            value: i.value,
            description: Cow::Owned(i.description.clone()),
        })
        .collect::<Vec<_>>();
    SimpleType {
        name: Cow::Owned(t.name.clone()),
        description: Cow::Owned(t.description.clone()),
        items: Cow::Owned(items),
    }
}

/// The `ModelExchange` element and the continuous states (the `derivative` attributes, in the order
/// of `ModelStructure/Derivatives`), if the FMU offers Model Exchange.
fn model_exchange(doc: &Document) -> Result<Option<ModelExchangeCapabilities>, String> {
    let Some(me) = &doc.model_exchange else {
        if !doc.model_structure.derivatives.unknowns.is_empty() {
            return Err("ModelStructure has Derivatives but there is no ModelExchange element".into());
        }
        return Ok(None);
    };
    let capability = |text: &str, name: &'static str| boolean(text, &|| format!("ModelExchange {name}"));
    let variables = &doc.model_variables.variables;
    let states = doc
        .model_structure
        .derivatives
        .unknowns
        .iter()
        .map(|u| {
            let der = variables
                .get(u.index.wrapping_sub(1))
                .ok_or_else(|| format!("ModelStructure/Derivatives: index {} is not a variable", u.index))?;
            let state = match &der.kind {
                TypeXml::Real { derivative: Some(s), .. } => variables.get(s.wrapping_sub(1)),
                _ => None,
            }
            .ok_or_else(|| format!("the derivative '{}' names no state (attribute derivative)", der.name))?;
            Ok((state.value_reference, der.value_reference))
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(Some(ModelExchangeCapabilities {
        model_identifier: me.model_identifier.clone(),
        can_get_and_set_fmu_state: capability(&me.can_get_and_set_fmu_state, "canGetAndSetFMUstate")?,
        can_serialize_fmu_state: capability(&me.can_serialize_fmu_state, "canSerializeFMUstate")?,
        states,
    }))
}

/// The `index`-th (1-based) `ScalarVariable` `v`; `types` are the `TypeDefinitions`.
fn variable(index: usize, v: &ScalarVariableXml, types: &[SimpleType]) -> Result<ScalarVariable, String> {
    let at = |attribute: &str| format!("ScalarVariable {index} '{}', {attribute}", v.name);
    let real = |text: &Option<String>, attribute: &str| {
        text.as_deref().map(|t| parse::<f64>(t, &|| at(attribute))).transpose()
    };
    let (attributes, start) = match &v.kind {
        TypeXml::Real { unit, start, min, max, .. } => {
            let unit = match unit {
                None => None,
                Some(name) => Some(
                    si_unit(name)
                        .map(|u| u.name)
                        .ok_or_else(|| format!("{}: unit '{name}' has no definition", at("Real")))?,
                ),
            };
            let attributes = TypeAttributes::Real { unit, min: real(min, "min")?, max: real(max, "max")? };
            (attributes, real(start, "start")?.map(StartValue::Real))
        }
        TypeXml::Integer { start, min, max } => {
            (TypeAttributes::Integer { min: *min, max: *max }, start.map(StartValue::Integer))
        }
        TypeXml::Boolean { start } => {
            let start = start.as_deref().map(|t| boolean(t, &|| at("start"))).transpose()?;
            (TypeAttributes::Boolean, start.map(StartValue::Boolean))
        }
        TypeXml::Enumeration { declared_type, start } => {
            let t = types.iter().find(|t| t.name == declared_type.as_str()).ok_or_else(|| {
                format!("{}: declaredType '{declared_type}' is not in TypeDefinitions", at("Enumeration"))
            })?;
            (TypeAttributes::Enumeration { declared_type: t.clone() }, start.map(StartValue::Integer))
        }
        TypeXml::String { start } => (TypeAttributes::String, start.clone().map(StartValue::String)),
    };
    Ok(ScalarVariable {
        name: v.name.clone(),
        value_reference: v.value_reference,
        description: v.description.clone(),
        causality: named(&v.causality, Causality::from_name, Causality::ALL, Causality::name, &|| at("causality"))?,
        variability: named(&v.variability, Variability::from_name, Variability::ALL, Variability::name, &|| {
            at("variability")
        })?,
        initial: v
            .initial
            .as_deref()
            .map(|t| named(t, Initial::from_name, Initial::ALL, Initial::name, &|| at("initial")))
            .transpose()?,
        attributes,
        start,
        output_dependencies: None,
        initial_dependencies: None,
    })
}

/// Records the dependencies of the unknown `u` (of `Outputs`, or of `InitialUnknowns` when
/// `initial`) on its variable, as the value references of the inputs among them and, for an
/// output, of the continuous `states` (the knowns of initialization mode besides the inputs follow
/// from the variables).
fn dependencies(u: &UnknownXml, initial: bool, states: &[u32], variables: &mut [ScalarVariable]) -> Result<(), String> {
    let section = if initial { "InitialUnknowns" } else { "Outputs" };
    let what = || format!("ModelStructure {section}, Unknown index {}", u.index);
    let in_range = |index: usize| (1..=variables.len()).contains(&index);
    if !in_range(u.index) {
        return Err(format!("{}: there are {} variables", what(), variables.len()));
    }
    let deps = match &u.dependencies {
        None => None,
        Some(text) => {
            let mut vrs = Vec::new();
            for index in text.split_whitespace().map(|i| parse::<usize>(i, &|| format!("{}, dependencies", what()))) {
                let index = index?;
                if !in_range(index) {
                    return Err(format!("{}: dependency {index} is not a variable's index", what()));
                }
                let v = &variables[index - 1];
                if v.causality == Causality::Input || (!initial && states.contains(&v.value_reference)) {
                    vrs.push(v.value_reference);
                } else if !initial {
                    return Err(format!(
                        "{}: dependency {index} ('{}') is neither an input nor a continuous state",
                        what(),
                        v.name
                    ));
                }
            }
            Some(vrs)
        }
    };
    let v = &mut variables[u.index - 1];
    if initial {
        v.initial_dependencies = deps;
    } else {
        v.output_dependencies = deps;
    }
    Ok(())
}

/// The sections that follow from the variables are what the text says: the writer's fixed
/// attributes and capabilities, the unit and type definitions, the model structure.
fn check_derived(doc: &Document, md: &ModelDescription) -> Result<(), String> {
    let expected = Document::from_description(md, &doc.guid);
    let sections: [(&str, bool); 7] = [
        ("ModelExchange", expected.model_exchange == doc.model_exchange),
        ("variableNamingConvention", expected.variable_naming_convention == doc.variable_naming_convention),
        ("numberOfEventIndicators", expected.number_of_event_indicators == doc.number_of_event_indicators),
        ("CoSimulation", expected.co_simulation == doc.co_simulation),
        ("UnitDefinitions", expected.unit_definitions == doc.unit_definitions),
        ("TypeDefinitions", expected.type_definitions == doc.type_definitions),
        ("ModelStructure", expected.model_structure == doc.model_structure),
    ];
    match sections.iter().find(|(_, same)| !same) {
        None => Ok(()),
        Some((name, _)) => Err(format!(
            "modelDescription.xml: {name} is not what this crate writes for these variables (an FMU with other \
             capabilities, units, types or dependencies than its variables give)"
        )),
    }
}

/// Writes `md`, reads the text back and writes what was read: `Err` unless the reader takes the
/// text and the second text is the first, byte for byte (with the first line that differs).
pub fn check_round_trip(md: &ModelDescription) -> Result<(), String> {
    let xml = crate::to_xml(md);
    let read = from_xml(&xml)?;
    if read.guid != crate::content_guid(md) {
        return Err(format!("the GUID read, {}, is not the one written", read.guid));
    }
    let again = crate::to_xml(&read.description);
    match xml.lines().zip(again.lines()).position(|(a, b)| a != b) {
        None if xml == again => Ok(()),
        None => Err("the text written again differs in length".into()),
        Some(i) => Err(format!(
            "line {} written again differs:\n  {}\n  {}",
            i + 1,
            xml.lines().nth(i).unwrap_or_default(),
            again.lines().nth(i).unwrap_or_default()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::xml::tests::{sample, with_mode};

    #[test]
    fn what_is_written_reads_back_and_writes_the_same_bytes() {
        for md in [sample(), with_mode(1)] {
            assert_eq!(check_round_trip(&md), Ok(()));
            let read = from_xml(&crate::to_xml(&md)).unwrap();
            assert_eq!(read.description.variables.len(), md.variables.len());
            assert_eq!(read.description.variables[3].output_dependencies, Some(vec![1]));
            assert_eq!(read.description.variables[3].initial_dependencies, Some(vec![1]));
        }
    }

    #[test]
    fn malformed_input_is_refused_with_a_message_naming_what() {
        let xml = crate::to_xml(&with_mode(1));
        let cases: &[(&str, &str, &str)] = &[
            ("<fmiModelDescription", "<fmiModelDescription <", "attribute key must be directly followed by"),
            ("</ModelVariables>", "</ModelVariable>", "expected `</ModelVariables>`"),
            ("<fmiModelDescription", "<fmuDescription", "root element is <fmuDescription>"),
            ("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\"", "FMI 2.0 only"),
            (" guid=", " gooid=", "guid"),
            ("valueReference=\"1\"", "valueReference=\"one\"", "does not fit the schema"),
            ("causality=\"input\"", "causality=\"inlet\"", "ScalarVariable 2 'u', causality: 'inlet' is not one of"),
            ("start=\"0.1\"", "start=\"zero point one\"", "ScalarVariable 1 'p', start: 'zero point one' is not a f64"),
            ("unit=\"m\" start=\"0.1\"", "unit=\"furlong\" start=\"0.1\"", "unit 'furlong' has no definition"),
            ("declaredType=\"Mode\"", "declaredType=\"Speed\"", "declaredType 'Speed' is not in TypeDefinitions"),
            ("<Unknown index=\"4\" dependencies=\"2\"/>", "<Unknown index=\"4\" dependencies=\"9\"/>", "dependency 9"),
            (
                "<Unknown index=\"4\" dependencies=\"2\"/>",
                "<Unknown index=\"4\" dependencies=\"1\"/>",
                "('p') is neither an input nor a continuous state",
            ),
            ("name=\"u\"", "name=\"p\"", "duplicate variable name"),
            ("canInterpolateInputs=\"false\"", "canInterpolateInputs=\"true\"", "CoSimulation is not what"),
            ("<BaseUnit m=\"1\"/>", "<BaseUnit s=\"1\"/>", "UnitDefinitions is not what"),
            ("stepSize=\"0.001\"", "stepSize=\"fast\"", "DefaultExperiment stepSize: 'fast'"),
        ];
        for (from, to, expected) in cases {
            assert!(xml.contains(from), "{from}");
            let broken = xml.replacen(from, to, 1);
            match from_xml(&broken) {
                Ok(_) => panic!("{to}: read without complaint"),
                Err(e) => assert!(e.contains(expected), "{to}: expected '{expected}' in: {e}"),
            }
        }
        assert!(from_xml("").unwrap_err().contains("no element"));
    }
}
