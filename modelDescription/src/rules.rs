//! The FMI 2.0 consistency rules a model description must satisfy.
//!
//! [`check`] is run before any XML is written, so a model whose declaration
//! breaks the standard fails its own unit tests instead of an importer.

use crate::types::*;
use crate::units::si_unit;
use std::collections::HashSet;

/// Every rule violation found, one message each; empty if the description is valid.
pub fn check(md: &ModelDescription) -> Vec<String> {
    let mut errors = Vec::new();
    let mut names = HashSet::new();
    let mut refs = HashSet::new();
    for v in &md.variables {
        if !names.insert(v.name.as_str()) {
            errors.push(format!("duplicate variable name '{}'", v.name));
        }
        if !refs.insert((v.value_reference, std::mem::discriminant(&v.attributes))) {
            errors.push(format!("duplicate value reference {} for '{}'", v.value_reference, v.name));
        }
        check_variable(md, v, &mut errors);
    }
    for t in md.type_definitions() {
        check_simple_type(md, &t, &mut errors);
    }
    let e = &md.default_experiment;
    if !(e.start_time.is_finite() && e.stop_time > e.start_time && e.step_size > 0.0) {
        errors.push("DefaultExperiment needs startTime < stopTime and stepSize > 0".into());
    }
    if md.co_simulation.model_identifier.is_empty()
        || !md.co_simulation.model_identifier.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    {
        errors.push("modelIdentifier must be a non-empty C identifier".into());
    }
    if let Some(me) = &md.model_exchange {
        check_model_exchange(md, me, &mut errors);
    }
    errors
}

/// Model Exchange: the same `modelIdentifier` as Co-Simulation (one binary), and every continuous
/// state and its derivative a distinct continuous Real, each state once.
fn check_model_exchange(md: &ModelDescription, me: &ModelExchangeCapabilities, errors: &mut Vec<String>) {
    if me.model_identifier != md.co_simulation.model_identifier {
        errors.push("ModelExchange and CoSimulation must have the same modelIdentifier (one binary)".into());
    }
    let real = TypeAttributes::Real { unit: None, min: None, max: None };
    let mut seen = HashSet::new();
    for &(state, der) in &me.states {
        for (what, vr) in [("state", state), ("derivative", der)] {
            match md.index_of_value_reference(vr, &real).map(|i| &md.variables[i - 1]) {
                Some(v) if v.variability == Variability::Continuous => {}
                _ => errors.push(format!("continuous {what} {vr} is not a continuous Real variable")),
            }
        }
        if state == der || !seen.insert(state) {
            errors.push(format!("continuous state {state} is listed twice or is its own derivative"));
        }
    }
}

/// The rules for one variable `v` of `md`, its violations pushed onto `errors` in the order:
/// description, causality and variability, initial, presence of the start value, type attributes
/// and start value, dependencies.
fn check_variable(md: &ModelDescription, v: &ScalarVariable, errors: &mut Vec<String>) {
    let mut err = |msg: String| errors.push(format!("variable '{}': {msg}", v.name));
    if v.description.trim().is_empty() {
        err("has no description".into());
    }
    check_causality(v, &mut err);
    check_start_presence(v, &mut err);
    check_attributes(v, &mut err);
    check_dependencies(md, v, &mut err);
}

/// Whether the variability and the `initial` attribute of `v` are allowed for its causality (and
/// type: only Reals are continuous).
fn check_causality(v: &ScalarVariable, err: &mut impl FnMut(String)) {
    use Causality as C;
    use Variability as V;
    let is_real = matches!(v.attributes, TypeAttributes::Real { .. });
    let combination_ok = match (v.causality, v.variability) {
        (C::Parameter | C::CalculatedParameter, V::Fixed | V::Tunable) => true,
        (C::Input, V::Discrete) => true,
        (C::Input, V::Continuous) => is_real,
        (C::Output | C::Local, V::Constant | V::Discrete) => true,
        (C::Output | C::Local, V::Continuous) => is_real,
        (C::Local, V::Fixed | V::Tunable) => true,
        (C::Independent, V::Continuous) => is_real,
        _ => false,
    };
    if !combination_ok {
        err(format!("causality {:?} with variability {:?} is not allowed", v.causality, v.variability));
    }
    let initial_ok = match (v.causality, v.initial) {
        (_, None) => true,
        (C::Parameter, Some(i)) => i == Initial::Exact,
        (C::CalculatedParameter, Some(i)) => i != Initial::Exact,
        (C::Input | C::Independent, Some(_)) => false,
        (C::Output | C::Local, Some(i)) => v.variability != V::Constant || i == Initial::Exact,
    };
    if !initial_ok {
        err(format!("initial {:?} is not allowed for causality {:?}", v.initial, v.causality));
    }
}

/// Whether `v` has a start value exactly when it needs one: inputs and variables initialised
/// exactly or approximately need one; the independent variable and calculated ones must not have
/// one.
fn check_start_presence(v: &ScalarVariable, err: &mut impl FnMut(String)) {
    let needs_start = v.causality == Causality::Input
        || matches!(v.effective_initial(), Some(Initial::Exact) | Some(Initial::Approx));
    let forbids_start = v.causality == Causality::Independent || v.effective_initial() == Some(Initial::Calculated);
    match (&v.start, needs_start, forbids_start) {
        (None, true, _) => err("needs a start value".into()),
        (Some(_), _, true) => err("must not have a start value (initial calculated)".into()),
        _ => {}
    }
}

/// Whether the type attributes of `v` (unit, range, enumeration type) are consistent, and its
/// start value, if any, of its type and inside its range.
fn check_attributes(v: &ScalarVariable, err: &mut impl FnMut(String)) {
    match (&v.attributes, &v.start) {
        (TypeAttributes::Real { unit, min, max }, start) => {
            if let Some(u) = unit {
                if si_unit(u).is_none() {
                    err(format!("unit '{u}' has no definition"));
                }
            }
            check_range(
                *min,
                *max,
                start.as_ref().map(|s| match s {
                    StartValue::Real(x) => Some(*x),
                    _ => None,
                }),
                err,
            );
            if let Some(s) = start {
                if !matches!(s, StartValue::Real(x) if x.is_finite()) {
                    err("start must be a finite Real".into());
                }
            }
        }
        (TypeAttributes::Integer { min, max }, start) => {
            check_range(
                min.map(f64::from),
                max.map(f64::from),
                start.as_ref().map(|s| match s {
                    StartValue::Integer(x) => Some(f64::from(*x)),
                    _ => None,
                }),
                err,
            );
        }
        (TypeAttributes::Enumeration { declared_type }, start) => match start {
            None => {}
            Some(StartValue::Integer(x)) if declared_type.item(*x).is_some() => {}
            Some(StartValue::Integer(x)) => {
                err(format!("start {x} is not an item of {} ({})", declared_type.name, declared_type.listing()))
            }
            Some(_) => err("start must be an Integer item value".into()),
        },
        (TypeAttributes::Boolean, Some(s)) if !matches!(s, StartValue::Boolean(_)) => {
            err("start must be a Boolean".into())
        }
        (TypeAttributes::String, Some(s)) if !matches!(s, StartValue::String(_)) => {
            err("start must be a String".into())
        }
        _ => {}
    }
}

/// Whether only outputs (and, for initial dependencies, calculated parameters) of `md` declare
/// dependencies, and only on inputs (outputs also on the continuous states of Model Exchange,
/// the standard's other knowns).
fn check_dependencies(md: &ModelDescription, v: &ScalarVariable, err: &mut impl FnMut(String)) {
    use Causality as C;
    if v.output_dependencies.is_some() && v.causality != C::Output {
        err("only outputs declare dependencies".into());
    }
    let state_or_derivative = md
        .model_exchange
        .iter()
        .flat_map(|me| me.states.iter())
        .any(|&(s, d)| v.value_reference == s || v.value_reference == d)
        && matches!(v.attributes, TypeAttributes::Real { .. });
    if v.initial_dependencies.is_some()
        && !matches!(v.causality, C::Output | C::CalculatedParameter)
        && !state_or_derivative
    {
        err("only outputs, calculated parameters and (Model Exchange) continuous states and their derivatives \
             declare initial dependencies"
            .into());
    }
    let is_input = |vr: u32| md.variables.iter().any(|w| w.value_reference == vr && w.causality == C::Input);
    for vr in v.output_dependencies.iter().flatten() {
        if !md.variables.iter().any(|w| w.value_reference == *vr && md.is_output_known(w)) {
            err(format!("depends on value reference {vr}, which is neither an input nor a continuous state"));
        }
    }
    for vr in v.initial_dependencies.iter().flatten() {
        if !is_input(*vr) {
            err(format!("depends on value reference {vr}, which is not an input"));
        }
    }
}

/// An enumeration type: a name, at least one item, item names and values unique, and one
/// definition per name among all variables.
fn check_simple_type(md: &ModelDescription, t: &SimpleType, errors: &mut Vec<String>) {
    let mut err = |msg: String| errors.push(format!("type '{}': {msg}", t.name));
    if t.name.trim().is_empty() {
        err("has no name".into());
    }
    if t.items.is_empty() {
        err("has no items".into());
    }
    let mut names = HashSet::new();
    let mut values = HashSet::new();
    for item in t.items.iter() {
        if item.name.trim().is_empty() || !names.insert(&item.name) {
            err(format!("item name '{}' is empty or repeats", item.name));
        }
        if !values.insert(item.value) {
            err(format!("item value {} repeats", item.value));
        }
    }
    let differs = md.variables.iter().any(|v| {
        matches!(&v.attributes, TypeAttributes::Enumeration { declared_type } if declared_type.name == t.name && declared_type != t)
    });
    if differs {
        err("is declared twice with different items".into());
    }
}

fn check_range(min: Option<f64>, max: Option<f64>, start: Option<Option<f64>>, err: &mut impl FnMut(String)) {
    if let (Some(lo), Some(hi)) = (min, max) {
        if lo > hi {
            err(format!("min {lo} exceeds max {hi}"));
        }
    }
    match start {
        Some(None) => err("start value has the wrong type".into()),
        Some(Some(s)) if min.is_some_and(|lo| s < lo) || max.is_some_and(|hi| s > hi) => {
            err(format!("start {s} outside [{min:?}, {max:?}]"))
        }
        Some(Some(_)) | None => {}
    }
}
