//! `modelDescription.xml` written with quick-xml's serde serializer, and the
//! GUID as a hash of the written content.
//!
//! The writer fills the schema mirror of the private `schema` module from the typed
//! declaration of [`crate::types`]; the reader ([`crate::read`]) builds the
//! sections that follow from the variables with the same functions, to check them.

use crate::schema::*;
use crate::types::*;
use crate::units::si_unit;
use serde::Serialize;
use sha2::{Digest, Sha256};
/// The complete `modelDescription.xml` for `md`, GUID included.
///
/// Panics only if `md` breaks the rules of [`crate::rules::check`], which is a
/// programming error of the model's declaration caught by its unit tests.
pub fn to_xml(md: &ModelDescription) -> String {
    let guid = content_guid(md);
    render(md, &guid)
}

/// The GUID: a SHA-256 of the description written without a GUID, formatted
/// as a UUID. It changes exactly when the interface (or any text in the
/// description) changes, never from one build to the next.
pub fn content_guid(md: &ModelDescription) -> String {
    let digest = Sha256::digest(render(md, "").as_bytes());
    let h: String = digest.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!("{{{}-{}-{}-{}-{}}}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32])
}

fn render(md: &ModelDescription, guid: &str) -> String {
    let problems = crate::rules::check(md);
    assert!(problems.is_empty(), "invalid model description: {problems:#?}");
    let doc = Document::from_description(md, guid);
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::with_root(&mut body, Some("fmiModelDescription"))
        .expect("static root name is valid");
    ser.indent(' ', 2);
    doc.serialize(ser).expect("serializing plain structs to a String cannot fail");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n")
}

/// Shortest text that parses back to exactly `x` (Rust's `Display` for f64).
/// Shortest text that parses back to exactly `x` (Rust's `Display` for f64).
pub(crate) fn real(x: f64) -> String {
    format!("{x}")
}

pub(crate) fn flag(b: bool) -> String {
    if b { "true" } else { "false" }.to_string()
}

impl Document {
    pub(crate) fn from_description(md: &ModelDescription, guid: &str) -> Self {
        Document {
            fmi_version: "2.0".into(),
            model_name: md.model_name.clone(),
            guid: guid.to_string(),
            description: md.description.clone(),
            author: md.author.clone(),
            version: md.version.clone(),
            copyright: md.copyright.clone(),
            license: md.license.clone(),
            generation_tool: md.generation_tool.clone(),
            variable_naming_convention: "flat".into(),
            number_of_event_indicators: 0,
            model_exchange: md.model_exchange.as_ref().map(ModelExchange::from_capabilities),
            co_simulation: CoSimulation::from_capabilities(&md.co_simulation),
            unit_definitions: UnitDefinitions::from_description(md),
            type_definitions: TypeDefinitions::from_description(md),
            log_categories: LogCategories {
                categories: md
                    .log_categories
                    .iter()
                    .map(|c| CategoryXml { name: c.name.clone(), description: c.description.clone() })
                    .collect(),
            },
            default_experiment: Experiment {
                start_time: real(md.default_experiment.start_time),
                stop_time: real(md.default_experiment.stop_time),
                step_size: real(md.default_experiment.step_size),
            },
            model_variables: ModelVariables { variables: variables_xml(md) },
            model_structure: ModelStructure::from_description(md),
        }
    }
}

impl ModelExchange {
    /// The `ModelExchange` element of an FMU with the capabilities `me`; every other flag has the
    /// layer's fixed value (no event indicators, so `fmi2CompletedIntegratorStep` is not needed).
    pub(crate) fn from_capabilities(me: &ModelExchangeCapabilities) -> Self {
        ModelExchange {
            model_identifier: me.model_identifier.clone(),
            needs_execution_tool: flag(false),
            completed_integrator_step_not_needed: flag(true),
            can_be_instantiated_only_once_per_process: flag(false),
            can_not_use_memory_management_functions: flag(true),
            can_get_and_set_fmu_state: flag(me.can_get_and_set_fmu_state),
            can_serialize_fmu_state: flag(me.can_serialize_fmu_state),
            provides_directional_derivative: flag(false),
        }
    }
}

/// The `ScalarVariable` elements of `md`, a state derivative's with its `derivative` attribute
/// (the 1-based index of its state).
fn variables_xml(md: &ModelDescription) -> Vec<ScalarVariableXml> {
    let mut variables: Vec<ScalarVariableXml> = md.variables.iter().map(variable_xml).collect();
    let real = TypeAttributes::Real { unit: None, min: None, max: None };
    for &(state, der) in md.model_exchange.iter().flat_map(|me| me.states.iter()) {
        if let (Some(si), Some(di)) =
            (md.index_of_value_reference(state, &real), md.index_of_value_reference(der, &real))
        {
            if let TypeXml::Real { derivative, .. } = &mut variables[di - 1].kind {
                *derivative = Some(si);
            }
        }
    }
    variables
}

impl CoSimulation {
    /// The `CoSimulation` element of an FMU with the capabilities `cs`; every capability the
    /// declaration does not choose has the layer's fixed value.
    pub(crate) fn from_capabilities(cs: &CoSimulationCapabilities) -> Self {
        CoSimulation {
            model_identifier: cs.model_identifier.clone(),
            needs_execution_tool: flag(false),
            can_handle_variable_communication_step_size: flag(cs.can_handle_variable_communication_step_size),
            can_interpolate_inputs: flag(false),
            max_output_derivative_order: 0,
            can_run_asynchronuously: flag(false),
            can_be_instantiated_only_once_per_process: flag(false),
            can_not_use_memory_management_functions: flag(true),
            can_get_and_set_fmu_state: flag(cs.can_get_and_set_fmu_state),
            can_serialize_fmu_state: flag(cs.can_serialize_fmu_state),
            provides_directional_derivative: flag(false),
        }
    }
}

impl UnitDefinitions {
    /// The definitions of the units the Real variables of `md` use, each once, sorted by name.
    pub(crate) fn from_description(md: &ModelDescription) -> Self {
        let mut unit_names: Vec<&'static str> = md
            .variables
            .iter()
            .filter_map(|v| match v.attributes {
                TypeAttributes::Real { unit, .. } => unit,
                _ => None,
            })
            .collect();
        unit_names.sort_unstable();
        unit_names.dedup();
        let units = unit_names
            .into_iter()
            .filter_map(si_unit)
            .map(|u| UnitXml {
                name: u.name.to_string(),
                base: BaseUnitXml {
                    kg: u.base.kg,
                    m: u.base.m,
                    s: u.base.s,
                    a: u.base.a,
                    k: u.base.k,
                    mol: u.base.mol,
                    cd: u.base.cd,
                    rad: u.base.rad,
                },
            })
            .collect();
        UnitDefinitions { units }
    }
}

impl TypeDefinitions {
    /// The enumeration types the variables of `md` declare.
    pub(crate) fn from_description(md: &ModelDescription) -> Self {
        TypeDefinitions {
            types: md
                .type_definitions()
                .into_iter()
                .map(|t| SimpleTypeXml {
                    name: t.name.to_string(),
                    description: t.description.to_string(),
                    enumeration: EnumerationXml {
                        items: t
                            .items
                            .iter()
                            .map(|i| ItemXml {
                                name: i.name.to_string(),
                                value: i.value,
                                description: i.description.to_string(),
                            })
                            .collect(),
                    },
                })
                .collect(),
        }
    }
}

impl ModelStructure {
    /// The outputs and initial unknowns of `md`, with their dependencies.
    pub(crate) fn from_description(md: &ModelDescription) -> Self {
        let outputs =
            unknowns(md, md.output_indices(), |v| v.output_dependencies.as_ref().map(|d| dependency_list(md, d)));
        let initial_unknowns = unknowns(md, md.initial_unknown_indices(), |v| {
            v.initial_dependencies.as_ref().map(|d| initial_dependency_list(md, d))
        });
        let derivatives = unknowns(md, md.derivative_indices(), |_| None);
        ModelStructure {
            outputs: Unknowns { unknowns: outputs },
            derivatives: Unknowns { unknowns: derivatives },
            initial_unknowns: Unknowns { unknowns: initial_unknowns },
        }
    }
}

/// The `Unknown` elements of the variables at the 1-based `indices`, with the dependencies
/// `dependencies` writes for each (`None`: the attribute is left out, "depends on everything").
fn unknowns(
    md: &ModelDescription,
    indices: Vec<usize>,
    dependencies: impl Fn(&ScalarVariable) -> Option<String>,
) -> Vec<UnknownXml> {
    indices
        .into_iter()
        .map(|index| UnknownXml { index, dependencies: dependencies(&md.variables[index - 1]) })
        .collect()
}

/// The ascending 1-based indices of the variables that `keep` selects, as a `dependencies` list.
fn index_list(md: &ModelDescription, keep: impl Fn(&ScalarVariable) -> bool) -> String {
    let indices: Vec<String> =
        md.variables.iter().enumerate().filter(|(_, v)| keep(v)).map(|(i, _)| (i + 1).to_string()).collect();
    indices.join(" ")
}

/// The knowns among the value references `deps` (the inputs and the continuous states of Model
/// Exchange), as a `dependencies` list.
fn dependency_list(md: &ModelDescription, deps: &[u32]) -> String {
    index_list(md, |v| md.is_output_known(v) && deps.contains(&v.value_reference))
}

/// The knowns of initialization mode an initial unknown depends on: the inputs `deps` (value
/// references) and every variable with `initial = "exact"` (FMI 2.0, section 2.2.8).
fn initial_dependency_list(md: &ModelDescription, deps: &[u32]) -> String {
    index_list(md, |v| {
        (v.causality == Causality::Input && deps.contains(&v.value_reference))
            || (v.causality != Causality::Input && v.effective_initial() == Some(Initial::Exact))
    })
}

fn variable_xml(v: &ScalarVariable) -> ScalarVariableXml {
    let kind = match (&v.attributes, &v.start) {
        (TypeAttributes::Real { unit, min, max }, start) => TypeXml::Real {
            unit: unit.map(str::to_string),
            start: match start {
                Some(StartValue::Real(x)) => Some(real(*x)),
                _ => None,
            },
            min: min.map(real),
            max: max.map(real),
            derivative: None,
        },
        (TypeAttributes::Integer { min, max }, start) => TypeXml::Integer {
            start: match start {
                Some(StartValue::Integer(x)) => Some(*x),
                _ => None,
            },
            min: *min,
            max: *max,
        },
        (TypeAttributes::Enumeration { declared_type }, start) => TypeXml::Enumeration {
            declared_type: declared_type.name.to_string(),
            start: match start {
                Some(StartValue::Integer(x)) => Some(*x),
                _ => None,
            },
        },
        (TypeAttributes::Boolean, start) => TypeXml::Boolean {
            start: match start {
                Some(StartValue::Boolean(b)) => Some(flag(*b)),
                _ => None,
            },
        },
        (TypeAttributes::String, start) => TypeXml::String {
            start: match start {
                Some(StartValue::String(s)) => Some(s.clone()),
                _ => None,
            },
        },
    };
    ScalarVariableXml {
        name: v.name.clone(),
        value_reference: v.value_reference,
        description: v.description.clone(),
        causality: v.causality.name().to_string(),
        variability: v.variability.name().to_string(),
        initial: v.initial.map(|i| i.name().to_string()),
        kind,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn real_var(
        name: &str,
        vr: u32,
        causality: Causality,
        variability: Variability,
        start: Option<f64>,
    ) -> ScalarVariable {
        ScalarVariable {
            name: name.into(),
            value_reference: vr,
            description: format!("the {name}"),
            causality,
            variability,
            initial: None,
            attributes: TypeAttributes::Real { unit: Some("m"), min: Some(0.0), max: None },
            start: start.map(StartValue::Real),
            output_dependencies: None,
            initial_dependencies: None,
        }
    }

    pub(crate) fn sample() -> ModelDescription {
        let mut out = real_var("y", 2, Causality::Output, Variability::Continuous, None);
        out.output_dependencies = Some(vec![]);
        out.initial_dependencies = Some(vec![]);
        let mut out2 = real_var("z", 3, Causality::Output, Variability::Continuous, None);
        out2.output_dependencies = Some(vec![1]);
        out2.initial_dependencies = Some(vec![1]);
        ModelDescription {
            model_name: "Sample".into(),
            description: "a sample & <test>".into(),
            author: "me".into(),
            version: "1".into(),
            copyright: "Copyright (c) the sample authors".into(),
            license: "MIT OR Apache-2.0".into(),
            generation_tool: "unit test".into(),
            co_simulation: CoSimulationCapabilities {
                model_identifier: "Sample".into(),
                can_handle_variable_communication_step_size: true,
                can_get_and_set_fmu_state: true,
                can_serialize_fmu_state: true,
            },
            model_exchange: None,
            log_categories: vec![LogCategory { name: "logAll".into(), description: "everything".into() }],
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, step_size: 1e-3 },
            variables: vec![
                real_var("p", 0, Causality::Parameter, Variability::Fixed, Some(0.1)),
                real_var("u", 1, Causality::Input, Variability::Continuous, Some(0.0)),
                out,
                out2,
            ],
        }
    }

    #[test]
    fn writes_the_expected_elements_and_attributes() {
        let xml = to_xml(&sample());
        for needle in [
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>",
            "fmiVersion=\"2.0\"",
            "description=\"a sample &amp; &lt;test&gt;\"",
            "<CoSimulation modelIdentifier=\"Sample\"",
            "canBeInstantiatedOnlyOncePerProcess=\"false\"",
            "<Unit name=\"m\">",
            "<BaseUnit m=\"1\"/>",
            "<DefaultExperiment startTime=\"0\" stopTime=\"10\" stepSize=\"0.001\"/>",
            "<Real unit=\"m\" start=\"0.1\" min=\"0\"/>",
            "<Unknown index=\"3\" dependencies=\"\"/>",
            "<Unknown index=\"4\" dependencies=\"2\"/>",
            // in initialization mode the parameter (initial exact) is a known too
            "<InitialUnknowns>\n      <Unknown index=\"3\" dependencies=\"1\"/>\n      <Unknown index=\"4\" dependencies=\"1 2\"/>",
        ] {
            assert!(xml.contains(needle), "missing {needle} in\n{xml}");
        }
    }

    const MODE_ITEMS: &[EnumerationItem] =
        &[EnumerationItem::new("slow", 0, "the slow way"), EnumerationItem::new("fast", 1, "the fast way")];
    const MODE: SimpleType = SimpleType::new("Mode", "how it runs", MODE_ITEMS);

    pub(crate) fn with_mode(start: i32) -> ModelDescription {
        let mut md = sample();
        md.variables.push(ScalarVariable {
            name: "mode".into(),
            value_reference: 4,
            description: "the mode".into(),
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: None,
            attributes: TypeAttributes::Enumeration { declared_type: MODE },
            start: Some(StartValue::Integer(start)),
            output_dependencies: None,
            initial_dependencies: None,
        });
        md
    }

    #[test]
    fn writes_copyright_license_and_enumerations() {
        let xml = to_xml(&with_mode(1));
        for needle in [
            "copyright=\"Copyright (c) the sample authors\"",
            "license=\"MIT OR Apache-2.0\"",
            "<TypeDefinitions>\n    <SimpleType name=\"Mode\" description=\"how it runs\">\n      <Enumeration>\n        <Item name=\"slow\" value=\"0\" description=\"the slow way\"/>",
            "<Item name=\"fast\" value=\"1\" description=\"the fast way\"/>",
            "<Enumeration declaredType=\"Mode\" start=\"1\"/>",
        ] {
            assert!(xml.contains(needle), "missing {needle} in\n{xml}");
        }
        // the standard's element order: UnitDefinitions, TypeDefinitions, LogCategories
        let (u, t, l) = (
            xml.find("<UnitDefinitions").unwrap(),
            xml.find("<TypeDefinitions").unwrap(),
            xml.find("<LogCategories").unwrap(),
        );
        assert!(u < t && t < l);
        assert!(!to_xml(&sample()).contains("TypeDefinitions"), "no enumeration, no section");
    }

    #[test]
    fn enumeration_rules() {
        assert!(crate::rules::check(&with_mode(0)).is_empty());
        let errors = crate::rules::check(&with_mode(2));
        assert!(errors.iter().any(|e| e.contains("start 2 is not an item of Mode (0 (slow), 1 (fast))")), "{errors:?}");
        let mut md = with_mode(0);
        let mut other = md.variables[4].clone();
        other.name = "mode2".into();
        other.value_reference = 5;
        other.attributes = TypeAttributes::Enumeration {
            declared_type: SimpleType { items: MODE_ITEMS[..1].to_vec().into(), ..MODE },
        };
        md.variables.push(other);
        let errors = crate::rules::check(&md);
        assert!(errors.iter().any(|e| e.contains("declared twice with different items")), "{errors:?}");
        const BROKEN_ITEMS: &[EnumerationItem] = &[EnumerationItem::new("a", 0, ""), EnumerationItem::new("a", 0, "")];
        const BROKEN: SimpleType = SimpleType::new("Broken", "", BROKEN_ITEMS);
        let mut md = with_mode(0);
        md.variables[4].attributes = TypeAttributes::Enumeration { declared_type: BROKEN };
        let errors = crate::rules::check(&md);
        assert!(errors.iter().any(|e| e.contains("repeats")), "{errors:?}");
    }

    #[test]
    fn guid_is_stable_and_follows_the_content() {
        let a = content_guid(&sample());
        assert_eq!(a, content_guid(&sample()));
        assert_eq!(a.len(), 38);
        let mut changed = sample();
        changed.variables[0].start = Some(StartValue::Real(0.2));
        assert_ne!(a, content_guid(&changed));
        assert!(to_xml(&sample()).contains(&format!("guid=\"{a}\"")));
    }

    #[test]
    fn reals_round_trip_through_text() {
        for x in [0.67, 8081.416666666667, 1e-9, -0.8, 70000.0, 0.1 + 0.2] {
            assert_eq!(real(x).parse::<f64>().unwrap(), x);
        }
    }

    #[test]
    fn rules_catch_broken_declarations() {
        type Breakage = Box<dyn Fn(&mut ModelDescription)>;
        let cases: Vec<(&str, Breakage)> = vec![
            ("needs a start value", Box::new(|md| md.variables[1].start = None)),
            ("must not have a start value", Box::new(|md| md.variables[2].start = Some(StartValue::Real(1.0)))),
            ("duplicate variable name", Box::new(|md| md.variables[1].name = "p".into())),
            ("duplicate value reference", Box::new(|md| md.variables[1].value_reference = 0)),
            ("outside", Box::new(|md| md.variables[0].start = Some(StartValue::Real(-1.0)))),
            ("not allowed", Box::new(|md| md.variables[0].variability = Variability::Continuous)),
            (
                "has no definition",
                Box::new(|md| {
                    md.variables[0].attributes = TypeAttributes::Real { unit: Some("furlong"), min: None, max: None }
                }),
            ),
            (
                "neither an input nor a continuous state",
                Box::new(|md| md.variables[3].output_dependencies = Some(vec![0])),
            ),
            ("which is not an input", Box::new(|md| md.variables[3].initial_dependencies = Some(vec![0]))),
            ("no description", Box::new(|md| md.variables[0].description.clear())),
        ];
        assert!(crate::rules::check(&sample()).is_empty());
        for (expected, breakit) in cases {
            let mut md = sample();
            breakit(&mut md);
            let errors = crate::rules::check(&md);
            assert!(errors.iter().any(|e| e.contains(expected)), "{expected}: got {errors:?}");
        }
    }
}
