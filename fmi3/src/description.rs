//! The FMI 3.0 model description of a [`Model`], from the same declaration as its 2.0 one.

use fmi2::Model;
use std::sync::Arc;

/// The model's 3.0 `modelDescription.xml` and its instantiation token (the 2.0 GUID: see
/// `model_description::fmi3`).
#[derive(Clone, Debug)]
pub struct Written {
    pub xml: String,
    pub token: String,
    /// The value reference of `time`, the independent variable 3.0 requires.
    pub time_vr: u32,
}

/// [`Written`] for `M`, built once per library and model type, or the reason it cannot be (a
/// declaration that breaks the standard's rules, as for 2.0).
pub fn written<M: Model>() -> Arc<Result<Written, String>> {
    use std::any::TypeId;
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    type Cache = Mutex<HashMap<TypeId, Arc<Result<Written, String>>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = cache.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    map.entry(TypeId::of::<M>()).or_insert_with(|| Arc::new(write::<M>())).clone()
}

fn write<M: Model>() -> Result<Written, String> {
    let two = fmi2::description::written::<M>();
    let token = two.as_ref().as_ref().map_err(Clone::clone)?.guid.clone();
    // The 2.0 description was built and checked above: this cannot panic.
    let mut md = fmi2::description::model_description::<M>();
    md.generation_tool = format!("fmi3 layer {} (Rust), {}", env!("CARGO_PKG_VERSION"), md.generation_tool);
    let time_vr = model_description::fmi3::time_value_reference(&md);
    Ok(Written { xml: model_description::fmi3::to_xml(&md, &token), token, time_vr })
}
