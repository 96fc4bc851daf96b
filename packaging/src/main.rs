//! `package-fmus`: writes one `.fmu` archive per built FMU library, or merges
//! the binaries of `.fmu` files packaged on several hosts into one.
//!
//! ```text
//! package-fmus [--lib-dir target/release] [--out dist] [--platform P] [--target T] fmu-plant [fmu-controller ...]
//! package-fmus merge --out Merged.fmu A.fmu B.fmu [...]
//! package-fmus wiring > python/tracked_fmus/wiring.json
//! ```
//!
//! `wiring` prints the shipped systems' wiring (`systems::wiring_json`), the
//! file the Python package reads.
//!
//! For each FMU crate folder named on the command line it loads the crate's
//! release library, asks the binary for its own `modelDescription.xml`
//! (exported as `fmi2rsModelDescription`), renders `documentation/index.html`
//! from the crate's `doc/model.html` and the variable table of that
//! description, and zips `<modelIdentifier>.fmu` with
//! `binaries/<platform>/<modelIdentifier>.<so|dll|dylib>` and
//! `documentation/licenses/`: the workspace's `LICENSE-MIT` and
//! `LICENSE-APACHE` and the third-party notice generated from
//! `cargo metadata` (see `notices`).
//!
//! The platform is the host's (`linux64`, `linux32`, `win64`, `win32`,
//! `darwin64`) unless `--platform` names it or `--target` names the cargo
//! target the libraries were built for (whose dependency tree the notice
//! lists; default: the host's). The library is loaded to read its
//! description, so it must be one this host can load.
//!
//! Each library exports the FMI 3.0 functions too (`fmi3::export_fmi3!`): beside each 2.0
//! archive it writes `fmi3/<modelIdentifier>.fmu`, with the same binary under
//! `binaries/<arch>-<sys>/` (FMI 3.0's platform tuple, `x86_64-linux`), the 3.0
//! `modelDescription.xml` the binary writes (`fmi3rsModelDescription`) and the same
//! documentation.
//!
//! Then it writes `<system>.ssp` (SSP 1.0, see `ssp`) for every system of
//! `systems` whose FMUs were all packaged in this run, with those very FMUs
//! inside; a system whose FMUs were not all named is skipped with a note.
//!
//! `merge` writes one `.fmu` with every `binaries/<platform>` folder of the
//! inputs; it refuses inputs whose `modelDescription.xml` differ and a
//! platform folder that two inputs hold with different content (see `merge`).

mod archive;
mod description;
mod docs;
mod merge;
mod notices;
mod platform;
mod ssp;
mod systems;

use platform::Platform;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const USAGE: &str = "usage: package-fmus [--lib-dir target/release] [--out dist] [--platform linux64|linux32|win64|win32|darwin64] [--target TRIPLE] CRATE_DIR...\n       package-fmus merge --out MERGED.fmu A.fmu B.fmu...\n       package-fmus wiring";

struct Args {
    lib_dir: PathBuf,
    out: PathBuf,
    platform: Platform,
    /// The cargo target of the libraries (for `cargo metadata`).
    triple: String,
    crates: Vec<PathBuf>,
}

enum Command {
    Package(Args),
    Merge { out: PathBuf, inputs: Vec<PathBuf> },
    Wiring,
}

/// The platform and cargo target from `--platform` and `--target`, or the host's.
fn platform_and_target(platform: Option<String>, target: Option<String>) -> Result<(Platform, String), String> {
    let named = match platform {
        Some(name) => Some(Platform::from_name(&name).ok_or(format!("unknown platform {name}\n{USAGE}"))?),
        None => None,
    };
    match (named, target) {
        (named, Some(target)) => {
            let triple = platform::cargo_triple(&target).to_string();
            let platform = match named {
                Some(p) => p,
                None => Platform::from_triple(&triple)
                    .ok_or(format!("no FMI 2.0 platform for {target}: name it with --platform"))?,
            };
            Ok((platform, triple))
        }
        (named, None) => {
            let host = Platform::host();
            let platform = named.or(host).ok_or("this host is no FMI 2.0 platform: name one with --platform")?;
            match platform::host_triple() {
                Some(triple) if Some(platform) == host => Ok((platform, triple)),
                _ => Err(format!("name the cargo target of the {platform} libraries with --target")),
            }
        }
    }
}

fn parse_args() -> Result<Command, String> {
    let mut args = std::env::args().skip(1).peekable();
    if args.peek().map(String::as_str) == Some("wiring") {
        return Ok(Command::Wiring);
    }
    if args.peek().map(String::as_str) == Some("merge") {
        args.next();
        let mut out = None;
        let mut inputs = Vec::new();
        while let Some(a) = args.next() {
            match a.as_str() {
                "--out" => out = Some(PathBuf::from(args.next().ok_or("--out needs a file")?)),
                "-h" | "--help" => return Err(USAGE.into()),
                _ => inputs.push(PathBuf::from(a)),
            }
        }
        let out = out.ok_or(format!("merge needs --out MERGED.fmu\n{USAGE}"))?;
        return Ok(Command::Merge { out, inputs });
    }
    let mut lib_dir = PathBuf::from("target/release");
    let mut out = PathBuf::from("dist");
    let (mut platform, mut target) = (None, None);
    let mut crates = Vec::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--lib-dir" => lib_dir = args.next().ok_or("--lib-dir needs a folder")?.into(),
            "--out" => out = args.next().ok_or("--out needs a folder")?.into(),
            "--platform" => platform = Some(args.next().ok_or("--platform needs a name")?),
            "--target" => target = Some(args.next().ok_or("--target needs a target triple")?),
            "-h" | "--help" => return Err(USAGE.into()),
            _ => crates.push(PathBuf::from(a)),
        }
    }
    if crates.is_empty() {
        return Err("name at least one FMU crate folder (e.g. fmu-plant)".into());
    }
    let (platform, triple) = platform_and_target(platform, target)?;
    Ok(Command::Package(Args { lib_dir, out, platform, triple, crates }))
}

/// The crate in `crate_dir`: its `[package] name` and the library cargo
/// builds for it on `platform` (from its `[lib] name`), read from its
/// Cargo.toml.
fn crate_and_library(lib_dir: &Path, crate_dir: &Path, platform: Platform) -> Result<(String, PathBuf), String> {
    let manifest = std::fs::read_to_string(crate_dir.join("Cargo.toml"))
        .map_err(|e| format!("{}: {e}", crate_dir.join("Cargo.toml").display()))?;
    let (mut section, mut package, mut lib) = (String::new(), None, None);
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line.to_string();
        } else if line.starts_with("name") {
            let name = line.split('"').nth(1).map(str::to_string);
            match section.as_str() {
                "[package]" => package = package.or(name),
                "[lib]" => lib = lib.or(name),
                _ => {}
            }
        }
    }
    let package = package.ok_or(format!("{}: no [package] name", crate_dir.display()))?;
    let lib = lib.ok_or(format!("{}: no [lib] name", crate_dir.display()))?;
    Ok((package, lib_dir.join(platform.cargo_library(&lib))))
}

/// `documentation/licenses/`: the workspace's licences and the third-party
/// notice of the crate `crate_name` (folder `crate_dir`).
fn licences(
    args: &Args,
    crate_dir: &Path,
    crate_name: &str,
    model_identifier: &str,
) -> Result<Vec<(String, Vec<u8>)>, String> {
    let manifest = crate_dir.join("Cargo.toml");
    let metadata = notices::metadata(&manifest, &args.triple)?;
    let root = metadata
        .get("workspace_root")
        .and_then(|v| v.as_str())
        .map(PathBuf::from)
        .ok_or("cargo metadata: no workspace_root")?;
    let mut files = Vec::new();
    for name in ["LICENSE-MIT", "LICENSE-APACHE"] {
        let path = root.join(name);
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        files.push((format!("documentation/licenses/{name}"), bytes));
    }
    let tree = notices::dependencies(&metadata, &manifest)?;
    let notice = notices::render(model_identifier, crate_name, args.platform, &args.triple, &tree)?;
    files.push((merge::NOTICE.to_string(), notice.into_bytes()));
    Ok(files)
}

/// Writes the `.fmu` of the crate in `crate_dir`; returns its path and description.
fn package(args: &Args, crate_dir: &Path) -> Result<(PathBuf, description::Description), String> {
    let (crate_name, lib) = crate_and_library(&args.lib_dir, crate_dir, args.platform)?;
    let xml = description::from_library(&lib).map_err(|e| match Platform::host() {
        Some(host) if host != args.platform => format!(
            "{e}\n(a {} library cannot be loaded on this {host} host: package it on a {} host, then join the FMUs with `package-fmus merge`)",
            args.platform, args.platform
        ),
        _ => e,
    })?;
    let md = description::parse(&xml)?;
    let prose_path = crate_dir.join("doc/model.html");
    let prose = std::fs::read_to_string(&prose_path).map_err(|e| format!("{}: {e}", prose_path.display()))?;
    let licences = licences(args, crate_dir, &crate_name, &md.model_identifier)?;
    let documentation = |standard| {
        let html = docs::render(&md, &prose, standard);
        let mut files = vec![("documentation/index.html".to_string(), html.into_bytes())];
        files.extend(licences.iter().cloned());
        files
    };
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let fmu = args.out.join(format!("{}.fmu", md.model_identifier));
    let binary = std::fs::read(&lib).map_err(|e| format!("{}: {e}", lib.display()))?;
    archive::write(&fmu, &md.model_identifier, &xml, args.platform, &binary, &documentation(docs::Standard::Fmi2))?;
    package_fmi3(args, &lib, &md.model_identifier, &binary, &documentation(docs::Standard::Fmi3))?;
    Ok((fmu, md))
}

/// Writes `fmi3/<modelIdentifier>.fmu` beside the 2.0 archive: the same library (which exports
/// the FMI 3.0 functions too) under `binaries/<arch>-<sys>/`, the 3.0 `modelDescription.xml` it
/// writes, and its documentation (the 2.0 archive's, in 3.0 terms).
fn package_fmi3(
    args: &Args,
    lib: &Path,
    model_identifier: &str,
    binary: &[u8],
    documentation: &[(String, Vec<u8>)],
) -> Result<(), String> {
    let xml = description::fmi3_from_library(lib)?;
    if !xml.contains(&format!("<CoSimulation modelIdentifier=\"{model_identifier}\"")) {
        return Err(format!("the FMI 3.0 description of {} names another model identifier", lib.display()));
    }
    let tuple = platform::fmi3_tuple(&args.triple)
        .ok_or(format!("no FMI 3.0 platform tuple for the target {}", args.triple))?;
    let dir = args.out.join("fmi3");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let fmu = dir.join(format!("{model_identifier}.fmu"));
    let binary_name = format!("binaries/{tuple}/{model_identifier}.{}", args.platform.suffix());
    archive::write_with_binary(&fmu, &xml, &binary_name, binary, documentation)?;
    println!("wrote {} (binaries/{tuple})", fmu.display());
    Ok(())
}

/// Writes the SSP archive of every system whose FMUs are all in `packaged`;
/// false if one failed.
fn package_systems(out: &Path, packaged: &[(PathBuf, description::Description)]) -> bool {
    let mut ok = true;
    for system in systems::all() {
        let missing: Vec<_> = system
            .instances
            .iter()
            .map(|i| i.model)
            .filter(|m| !packaged.iter().any(|(_, md)| md.model_identifier == *m))
            .collect();
        if !missing.is_empty() {
            println!("skipped {}.ssp: {} not packaged in this run", system.name, missing.join(", "));
            continue;
        }
        match ssp::write(out, &system, packaged) {
            Ok(path) => println!("wrote {}", path.display()),
            Err(e) => {
                eprintln!("package-fmus: {}.ssp: {e}", system.name);
                ok = false;
            }
        }
    }
    ok
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(Command::Package(a)) => a,
        Ok(Command::Wiring) => {
            print!("{}", systems::wiring_json());
            return ExitCode::SUCCESS;
        }
        Ok(Command::Merge { out, inputs }) => {
            return match merge::merge(&out, &inputs) {
                Ok(platforms) => {
                    println!("wrote {} ({})", out.display(), platforms.join(", "));
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("package-fmus merge: {e}");
                    ExitCode::FAILURE
                }
            };
        }
        Err(e) => {
            eprintln!("package-fmus: {e}");
            return ExitCode::from(2);
        }
    };
    let mut failed = false;
    let mut packaged = Vec::new();
    for crate_dir in &args.crates {
        match package(&args, crate_dir) {
            Ok((fmu, md)) => {
                println!("wrote {} (binaries/{})", fmu.display(), args.platform);
                packaged.push((fmu, md));
            }
            Err(e) => {
                eprintln!("package-fmus: {}: {e}", crate_dir.display());
                failed = true;
            }
        }
    }
    if !package_systems(&args.out, &packaged) {
        failed = true;
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
