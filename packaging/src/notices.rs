//! `documentation/licenses/THIRD-PARTY-NOTICES.md`: the third-party crates
//! compiled into an FMU's binary, generated from `cargo metadata`.
//!
//! The resolve graph (for the target the binary is built for) is walked from
//! the FMU crate along normal dependencies only: those are the crates linked
//! into the library. Procedural macros and build-dependencies run on the
//! build machine and are not linked; they and everything only they pull in
//! are named in a short list of their own, without licence texts. The
//! workspace's own crates are not third-party and are left out (their
//! licence is the project's, `LICENSE-MIT` and `LICENSE-APACHE` beside the
//! notice).

use crate::platform::Platform;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::path::{Path, PathBuf};

/// The first line of every platform's section of a notice; `merge` joins
/// the sections of several FMUs' notices at these lines.
pub const SECTION: &str = "## binaries/";

/// A crate of the dependency tree.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Crate {
    pub name: String,
    pub version: String,
    pub license: Option<String>,
    pub repository: Option<String>,
    /// The folder of its `Cargo.toml` (where its licence files are).
    pub dir: PathBuf,
    /// Its manifest's `license-file`, relative to `dir`.
    pub license_file: Option<String>,
}

/// The third-party crates of one FMU crate, each sorted by name and version.
#[derive(Debug, Default)]
pub struct Tree {
    /// Compiled into the binary.
    pub runtime: Vec<Crate>,
    /// Only run while building it (procedural macros, build scripts' dependencies).
    pub build_time: Vec<Crate>,
}

/// `cargo metadata --format-version 1 --locked --filter-platform <triple>`
/// for the workspace of `manifest`, parsed.
pub fn metadata(manifest: &Path, triple: &str) -> Result<Value, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = std::process::Command::new(&cargo)
        .args(["metadata", "--format-version", "1", "--locked", "--filter-platform", triple, "--manifest-path"])
        .arg(manifest)
        .output()
        .map_err(|e| format!("cannot run {} metadata: {e}", cargo.to_string_lossy()))?;
    if !output.status.success() {
        return Err(format!("cargo metadata failed: {}", String::from_utf8_lossy(&output.stderr).trim()));
    }
    serde_json::from_slice(&output.stdout).map_err(|e| format!("cargo metadata output: {e}"))
}

fn text<'a>(v: &'a Value, key: &str) -> Result<&'a str, String> {
    v.get(key).and_then(Value::as_str).ok_or(format!("cargo metadata: no string `{key}`"))
}

fn list<'a>(v: &'a Value, key: &str) -> Result<&'a [Value], String> {
    v.get(key).and_then(Value::as_array).map(Vec::as_slice).ok_or(format!("cargo metadata: no list `{key}`"))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// What `dependencies` needs of a package of the metadata.
struct Package {
    krate: Crate,
    proc_macro: bool,
    /// Its manifest's dependencies: (package name, kind, optional, rename).
    declared: Vec<(String, Option<String>, bool, Option<String>)>,
    /// Its `[features]`: name -> what each enables.
    features: HashMap<String, Vec<String>>,
}

/// Whether `from`, built with the features `enabled`, really depends on the
/// package `to` as a `kind` dependency. The resolve graph of `cargo
/// metadata` also lists an optional dependency that only a weak feature
/// (`dep?/feature`) names, which does not enable it: such an edge is
/// dropped. An optional dependency is on when its implicit feature (its
/// name) or a `dep:<name>` of an enabled feature is.
fn optional_enabled(from: &Package, to: &str, kind: Option<&str>, enabled: &[&str]) -> bool {
    let mut declarations = from.declared.iter().filter(|(name, k, _, _)| name == to && k.as_deref() == kind).peekable();
    if declarations.peek().is_none() {
        return true; // not in the manifest as cargo metadata shows it: keep the edge
    }
    declarations.any(|(name, _, optional, rename)| {
        let key = rename.as_deref().unwrap_or(name);
        let dep = format!("dep:{key}");
        !optional
            || enabled.contains(&key)
            || enabled.iter().any(|f| from.features.get(*f).is_some_and(|e| e.contains(&dep)))
    })
}

/// The third-party crates that the package whose manifest is `manifest`
/// depends on, read from `metadata` (the output of `metadata`).
pub fn dependencies(metadata: &Value, manifest: &Path) -> Result<Tree, String> {
    let mut packages = HashMap::new();
    let mut root = None;
    for p in list(metadata, "packages")? {
        let id = text(p, "id")?;
        let manifest_path = PathBuf::from(text(p, "manifest_path")?);
        if same_file(&manifest_path, manifest) {
            root = Some(id);
        }
        packages.insert(id, package(p, &manifest_path)?);
    }
    let root = root.ok_or(format!("{} is not a package of this cargo metadata", manifest.display()))?;
    let members: BTreeSet<&str> = list(metadata, "workspace_members")?.iter().filter_map(Value::as_str).collect();
    let resolve = metadata.get("resolve").ok_or("cargo metadata: no resolve graph")?;
    let edges = active_edges(resolve, &packages)?;
    let is_proc_macro = |id: &str| packages.get(id).is_some_and(|p| p.proc_macro);
    let (linked, build_seeds) = linked_from(root, &edges, is_proc_macro);
    let build_time = build_time_from(build_seeds, &edges, &linked);
    let third_party = |ids: &BTreeSet<&str>| -> Result<Vec<Crate>, String> {
        let mut crates = Vec::new();
        for id in ids.iter().filter(|id| !members.contains(**id)) {
            crates.push(packages.get(id).ok_or(format!("cargo metadata: no package {id}"))?.krate.clone());
        }
        crates.sort();
        Ok(crates)
    };
    Ok(Tree { runtime: third_party(&linked)?, build_time: third_party(&build_time)? })
}

/// What [`dependencies`] needs of the package `p` of the metadata, whose manifest is
/// `manifest_path`: the crate, whether it is a procedural macro, its declared dependencies and
/// its features.
fn package(p: &Value, manifest_path: &Path) -> Result<Package, String> {
    let mut kinds = Vec::new();
    for t in list(p, "targets")? {
        kinds.extend(list(t, "kind")?.iter().filter_map(Value::as_str));
    }
    let optional = |key| p.get(key).and_then(Value::as_str).map(str::to_string);
    let krate = Crate {
        name: text(p, "name")?.to_string(),
        version: text(p, "version")?.to_string(),
        license: optional("license"),
        repository: optional("repository"),
        dir: manifest_path.parent().map(Path::to_path_buf).unwrap_or_default(),
        license_file: optional("license_file"),
    };
    let mut declared = Vec::new();
    for d in list(p, "dependencies")? {
        let field = |key| d.get(key).and_then(Value::as_str).map(str::to_string);
        let optional = d.get("optional").and_then(Value::as_bool).unwrap_or(false);
        declared.push((text(d, "name")?.to_string(), field("kind"), optional, field("rename")));
    }
    let mut features = HashMap::new();
    if let Some(map) = p.get("features").and_then(Value::as_object) {
        for (name, enables) in map {
            let enables = enables.as_array().map(Vec::as_slice).unwrap_or_default();
            features.insert(name.clone(), enables.iter().filter_map(Value::as_str).map(str::to_string).collect());
        }
    }
    let proc_macro = kinds.contains(&"proc-macro");
    Ok(Package { krate, proc_macro, declared, features })
}

/// Each node's edges: (dependency id, a normal dependency?, a build dependency?).
type Edges<'a> = HashMap<&'a str, Vec<(&'a str, bool, bool)>>;

/// The edges of the resolve graph `resolve` by node, each marked as an active normal and/or build
/// dependency (an optional dependency only a weak feature names is not active, see
/// [`optional_enabled`]).
fn active_edges<'a>(resolve: &'a Value, packages: &HashMap<&str, Package>) -> Result<Edges<'a>, String> {
    let mut edges: Edges = HashMap::new();
    for node in list(resolve, "nodes")? {
        let id = text(node, "id")?;
        let enabled: Vec<&str> = list(node, "features")?.iter().filter_map(Value::as_str).collect();
        let mut out = Vec::new();
        for dep in list(node, "deps")? {
            let pkg = text(dep, "pkg")?;
            let kinds: Vec<Option<&str>> =
                list(dep, "dep_kinds")?.iter().map(|k| k.get("kind").and_then(Value::as_str)).collect();
            let active = |kind: Option<&str>| {
                kinds.contains(&kind)
                    && match (packages.get(id), packages.get(pkg)) {
                        (Some(from), Some(to)) => optional_enabled(from, &to.krate.name, kind, &enabled),
                        _ => true,
                    }
            };
            out.push((pkg, active(None), active(Some("build"))));
        }
        edges.insert(id, out);
    }
    Ok(edges)
}

/// The packages linked into `root`: those reached from it through normal edges, never entering a
/// procedural macro; with the procedural macros and build dependencies met on the way (the seeds
/// of the build-time set, in the order met).
fn linked_from<'a>(
    root: &'a str,
    edges: &Edges<'a>,
    is_proc_macro: impl Fn(&str) -> bool,
) -> (BTreeSet<&'a str>, Vec<&'a str>) {
    let mut linked = BTreeSet::from([root]);
    let mut build_seeds = Vec::new();
    let mut queue = VecDeque::from([root]);
    while let Some(id) = queue.pop_front() {
        for &(dep, normal, build) in edges.get(id).map(Vec::as_slice).unwrap_or_default() {
            if normal && !is_proc_macro(dep) {
                if linked.insert(dep) {
                    queue.push_back(dep);
                }
            } else if normal || build {
                build_seeds.push(dep);
            }
        }
    }
    (linked, build_seeds)
}

/// The packages only run while building: the seeds `build_seeds` and everything they depend on
/// (normal or build edges), except the `linked` ones.
fn build_time_from<'a>(build_seeds: Vec<&'a str>, edges: &Edges<'a>, linked: &BTreeSet<&'a str>) -> BTreeSet<&'a str> {
    let mut build_time = BTreeSet::new();
    let mut queue: VecDeque<&str> = build_seeds.into_iter().collect();
    while let Some(id) = queue.pop_front() {
        if linked.contains(id) || !build_time.insert(id) {
            continue;
        }
        for &(dep, normal, build) in edges.get(id).map(Vec::as_slice).unwrap_or_default() {
            if normal || build {
                queue.push_back(dep);
            }
        }
    }
    build_time
}

/// Whether a file called `name` in a crate's folder holds its licence or
/// notices (LICENSE*, LICENCE*, COPYING*, NOTICE*, UNLICENSE*).
fn is_licence_name(name: &str) -> bool {
    let upper = name.to_ascii_uppercase();
    ["LICENSE", "LICENCE", "COPYING", "NOTICE", "UNLICENSE"].iter().any(|p| upper.starts_with(p))
}

/// The licence files a crate ships: (path relative to its folder, text with
/// `\n` line ends), sorted by path. A folder with a licence name (e.g. `LICENSES/`) gives
/// every file in it.
pub fn licence_files(krate: &Crate) -> Result<Vec<(String, String)>, String> {
    let mut found = BTreeMap::new();
    let read = |path: &Path| std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()));
    let entries = std::fs::read_dir(&krate.dir).map_err(|e| format!("{}: {e}", krate.dir.display()))?;
    for entry in entries {
        let entry = entry.map_err(|e| format!("{}: {e}", krate.dir.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if !is_licence_name(&name) {
            continue;
        }
        let path = entry.path();
        if path.is_dir() {
            let inner = std::fs::read_dir(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            for file in inner {
                let file = file.map_err(|e| format!("{}: {e}", path.display()))?.path();
                if file.is_file() {
                    let rel = format!("{name}/{}", file.file_name().unwrap_or_default().to_string_lossy());
                    found.insert(rel, read(&file)?);
                }
            }
        } else if path.is_file() {
            found.insert(name, read(&path)?);
        }
    }
    if let Some(file) = &krate.license_file {
        let path = krate.dir.join(file);
        if path.is_file() && !found.contains_key(file) {
            found.insert(file.clone(), read(&path)?);
        }
    }
    // One line ending for the whole notice, whatever each file has.
    Ok(found.into_iter().map(|(name, bytes)| (name, String::from_utf8_lossy(&bytes).replace("\r\n", "\n"))).collect())
}

/// A fence of backticks longer than any run of backticks in `body`.
fn fence(body: &str) -> String {
    let mut longest = 0;
    let mut run = 0;
    for c in body.chars() {
        run = if c == '`' { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    "`".repeat((longest + 1).max(3))
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// One crate's paragraph in a notice.
fn render_crate(out: &mut String, krate: &Crate) -> Result<(), String> {
    let licence = krate.license.as_deref().unwrap_or("not declared in its manifest");
    out.push_str(&format!("### {} {}\n\n", krate.name, krate.version));
    out.push_str(&format!("- licence: {licence}\n"));
    out.push_str(&format!("- repository: {}\n\n", krate.repository.as_deref().unwrap_or("not given")));
    let files = licence_files(krate)?;
    if files.is_empty() {
        out.push_str(&format!(
            "No licence file shipped: the crate's package has no LICENSE, COPYING or NOTICE file; its \
             manifest declares the licence `{licence}`, whose standard text applies.\n\n"
        ));
    }
    for (name, body) in files {
        let fence = fence(&body);
        out.push_str(&format!("#### {name}\n\n{fence}text\n{}\n{fence}\n\n", body.trim_end()));
    }
    Ok(())
}

/// The notice of the FMU `model_identifier`, built from the crate `crate_name`
/// for `platform` (cargo target `triple`), listing `tree`.
pub fn render(
    model_identifier: &str,
    crate_name: &str,
    platform: Platform,
    triple: &str,
    tree: &Tree,
) -> Result<String, String> {
    let mut out = format!(
        "# Third-party notices: {model_identifier}.fmu\n\n\
         The binaries of this FMU are compiled from this project's own crates, licensed MIT OR \
         Apache-2.0 (`LICENSE-MIT` and `LICENSE-APACHE` beside this file), and from the third-party \
         crates listed below with their licence files. The Rust standard library is linked in too; it \
         is licensed MIT OR Apache-2.0 (<https://github.com/rust-lang/rust>).\n\n\
         Generated by the packaging tool from `cargo metadata --locked --filter-platform <target>`: \
         every crate that `{crate_name}` reaches through normal dependencies, i.e. every crate compiled \
         into the binary, without the workspace's own crates. Procedural macros and build-dependencies \
         run only while the binary is built and are not linked into it: they are named at the end of \
         each section, without their licence texts.\n\n"
    );
    out.push_str(&format!("{SECTION}{} (target {triple})\n\n", platform.folder()));
    out.push_str(&format!(
        "{} third-party crates are compiled into `binaries/{}/`.\n\n",
        tree.runtime.len(),
        platform.folder()
    ));
    out.push_str("| crate | version | licence | repository |\n|---|---|---|---|\n");
    for k in &tree.runtime {
        out.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            k.name,
            k.version,
            cell(k.license.as_deref().unwrap_or("not declared")),
            cell(k.repository.as_deref().unwrap_or("")),
        ));
    }
    out.push('\n');
    for k in &tree.runtime {
        render_crate(&mut out, k)?;
    }
    out.push_str("### Build time only, not in the binary\n\n");
    if tree.build_time.is_empty() {
        out.push_str("None.\n\n");
    } else {
        let names: Vec<String> = tree
            .build_time
            .iter()
            .map(|k| format!("{} {} ({})", k.name, k.version, k.license.as_deref().unwrap_or("licence not declared")))
            .collect();
        out.push_str(&format!("{}.\n\n", names.join(", ")));
    }
    Ok(out)
}

/// The platform sections of a notice: (header before the first section,
/// [(the section's `binaries/<platform>` line, the section)]).
pub fn sections(notice: &str) -> (String, Vec<(String, String)>) {
    let normal = notice.replace("\r\n", "\n");
    let mut header = String::new();
    let mut parts: Vec<(String, String)> = Vec::new();
    for line in normal.split_inclusive('\n') {
        if let Some(rest) = line.strip_prefix(SECTION) {
            let key = rest.split_whitespace().next().unwrap_or("").to_string();
            parts.push((key, String::new()));
        }
        match parts.last_mut() {
            Some((_, body)) => body.push_str(line),
            None => header.push_str(line),
        }
    }
    (header, parts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn package(name: &str, kind: &str, dir: &Path) -> Value {
        json!({
            "id": format!("{name}-id"), "name": name, "version": "1.0.0", "license": "MIT",
            "repository": format!("https://example.org/{name}"),
            "manifest_path": dir.join(name).join("Cargo.toml").to_string_lossy(),
            "targets": [{ "kind": [kind] }], "dependencies": [], "features": {},
        })
    }

    fn dep(name: &str, kinds: &[Option<&str>]) -> Value {
        let kinds: Vec<Value> = kinds.iter().map(|k| json!({ "kind": k, "target": null })).collect();
        json!({ "name": name, "pkg": format!("{name}-id"), "dep_kinds": kinds })
    }

    fn node(name: &str, deps: Vec<Value>) -> Value {
        json!({ "id": format!("{name}-id"), "deps": deps, "features": [] })
    }

    fn declared(name: &str, kind: Option<&str>, optional: bool) -> Value {
        json!({ "name": name, "kind": kind, "optional": optional, "rename": null })
    }

    /// fmu -> own (workspace) -> lib -> leaf; fmu -> derive (proc macro) -> syn;
    /// lib -> cc (build); fmu -> dev-only (dev); lib -> both (normal and
    /// build); lib -> weak, on, viadep (optional: only named by a weak
    /// feature, enabled by its implicit feature, enabled by `dep:`).
    fn graph(dir: &Path) -> Value {
        let mut lib = package("lib", "lib", dir);
        lib["dependencies"] = json!([
            declared("leaf", None, false),
            declared("cc", Some("build"), false),
            declared("both", None, false),
            declared("both", Some("build"), false),
            declared("weak", None, true),
            declared("on", None, true),
            declared("viadep", None, true),
        ]);
        lib["features"] = json!({ "std": ["weak?/std"], "on": ["dep:on"], "extra": ["dep:viadep"] });
        let mut lib_node = node(
            "lib",
            vec![
                dep("leaf", &[None]),
                dep("cc", &[Some("build")]),
                dep("both", &[None, Some("build")]),
                dep("weak", &[None]),
                dep("on", &[None]),
                dep("viadep", &[None]),
            ],
        );
        lib_node["features"] = json!(["extra", "on", "std"]);
        json!({
            "packages": [
                package("fmu", "cdylib", dir), package("own", "lib", dir), lib,
                package("leaf", "lib", dir), package("derive", "proc-macro", dir), package("syn", "lib", dir),
                package("cc", "lib", dir), package("dev-only", "lib", dir), package("both", "lib", dir),
                package("weak", "lib", dir), package("on", "lib", dir), package("viadep", "lib", dir),
            ],
            "workspace_members": ["fmu-id", "own-id"],
            "resolve": { "nodes": [
                node("fmu", vec![dep("own", &[None]), dep("derive", &[None]), dep("dev-only", &[Some("dev")])]),
                node("own", vec![dep("lib", &[None])]), lib_node,
                node("leaf", vec![]), node("derive", vec![dep("syn", &[None])]), node("syn", vec![]),
                node("cc", vec![]), node("dev-only", vec![]), node("both", vec![]), node("weak", vec![]),
                node("on", vec![]), node("viadep", vec![]),
            ]},
        })
    }

    fn names(crates: &[Crate]) -> Vec<&str> {
        crates.iter().map(|k| k.name.as_str()).collect()
    }

    #[test]
    fn only_normal_dependencies_outside_the_workspace_are_linked() {
        let dir = Path::new("/nowhere");
        let tree = dependencies(&graph(dir), &dir.join("fmu/Cargo.toml")).unwrap();
        assert_eq!(names(&tree.runtime), ["both", "leaf", "lib", "on", "viadep"]);
        assert_eq!(names(&tree.build_time), ["cc", "derive", "syn"]);
    }

    #[test]
    fn an_unknown_manifest_is_refused() {
        let dir = Path::new("/nowhere");
        assert!(dependencies(&graph(dir), &dir.join("other/Cargo.toml")).is_err());
    }

    #[test]
    fn licence_files_are_found_or_their_absence_is_said() {
        let dir = std::env::temp_dir().join(format!("packaging-notices-{}", std::process::id()));
        let crate_dir = dir.join("lib");
        std::fs::create_dir_all(crate_dir.join("LICENSES")).unwrap();
        std::fs::write(crate_dir.join("LICENSE-MIT"), "MIT text ``` here\n").unwrap();
        std::fs::write(crate_dir.join("COPYING"), "copying\n").unwrap();
        std::fs::write(crate_dir.join("LICENSES/Zlib.txt"), "zlib\n").unwrap();
        std::fs::write(crate_dir.join("license.txt"), "lower\n").unwrap();
        std::fs::write(crate_dir.join("README.md"), "not a licence\n").unwrap();
        let with = Crate {
            name: "lib".into(),
            version: "1.0.0".into(),
            license: Some("MIT".into()),
            repository: None,
            dir: crate_dir.clone(),
            license_file: None,
        };
        let files: Vec<String> = licence_files(&with).unwrap().into_iter().map(|(n, _)| n).collect();
        assert_eq!(files, ["COPYING", "LICENSE-MIT", "LICENSES/Zlib.txt", "license.txt"]);
        std::fs::create_dir_all(dir.join("bare")).unwrap();
        let without = Crate { name: "bare".into(), dir: dir.join("bare"), ..with.clone() };
        let tree = Tree { runtime: vec![without, with], build_time: vec![] };
        let notice = render("M", "fmu-m", Platform::Linux64, "x86_64-unknown-linux-gnu", &tree).unwrap();
        assert!(notice.contains("### bare 1.0.0\n\n- licence: MIT\n- repository: not given\n\nNo licence file shipped"));
        assert!(notice.contains("#### LICENSE-MIT\n\n````text\nMIT text ``` here\n````\n"), "{notice}");
        let (header, parts) = sections(&notice);
        assert!(header.starts_with("# Third-party notices: M.fmu"));
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0].0, "linux64");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
