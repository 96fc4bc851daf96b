//! The FMI 3.0 `modelDescription.xml` of the same typed declaration ([`crate::types`]) the FMI 2.0
//! one is written from.
//!
//! The mapping, one to one: a `Real` variable is a `Float64`, an `Integer` an `Int32`, a
//! `Boolean` and a `String` keep their names (the String's start value is a `Start` element), an
//! `Enumeration` names its `EnumerationType` of `TypeDefinitions`. Value references, names,
//! descriptions, causality, variability, initial, units and ranges are those of 2.0. FMI 3.0
//! requires exactly one independent variable: `time` (unit `s`), with the value reference one
//! past the last of the declared variables ([`time_value_reference`]). `ModelStructure` lists an
//! `Output` per output and an `InitialUnknown` per initial unknown, as 2.0 does, but 3.0 names
//! variables and dependencies by value reference (2.0 by 1-based index).
//!
//! A description with Model Exchange capabilities (`model_exchange`, the continuous states and
//! their derivatives) gets, as 2.0 does, a `ModelExchange` element beside `CoSimulation` (same
//! `modelIdentifier`, no directional or adjoint derivatives, no `fmi3CompletedIntegratorStep`
//! needed), the `derivative` attribute on each state derivative (the state's value reference),
//! a `ContinuousStateDerivative` per state in the order of the state vector (no `dependencies`:
//! on every known), and among the `InitialUnknown`s the states and derivatives with initial
//! approx or calculated (FMI 3.0, section 2.4.8). 3.0 has one `Output` list for both interfaces;
//! it keeps the Co-Simulation dependencies of 2.0 (inputs only), as the 2.0 description's
//! `Outputs` do: under Model Exchange the outputs also depend on the continuous states, which the
//! list does not name (listing them would change what a Co-Simulation importer reads).
//!
//! The instantiation token is the 2.0 GUID ([`crate::content_guid`]): both files are written from
//! the one declaration, so the token changes exactly when the interface does.
//!
//! The writer is plain text (no serde schema): the 3.0 file is written only, never read back by
//! this crate (importers such as fmpy read and validate it against the standard's schema).

use crate::types::*;
use crate::units::si_unit;
use crate::xml::{flag, real};
use std::fmt::Write;

/// The value reference of the independent variable `time` of the 3.0 description of `md`: one
/// past the largest value reference of its variables.
pub fn time_value_reference(md: &ModelDescription) -> u32 {
    md.variables.iter().map(|v| v.value_reference + 1).max().unwrap_or(0)
}

/// Text with the five XML special characters and the line breaks and tabs escaped, for an
/// attribute value.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// The complete FMI 3.0 `modelDescription.xml` of `md`, with `instantiation_token` (this layer:
/// the 2.0 GUID, [`crate::content_guid`]).
///
/// Panics only if `md` breaks the rules of [`crate::rules::check`], as [`crate::to_xml`] does.
pub fn to_xml(md: &ModelDescription, instantiation_token: &str) -> String {
    let problems = crate::rules::check(md);
    assert!(problems.is_empty(), "invalid model description: {problems:#?}");
    let mut x = String::new();
    // `write!` into a String cannot fail.
    let _ = writeln!(x, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    let _ = writeln!(
        x,
        "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"{}\" instantiationToken=\"{}\" description=\"{}\" \
         author=\"{}\" version=\"{}\" copyright=\"{}\" license=\"{}\" generationTool=\"{}\" \
         variableNamingConvention=\"flat\">",
        esc(&md.model_name),
        esc(instantiation_token),
        esc(&md.description),
        esc(&md.author),
        esc(&md.version),
        esc(&md.copyright),
        esc(&md.license),
        esc(&md.generation_tool)
    );
    if let Some(me) = &md.model_exchange {
        let _ = writeln!(
            x,
            "  <ModelExchange modelIdentifier=\"{}\" needsExecutionTool=\"false\" \
             canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"{}\" canSerializeFMUState=\"{}\" \
             providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\" \
             providesPerElementDependencies=\"false\" needsCompletedIntegratorStep=\"false\" \
             providesEvaluateDiscreteStates=\"false\"/>",
            esc(&me.model_identifier),
            flag(me.can_get_and_set_fmu_state),
            flag(me.can_serialize_fmu_state)
        );
    }
    let cs = &md.co_simulation;
    let _ = writeln!(
        x,
        "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" \
         canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"{}\" canSerializeFMUState=\"{}\" \
         providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\" \
         providesPerElementDependencies=\"false\" canHandleVariableCommunicationStepSize=\"{}\" \
         maxOutputDerivativeOrder=\"0\" providesIntermediateUpdate=\"false\" mightReturnEarlyFromDoStep=\"false\" \
         canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\" \
         providesEvaluateDiscreteStates=\"false\"/>",
        esc(&cs.model_identifier),
        flag(cs.can_get_and_set_fmu_state),
        flag(cs.can_serialize_fmu_state),
        flag(cs.can_handle_variable_communication_step_size)
    );
    unit_definitions(&mut x, md);
    type_definitions(&mut x, md);
    if !md.log_categories.is_empty() {
        let _ = writeln!(x, "  <LogCategories>");
        for c in &md.log_categories {
            let _ = writeln!(x, "    <Category name=\"{}\" description=\"{}\"/>", esc(&c.name), esc(&c.description));
        }
        let _ = writeln!(x, "  </LogCategories>");
    }
    let e = md.default_experiment;
    let _ = writeln!(
        x,
        "  <DefaultExperiment startTime=\"{}\" stopTime=\"{}\" stepSize=\"{}\"/>",
        real(e.start_time),
        real(e.stop_time),
        real(e.step_size)
    );
    let _ = writeln!(x, "  <ModelVariables>");
    let _ = writeln!(
        x,
        "    <Float64 name=\"time\" valueReference=\"{}\" description=\"Simulation time\" causality=\"independent\" \
         variability=\"continuous\" unit=\"s\"/>",
        time_value_reference(md)
    );
    for v in &md.variables {
        variable(&mut x, v, state_of(md, v.value_reference));
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    for i in md.output_indices() {
        let v = &md.variables[i - 1];
        unknown(&mut x, "Output", v, v.output_dependencies.as_ref().map(|d| knowns_among(md, d)));
    }
    for i in md.derivative_indices() {
        unknown(&mut x, "ContinuousStateDerivative", &md.variables[i - 1], None);
    }
    // With Model Exchange the continuous states and their derivatives of initial approx or
    // calculated are initial unknowns too, as in 2.0.
    for i in md.initial_unknown_indices() {
        let v = &md.variables[i - 1];
        unknown(&mut x, "InitialUnknown", v, v.initial_dependencies.as_ref().map(|d| initial_knowns(md, d)));
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// The units the Float64 variables use (and `s`, the unit of `time`), each once, sorted by name.
fn unit_definitions(x: &mut String, md: &ModelDescription) {
    let mut names: Vec<&'static str> = md
        .variables
        .iter()
        .filter_map(|v| match v.attributes {
            TypeAttributes::Real { unit, .. } => unit,
            _ => None,
        })
        .chain(["s"])
        .collect();
    names.sort_unstable();
    names.dedup();
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in names.into_iter().filter_map(si_unit) {
        let b = u.base;
        let mut base = String::new();
        for (name, exponent) in
            [("kg", b.kg), ("m", b.m), ("s", b.s), ("A", b.a), ("K", b.k), ("mol", b.mol), ("cd", b.cd), ("rad", b.rad)]
        {
            if exponent != 0 {
                let _ = write!(base, " {name}=\"{exponent}\"");
            }
        }
        let _ = writeln!(x, "    <Unit name=\"{}\">\n      <BaseUnit{base}/>\n    </Unit>", esc(u.name));
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
}

/// The `EnumerationType`s the variables declare, each once, in order of first use.
fn type_definitions(x: &mut String, md: &ModelDescription) {
    let types = md.type_definitions();
    if types.is_empty() {
        return;
    }
    let _ = writeln!(x, "  <TypeDefinitions>");
    for t in types {
        let _ = writeln!(x, "    <EnumerationType name=\"{}\" description=\"{}\">", esc(&t.name), esc(&t.description));
        for i in t.items.iter() {
            let _ = writeln!(
                x,
                "      <Item name=\"{}\" value=\"{}\" description=\"{}\"/>",
                esc(&i.name),
                i.value,
                esc(&i.description)
            );
        }
        let _ = writeln!(x, "    </EnumerationType>");
    }
    let _ = writeln!(x, "  </TypeDefinitions>");
}

/// The value reference of the continuous state whose derivative has value reference `vr`, if it
/// is one (Model Exchange).
fn state_of(md: &ModelDescription, vr: u32) -> Option<u32> {
    md.model_exchange.as_ref()?.states.iter().find(|&&(_, d)| d == vr).map(|&(s, _)| s)
}

/// One variable's element; `derivative_of`: the value reference of the state it is the
/// derivative of (its `derivative` attribute).
fn variable(x: &mut String, v: &ScalarVariable, derivative_of: Option<u32>) {
    let mut head = format!(
        "name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        esc(&v.name),
        v.value_reference,
        esc(&v.description),
        v.causality.name(),
        v.variability.name()
    );
    if let Some(initial) = v.initial {
        let _ = write!(head, " initial=\"{}\"", initial.name());
    }
    let (element, attributes, start) = match (&v.attributes, &v.start) {
        (TypeAttributes::Real { unit, min, max }, start) => {
            let mut a = String::new();
            if let Some(u) = unit {
                let _ = write!(a, " unit=\"{}\"", esc(u));
            }
            if let Some(state) = derivative_of {
                let _ = write!(a, " derivative=\"{state}\"");
            }
            for (name, value) in [("min", min), ("max", max)] {
                if let Some(value) = value {
                    let _ = write!(a, " {name}=\"{}\"", real(*value));
                }
            }
            let start = match start {
                Some(StartValue::Real(s)) => Some(real(*s)),
                _ => None,
            };
            ("Float64", a, start)
        }
        (TypeAttributes::Integer { min, max }, start) => {
            let mut a = String::new();
            for (name, value) in [("min", min), ("max", max)] {
                if let Some(value) = value {
                    let _ = write!(a, " {name}=\"{value}\"");
                }
            }
            let start = match start {
                Some(StartValue::Integer(s)) => Some(s.to_string()),
                _ => None,
            };
            ("Int32", a, start)
        }
        (TypeAttributes::Enumeration { declared_type }, start) => {
            let a = format!(" declaredType=\"{}\"", esc(&declared_type.name));
            let start = match start {
                Some(StartValue::Integer(s)) => Some(s.to_string()),
                _ => None,
            };
            ("Enumeration", a, start)
        }
        (TypeAttributes::Boolean, start) => {
            let start = match start {
                Some(StartValue::Boolean(b)) => Some(flag(*b)),
                _ => None,
            };
            ("Boolean", String::new(), start)
        }
        (TypeAttributes::String, start) => {
            // The start value of a String is a child element in FMI 3.0.
            match start {
                Some(StartValue::String(s)) => {
                    let _ = writeln!(x, "    <String {head}>\n      <Start value=\"{}\"/>\n    </String>", esc(s));
                }
                _ => {
                    let _ = writeln!(x, "    <String {head}/>");
                }
            }
            return;
        }
    };
    let start = start.map(|s| format!(" start=\"{s}\"")).unwrap_or_default();
    let _ = writeln!(x, "    <{element} {head}{attributes}{start}/>");
}

fn unknown(x: &mut String, element: &str, v: &ScalarVariable, dependencies: Option<Vec<u32>>) {
    let deps = match dependencies {
        Some(d) => {
            let list: Vec<String> = d.iter().map(u32::to_string).collect();
            format!(" dependencies=\"{}\"", list.join(" "))
        }
        None => String::new(),
    };
    let _ = writeln!(x, "    <{element} valueReference=\"{}\"{deps}/>", v.value_reference);
}

/// The knowns of an output among the value references `deps`: the inputs and (Model Exchange)
/// the continuous states, by value reference, in the variables' order.
fn knowns_among(md: &ModelDescription, deps: &[u32]) -> Vec<u32> {
    md.variables
        .iter()
        .filter(|v| md.is_output_known(v) && deps.contains(&v.value_reference))
        .map(|v| v.value_reference)
        .collect()
}

/// The knowns of initialization mode an initial unknown depends on: the inputs `deps` and every
/// variable with `initial = "exact"` (the parameters), as the 2.0 description lists them.
fn initial_knowns(md: &ModelDescription, deps: &[u32]) -> Vec<u32> {
    md.variables
        .iter()
        .filter(|v| {
            (v.causality == Causality::Input && deps.contains(&v.value_reference))
                || (v.causality != Causality::Input && v.effective_initial() == Some(Initial::Exact))
        })
        .map(|v| v.value_reference)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::xml::tests::{sample, with_mode};

    #[test]
    fn writes_the_fmi3_elements_from_the_same_declaration() {
        let md = with_mode(1);
        let token = crate::content_guid(&md);
        let xml = to_xml(&md, &token);
        for needle in [
            "fmiVersion=\"3.0\"",
            &format!("instantiationToken=\"{token}\""),
            "description=\"a sample &amp; &lt;test&gt;\"",
            "<CoSimulation modelIdentifier=\"Sample\"",
            "canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\"",
            "hasEventMode=\"false\"",
            "<Unit name=\"m\">\n      <BaseUnit m=\"1\"/>",
            "<Unit name=\"s\">\n      <BaseUnit s=\"1\"/>",
            "<EnumerationType name=\"Mode\" description=\"how it runs\">\n      <Item name=\"slow\" value=\"0\"",
            "<DefaultExperiment startTime=\"0\" stopTime=\"10\" stepSize=\"0.001\"/>",
            "<Float64 name=\"time\" valueReference=\"5\" description=\"Simulation time\" causality=\"independent\"",
            "<Float64 name=\"p\" valueReference=\"0\" description=\"the p\" causality=\"parameter\" \
             variability=\"fixed\" unit=\"m\" min=\"0\" start=\"0.1\"/>",
            "<Enumeration name=\"mode\" valueReference=\"4\" description=\"the mode\" causality=\"parameter\" \
             variability=\"fixed\" declaredType=\"Mode\" start=\"1\"/>",
            // outputs and dependencies by value reference; the parameter is a known of
            // initialization mode
            "<Output valueReference=\"2\" dependencies=\"\"/>",
            "<Output valueReference=\"3\" dependencies=\"1\"/>",
            "<InitialUnknown valueReference=\"2\" dependencies=\"0 4\"/>",
            "<InitialUnknown valueReference=\"3\" dependencies=\"0 1 4\"/>",
        ] {
            assert!(xml.contains(needle), "missing {needle} in\n{xml}");
        }
        let order = ["<CoSimulation", "<UnitDefinitions", "<TypeDefinitions", "<LogCategories", "<DefaultExperiment"];
        let at: Vec<usize> = order.iter().map(|e| xml.find(e).unwrap()).collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "element order {at:?}");
    }

    #[test]
    fn strings_booleans_and_integers() {
        let mut md = sample();
        let base = md.variables[0].clone();
        md.variables.push(ScalarVariable {
            name: "label".into(),
            value_reference: 7,
            attributes: TypeAttributes::String,
            start: Some(StartValue::String("a \"b\" <c>".into())),
            ..base.clone()
        });
        md.variables.push(ScalarVariable {
            name: "flag".into(),
            value_reference: 8,
            attributes: TypeAttributes::Boolean,
            start: Some(StartValue::Boolean(true)),
            ..base.clone()
        });
        md.variables.push(ScalarVariable {
            name: "n".into(),
            value_reference: 9,
            attributes: TypeAttributes::Integer { min: Some(1), max: Some(5) },
            start: Some(StartValue::Integer(2)),
            ..base
        });
        let xml = to_xml(&md, "{t}");
        for needle in [
            "<String name=\"label\" valueReference=\"7\" description=\"the p\" causality=\"parameter\" \
             variability=\"fixed\">\n      <Start value=\"a &quot;b&quot; &lt;c&gt;\"/>\n    </String>",
            "<Boolean name=\"flag\" valueReference=\"8\" description=\"the p\" causality=\"parameter\" \
             variability=\"fixed\" start=\"true\"/>",
            "variability=\"fixed\" min=\"1\" max=\"5\" start=\"2\"/>",
            "<Float64 name=\"time\" valueReference=\"10\"",
        ] {
            assert!(xml.contains(needle), "missing {needle} in\n{xml}");
        }
        assert!(!xml.contains("TypeDefinitions"), "no enumeration, no section");
    }

    #[test]
    fn model_exchange_adds_its_element_derivatives_and_unknowns() {
        let mut md = sample();
        // z (vr 3) is the state, its derivative a local with initial calculated.
        let mut der = md.variables[3].clone();
        der.name = "der_z".into();
        der.value_reference = 7;
        der.causality = Causality::Local;
        der.initial = Some(Initial::Calculated);
        der.output_dependencies = None;
        md.variables.push(der);
        md.model_exchange = Some(ModelExchangeCapabilities {
            model_identifier: "Sample".into(),
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            states: vec![(3, 7)],
        });
        let xml = to_xml(&md, "{t}");
        for needle in [
            "<ModelExchange modelIdentifier=\"Sample\" needsExecutionTool=\"false\"",
            "providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\"",
            "needsCompletedIntegratorStep=\"false\"",
            "<Float64 name=\"der_z\" valueReference=\"7\"",
            "derivative=\"3\"",
            // the outputs keep their Co-Simulation dependencies
            "<Output valueReference=\"2\" dependencies=\"\"/>",
            "<Output valueReference=\"3\" dependencies=\"1\"/>",
            "<ContinuousStateDerivative valueReference=\"7\"/>",
            "<InitialUnknown valueReference=\"7\"",
        ] {
            assert!(xml.contains(needle), "missing {needle} in\n{xml}");
        }
        let order = ["<ModelExchange", "<CoSimulation", "<Output ", "<ContinuousStateDerivative", "<InitialUnknown"];
        let at: Vec<usize> = order.iter().map(|e| xml.find(e).unwrap()).collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "element order {at:?}");
        // Without Model Exchange none of it.
        let cs = to_xml(&sample(), "{t}");
        for absent in ["<ModelExchange", "derivative=", "<ContinuousStateDerivative"] {
            assert!(!cs.contains(absent), "{absent} in\n{cs}");
        }
    }
}
