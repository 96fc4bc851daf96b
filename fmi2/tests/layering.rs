//! The modules of this crate form layers: every `crate::<module>` reference in a module's source
//! (imports, paths, doc links alike) points to a module of a lower layer, so there is no import
//! cycle. The layers are those the crate documentation lists; a new module or reference that
//! breaks them fails here.

use std::collections::BTreeMap;
use std::path::Path;

/// The layers, lowest first, as the crate documentation (`src/lib.rs`) describes them.
const LAYERS: &[&[&str]] = &[
    &["ctypes", "finite", "panics", "state", "variables"],
    &["logging"],
    &["identity", "model"],
    &["description", "harness", "snapshot"],
    &["instance"],
    &["ffi"],
    &["export"],
];

/// The modules each module of `src` names as `crate::<module>` (the root `lib.rs`, which
/// declares and re-exports them, is not one of them).
fn references() -> BTreeMap<String, Vec<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let sources: BTreeMap<String, String> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs") && !p.ends_with("lib.rs"))
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    let mut refs = BTreeMap::new();
    for (module, text) in &sources {
        let mut names: Vec<String> = text
            .split("crate::")
            .skip(1)
            .map(|rest| rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>())
            .filter(|name| name != module)
            .collect();
        for name in &names {
            assert!(
                sources.contains_key(name),
                "{module}.rs names crate::{name}, which is not a module: name the module that defines it \
                 (a path through the crate root hides the dependency)"
            );
        }
        names.sort();
        names.dedup();
        refs.insert(module.clone(), names);
    }
    refs
}

#[test]
fn every_module_refers_only_to_lower_layers() {
    let layer_of = |m: &str| LAYERS.iter().position(|l| l.contains(&m));
    let refs = references();
    for (module, names) in &refs {
        let layer = layer_of(module).unwrap_or_else(|| panic!("module {module} is in no layer of LAYERS"));
        for name in names {
            let below = layer_of(name).is_some_and(|l| l < layer);
            assert!(below, "{module} (layer {layer}) refers to {name}, which is not in a lower layer");
        }
    }
    for m in LAYERS.iter().flat_map(|l| l.iter()) {
        assert!(refs.contains_key(*m), "LAYERS lists {m}, which has no source file");
    }
}

#[test]
fn each_module_sits_in_the_lowest_layer_its_references_allow() {
    // So that the documented layering is the tightest one: layer = 1 + the highest layer referred to.
    let refs = references();
    let layer_of = |m: &str| LAYERS.iter().position(|l| l.contains(&m)).unwrap();
    for (module, names) in &refs {
        let tightest = names.iter().map(|n| layer_of(n) + 1).max().unwrap_or(0);
        assert_eq!(layer_of(module), tightest, "{module} refers to {names:?}");
    }
}
