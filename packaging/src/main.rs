//! `package-fmus`: writes one `.fmu` archive per built FMU library.
//!
//! ```text
//! package-fmus --lib-dir target/release --out dist fmu-plant [fmu-controller ...]
//! ```
//!
//! For each FMU crate folder named on the command line it loads the crate's
//! release library, asks the binary for its own `modelDescription.xml`
//! (exported as `fmi2rsModelDescription`), renders `documentation/index.html`
//! from the crate's `doc/model.html` and the variable table of that
//! description, and zips `<modelIdentifier>.fmu` with
//! `binaries/linux64/<modelIdentifier>.so`.
//!
//! Then it writes `<system>.ssp` (SSP 1.0, see `ssp`) for every system of
//! `systems` whose FMUs were all packaged in this run, with those very FMUs
//! inside; a system whose FMUs were not all named is skipped with a note.

mod archive;
mod description;
mod docs;
mod ssp;
mod systems;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

struct Args {
    lib_dir: PathBuf,
    out: PathBuf,
    crates: Vec<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut lib_dir = PathBuf::from("target/release");
    let mut out = PathBuf::from("dist");
    let mut crates = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--lib-dir" => lib_dir = args.next().ok_or("--lib-dir needs a folder")?.into(),
            "--out" => out = args.next().ok_or("--out needs a folder")?.into(),
            "-h" | "--help" => {
                return Err("usage: package-fmus [--lib-dir target/release] [--out dist] CRATE_DIR...".into())
            }
            _ => crates.push(PathBuf::from(a)),
        }
    }
    if crates.is_empty() {
        return Err("name at least one FMU crate folder (e.g. fmu-plant)".into());
    }
    Ok(Args { lib_dir, out, crates })
}

/// The library cargo builds for the crate in `crate_dir`: `lib<name>.so`
/// with the crate's `[lib] name`, read from its Cargo.toml.
fn library_path(lib_dir: &Path, crate_dir: &Path) -> Result<PathBuf, String> {
    let manifest = std::fs::read_to_string(crate_dir.join("Cargo.toml"))
        .map_err(|e| format!("{}: {e}", crate_dir.join("Cargo.toml").display()))?;
    let mut in_lib = false;
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_lib = line == "[lib]";
        } else if in_lib && line.starts_with("name") {
            if let Some(name) = line.split('"').nth(1) {
                return Ok(lib_dir.join(format!("lib{name}.so")));
            }
        }
    }
    Err(format!("{}: no [lib] name", crate_dir.display()))
}

/// Writes the `.fmu` of the crate in `crate_dir`; returns its path and description.
fn package(args: &Args, crate_dir: &Path) -> Result<(PathBuf, description::Description), String> {
    let lib = library_path(&args.lib_dir, crate_dir)?;
    let xml = description::from_library(&lib)?;
    let md = description::parse(&xml)?;
    let prose_path = crate_dir.join("doc/model.html");
    let prose = std::fs::read_to_string(&prose_path).map_err(|e| format!("{}: {e}", prose_path.display()))?;
    let html = docs::render(&md, &prose);
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let fmu = args.out.join(format!("{}.fmu", md.model_identifier));
    let binary = std::fs::read(&lib).map_err(|e| format!("{}: {e}", lib.display()))?;
    archive::write(&fmu, &md.model_identifier, &xml, &binary, &html)?;
    Ok((fmu, md))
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
        Ok(a) => a,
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
                println!("wrote {}", fmu.display());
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
