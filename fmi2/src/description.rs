//! The model description of a [`Model`], built from its variable list.

use crate::logging::CATEGORIES;
use crate::model::Model;
use crate::variables::Access;
use model_description::{
    CoSimulationCapabilities, LogCategory, ModelDescription, ScalarVariable, StartValue, TypeAttributes,
};

/// The description of `M`: value reference = position in `M::variables()`;
/// start values read from `M::new()` through the very accessors the binary
/// uses.
pub fn model_description<M: Model>() -> ModelDescription {
    let info = M::info();
    let vars = M::variables();
    let fresh = M::new();
    let vr_of = |name: &str| {
        vars.iter().position(|v| v.name == name).unwrap_or_else(|| panic!("dependency on unknown variable '{name}'"))
            as u32
    };
    let variables = vars
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let has_start = v.causality == model_description::Causality::Input
                || matches!(
                    v.causality,
                    model_description::Causality::Parameter | model_description::Causality::CalculatedParameter
                ) && v.initial != Some(model_description::Initial::Calculated);
            let (attributes, start) = match &v.access {
                Access::Real { unit, min, max, get, .. } => {
                    (TypeAttributes::Real { unit: *unit, min: *min, max: *max }, StartValue::Real(get(&fresh)))
                }
                Access::Integer { enumeration: Some(t), get, .. } => {
                    (TypeAttributes::Enumeration { declared_type: *t }, StartValue::Integer(get(&fresh)))
                }
                Access::Integer { min, max, get, .. } => {
                    (TypeAttributes::Integer { min: *min, max: *max }, StartValue::Integer(get(&fresh)))
                }
                Access::Boolean { get, .. } => (TypeAttributes::Boolean, StartValue::Boolean(get(&fresh))),
                Access::String { get, .. } => (TypeAttributes::String, StartValue::String(get(&fresh))),
            };
            ScalarVariable {
                name: v.name.to_string(),
                value_reference: i as u32,
                description: v.description.to_string(),
                causality: v.causality,
                variability: v.variability,
                initial: v.initial,
                attributes,
                start: has_start.then_some(start),
                output_dependencies: v.depends_on.as_ref().map(|names| names.iter().map(|n| vr_of(n)).collect()),
                initial_dependencies: v.initial_dependencies().map(|names| names.iter().map(|n| vr_of(n)).collect()),
            }
        })
        .collect();
    ModelDescription {
        model_name: info.model_name.to_string(),
        description: info.description.to_string(),
        author: info.author.to_string(),
        version: info.version.to_string(),
        copyright: info.copyright.to_string(),
        license: info.license.to_string(),
        generation_tool: format!("fmi2 layer {} (Rust)", env!("CARGO_PKG_VERSION")),
        co_simulation: CoSimulationCapabilities {
            model_identifier: info.model_identifier.to_string(),
            can_handle_variable_communication_step_size: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
        },
        log_categories: CATEGORIES.iter().map(|(name, description)| LogCategory { name, description }).collect(),
        default_experiment: info.default_experiment,
        variables,
    }
}
