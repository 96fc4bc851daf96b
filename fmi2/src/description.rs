//! The model description of a [`Model`], built from its variable list.

use crate::logging::CATEGORIES;
use crate::model::Model;
use crate::variables::Access;
use model_description::{
    CoSimulationCapabilities, LogCategory, ModelDescription, ModelExchangeCapabilities, ScalarVariable, StartValue,
    TypeAttributes,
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
    for v in &vars {
        if let Some(s) = v.reads_states.iter().find(|s| !M::continuous_states().iter().any(|c| c.state == **s)) {
            panic!("output '{}' reads '{s}', which is not a continuous state", v.name);
        }
    }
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
                    (TypeAttributes::Enumeration { declared_type: t.clone() }, StartValue::Integer(get(&fresh)))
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
                output_dependencies: v.depends_on.as_ref().map(|inputs| {
                    let mut vrs: Vec<u32> = inputs.iter().chain(&v.reads_states).map(|n| vr_of(n)).collect();
                    vrs.sort_unstable();
                    vrs
                }),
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
        model_exchange: (!M::continuous_states().is_empty()).then(|| ModelExchangeCapabilities {
            model_identifier: info.model_identifier.to_string(),
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            states: M::continuous_states().iter().map(|s| (vr_of(s.state), vr_of(s.derivative))).collect(),
        }),
        log_categories: log_categories::<M>(),
        default_experiment: info.default_experiment,
        variables,
    }
}

/// The layer's categories, the model's own ([`Model::log_categories`]), then `logAll`, which
/// switches them all. A model category named like one of the layer's, or twice, is a broken
/// declaration (a panic here: the description cannot be built and `fmi2Instantiate` says why).
fn log_categories<M: Model>() -> Vec<LogCategory> {
    let (own, all) = CATEGORIES.split_at(CATEGORIES.len() - 1);
    let model = M::log_categories();
    for (i, (name, _)) in model.iter().enumerate() {
        if CATEGORIES.iter().chain(&model[..i]).any(|(c, _)| c == name) {
            panic!("log category '{name}' of the model is declared twice (or by the layer)");
        }
    }
    own.iter()
        .chain(model)
        .chain(all)
        .map(|(name, description)| LogCategory { name: name.to_string(), description: description.to_string() })
        .collect()
}

/// The model's `modelDescription.xml` and GUID, written once per library and model type (hashing
/// the description costs far more than an instantiation should), or the reason it cannot be
/// written: a declaration that breaks the standard's rules.
#[derive(Clone, Debug)]
pub struct Written {
    pub xml: String,
    pub guid: String,
}

/// [`Written`] for `M`, from the cache (built on first use).
pub fn written<M: Model>() -> std::sync::Arc<Result<Written, String>> {
    use std::any::TypeId;
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    type Cache = Mutex<HashMap<TypeId, Arc<Result<Written, String>>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = cache.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    map.entry(TypeId::of::<M>()).or_insert_with(|| Arc::new(write::<M>())).clone()
}

fn write<M: Model>() -> Result<Written, String> {
    let md = std::panic::catch_unwind(model_description::<M>).map_err(|payload| {
        let _ = crate::panics::take(); // reported here, not by a later catch site
        let why = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "a panic while declaring the variables".into());
        format!("the model description cannot be built: {why}")
    })?;
    let problems = model_description::rules::check(&md);
    if !problems.is_empty() {
        return Err(format!("the model description breaks the standard's rules: {}", problems.join("; ")));
    }
    Ok(Written { xml: model_description::to_xml(&md), guid: model_description::content_guid(&md) })
}
