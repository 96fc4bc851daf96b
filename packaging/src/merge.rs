//! `package-fmus merge`: one `.fmu` with the binaries of several, each
//! packaged on its own host (linux64 on Linux, win64 on Windows, ...).
//!
//! The inputs must be the same model: their `modelDescription.xml` must be
//! identical (the GUID is a hash of the interface, so a different GUID means
//! a different interface). A platform folder may come from several inputs
//! only with the same files and bytes. Every other file must be the same in
//! every input that has it (line endings aside, which a checkout on Windows
//! may change), except the third-party notice, whose platform sections are
//! joined: each platform's binary lists its own dependency tree.

use crate::archive::{self, Entry};
use crate::description;
use crate::notices;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use zip::CompressionMethod;

/// The notice's path inside an `.fmu`.
pub const NOTICE: &str = "documentation/licenses/THIRD-PARTY-NOTICES.md";

/// One file of an input archive.
struct File {
    name: String,
    bytes: Vec<u8>,
    mode: u32,
}

/// The files of the `.fmu` at `path`, in their order (folders left out).
fn read(path: &Path) -> Result<Vec<File>, String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).map_err(|e| err(&e))?).map_err(|e| err(&e))?;
    let mut files = Vec::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| err(&e))?;
        if entry.is_dir() {
            continue;
        }
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).map_err(|e| err(&e))?;
        let mode = entry.unix_mode().map_or(0o644, |m| m & 0o777);
        files.push(File { name: entry.name().to_string(), bytes, mode });
    }
    Ok(files)
}

/// The platform folder of a path inside an `.fmu` (`binaries/<platform>/...`).
fn platform_of(name: &str) -> Option<&str> {
    let rest = name.strip_prefix("binaries/")?;
    rest.split_once('/').map(|(platform, _)| platform)
}

fn normalised(bytes: &[u8]) -> Vec<u8> {
    String::from_utf8_lossy(bytes).replace("\r\n", "\n").into_bytes()
}

/// Joins the notices `(input, text)`: the first input's header, then every
/// platform's section once, sorted by platform.
fn merge_notices(notices: &[(&Path, String)]) -> Result<String, String> {
    let mut header = None;
    let mut sections: BTreeMap<String, (String, &Path)> = BTreeMap::new();
    for (input, notice) in notices {
        let (head, parts) = notices::sections(notice);
        if parts.is_empty() {
            return Err(format!("{}: {NOTICE} has no `{}<platform>` section", input.display(), notices::SECTION));
        }
        header.get_or_insert(head);
        for (platform, body) in parts {
            match sections.get(&platform) {
                Some((known, first)) if *known != body => {
                    return Err(format!(
                        "{} and {}: the {platform} sections of {NOTICE} differ",
                        first.display(),
                        input.display()
                    ))
                }
                Some(_) => {}
                None => {
                    sections.insert(platform, (body, input));
                }
            }
        }
    }
    let mut out = header.unwrap_or_default();
    for (body, _) in sections.values() {
        if !out.ends_with("\n\n") {
            out.push('\n');
        }
        out.push_str(body);
    }
    Ok(out)
}

/// Writes `out` with the binaries of every FMU in `inputs`; returns the
/// platform folders it holds.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<Vec<String>, String> {
    if inputs.len() < 2 {
        return Err("merge needs at least two .fmu files".into());
    }
    let archives: Vec<(&Path, Vec<File>)> =
        inputs.iter().map(|p| read(p).map(|files| (p.as_path(), files))).collect::<Result<_, _>>()?;
    let xml = common_description(&archives)?;
    let platforms = platform_folders(&archives)?;
    let Shared { others, notices } = shared_files(&archives)?;
    let notice = if notices.is_empty() { None } else { Some(merge_notices(&notices)?) };
    let mut entries = vec![Entry::text("modelDescription.xml", xml)];
    for (_, folder) in platforms.values() {
        for f in folder.values() {
            entries.push(Entry {
                name: &f.name,
                bytes: &f.bytes,
                mode: f.mode,
                compression: CompressionMethod::Deflated,
            });
        }
    }
    for (name, bytes, mode, _) in &others {
        entries.push(Entry { mode: *mode, ..Entry::text(name, bytes) });
    }
    if let Some(notice) = &notice {
        entries.push(Entry::text(NOTICE, notice.as_bytes()));
    }
    archive::write_zip(out, &entries)?;
    Ok(platforms.into_keys().collect())
}

/// The `modelDescription.xml` the inputs `archives` share: they must be the same model, with
/// identical descriptions.
fn common_description<'a>(archives: &'a [(&'a Path, Vec<File>)]) -> Result<&'a [u8], String> {
    let mut reference: Option<(&Path, &[u8], String)> = None;
    for (input, files) in archives {
        let xml = files
            .iter()
            .find(|f| f.name == "modelDescription.xml")
            .ok_or(format!("{}: no modelDescription.xml", input.display()))?;
        let text =
            std::str::from_utf8(&xml.bytes).map_err(|e| format!("{}: modelDescription.xml: {e}", input.display()))?;
        let guid = description::parse(text).map_err(|e| format!("{}: {e}", input.display()))?.guid;
        match &reference {
            None => reference = Some((input, &xml.bytes, guid)),
            Some((first, bytes, first_guid)) => {
                if *first_guid != guid {
                    return Err(format!(
                        "{} (GUID {first_guid}) and {} (GUID {guid}) are different models: their modelDescription.xml differ",
                        first.display(),
                        input.display()
                    ));
                }
                if *bytes != xml.bytes.as_slice() {
                    return Err(format!(
                        "{} and {}: modelDescription.xml differ though the GUID {guid} is the same",
                        first.display(),
                        input.display()
                    ));
                }
            }
        }
    }
    let (_, xml, _) = reference.ok_or("no input")?;
    Ok(xml)
}

/// The files of one platform folder, by path.
type Folder<'a> = BTreeMap<&'a str, &'a File>;

/// The platform folders of `archives` by platform, each with the input it is taken from: the
/// first input that has it; a later one must hold the very same files. At least one is required.
fn platform_folders<'a>(
    archives: &'a [(&'a Path, Vec<File>)],
) -> Result<BTreeMap<String, (&'a Path, Folder<'a>)>, String> {
    let mut platforms: BTreeMap<String, (&Path, Folder)> = BTreeMap::new();
    for (input, files) in archives {
        let mut own: BTreeMap<String, Folder> = BTreeMap::new();
        for f in files {
            if let Some(platform) = platform_of(&f.name) {
                own.entry(platform.to_string()).or_default().insert(f.name.as_str(), f);
            }
        }
        for (platform, folder) in own {
            match platforms.get(&platform) {
                None => {
                    platforms.insert(platform, (input, folder));
                }
                Some((first, known)) => {
                    let same = known.len() == folder.len()
                        && known.iter().zip(&folder).all(|((a, fa), (b, fb))| a == b && fa.bytes == fb.bytes);
                    if !same {
                        return Err(format!(
                            "binaries/{platform} is in {} and in {} with different content",
                            first.display(),
                            input.display()
                        ));
                    }
                }
            }
        }
    }
    if platforms.is_empty() {
        return Err("no input has a binaries/<platform> folder".into());
    }
    Ok(platforms)
}

/// The files outside the platform folders and the description, gathered over all inputs.
struct Shared<'a> {
    /// Every file but the notice, once: `(name, bytes, mode, first input that has it)`.
    others: Vec<(&'a str, &'a [u8], u32, &'a Path)>,
    /// The notice of every input that has one: `(input, text)`.
    notices: Vec<(&'a Path, String)>,
}

/// The files of `archives` outside the platform folders and the description: each must be the
/// same wherever it is (line endings aside), but the notice, whose sections are joined later.
fn shared_files<'a>(archives: &'a [(&'a Path, Vec<File>)]) -> Result<Shared<'a>, String> {
    let mut others: Vec<(&str, &[u8], u32, &Path)> = Vec::new();
    let mut notices = Vec::new();
    for (input, files) in archives {
        for f in files.iter().filter(|f| platform_of(&f.name).is_none() && f.name != "modelDescription.xml") {
            if f.name == NOTICE {
                notices.push((*input, String::from_utf8_lossy(&f.bytes).into_owned()));
                continue;
            }
            match others.iter().find(|(name, ..)| *name == f.name) {
                None => others.push((&f.name, &f.bytes, f.mode, input)),
                Some((_, bytes, _, first)) if normalised(bytes) != normalised(&f.bytes) => {
                    return Err(format!("{}: {} differs from the one in {}", input.display(), f.name, first.display()))
                }
                Some(_) => {}
            }
        }
    }
    Ok(Shared { others, notices })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The description of a model M without variables, with the GUID {1}.
    fn xml() -> String {
        use model_description::*;
        let md = ModelDescription {
            model_name: "M".into(),
            description: "a model".into(),
            author: String::new(),
            version: "1".into(),
            copyright: String::new(),
            license: String::new(),
            generation_tool: "a test".into(),
            co_simulation: CoSimulationCapabilities {
                model_identifier: "M".into(),
                can_handle_variable_communication_step_size: true,
                can_get_and_set_fmu_state: true,
                can_serialize_fmu_state: true,
            },
            model_exchange: None,
            log_categories: Vec::new(),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
            variables: Vec::new(),
        };
        to_xml(&md).replace(&content_guid(&md), "{1}")
    }

    fn scratch(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("packaging-merge-{}-{name}", std::process::id()))
    }

    fn notice(platform: &str) -> String {
        format!("# Third-party notices: M.fmu\n\nintro\n\n{}{platform} (target t)\n\n| a |\n\n", notices::SECTION)
    }

    fn fmu(name: &str, xml: &str, binaries: &[(&str, &[u8])], doc: &str, notice: &str) -> PathBuf {
        let path = scratch(name);
        let mut entries = vec![Entry::text("modelDescription.xml", xml.as_bytes())];
        entries.extend(binaries.iter().map(|(n, b)| Entry { mode: 0o755, ..Entry::text(n, b) }));
        entries.push(Entry::text("documentation/index.html", doc.as_bytes()));
        entries.push(Entry::text(NOTICE, notice.as_bytes()));
        archive::write_zip(&path, &entries).unwrap();
        path
    }

    fn names(path: &Path) -> Vec<String> {
        let zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
        zip.file_names().map(str::to_string).collect()
    }

    #[test]
    fn binaries_of_several_hosts_are_joined_with_their_notices() {
        let xml = xml();
        let linux = fmu("l.fmu", &xml, &[("binaries/linux64/M.so", b"elf")], "<p/>\n", &notice("linux64"));
        let windows = fmu("w.fmu", &xml, &[("binaries/win64/M.dll", b"pe")], "<p/>\r\n", &notice("win64"));
        let again = fmu("l2.fmu", &xml, &[("binaries/linux64/M.so", b"elf")], "<p/>\n", &notice("linux64"));
        let out = scratch("merged.fmu");
        let platforms = merge(&out, &[linux.clone(), windows.clone(), again.clone()]).unwrap();
        assert_eq!(platforms, ["linux64", "win64"]);
        assert_eq!(
            names(&out),
            [
                "modelDescription.xml",
                "binaries/linux64/M.so",
                "binaries/win64/M.dll",
                "documentation/index.html",
                NOTICE
            ]
        );
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
        let mut text = String::new();
        zip.by_name(NOTICE).unwrap().read_to_string(&mut text).unwrap();
        let (header, parts) = notices::sections(&text);
        assert!(header.starts_with("# Third-party notices: M.fmu"));
        assert_eq!(parts.iter().map(|(p, _)| p.as_str()).collect::<Vec<_>>(), ["linux64", "win64"]);
        assert_eq!(zip.by_name("binaries/win64/M.dll").unwrap().unix_mode().map(|m| m & 0o777), Some(0o755));
        for p in [linux, windows, again, out] {
            std::fs::remove_file(p).unwrap();
        }
    }

    #[test]
    fn different_models_or_clashing_binaries_are_refused() {
        let xml = xml();
        let linux = fmu("a.fmu", &xml, &[("binaries/linux64/M.so", b"elf")], "<p/>", &notice("linux64"));
        let other_xml = xml.replace("{1}", "{2}");
        let other = fmu("b.fmu", &other_xml, &[("binaries/win64/M.dll", b"pe")], "<p/>", &notice("win64"));
        let clash = fmu("c.fmu", &xml, &[("binaries/linux64/M.so", b"elf2")], "<p/>", &notice("linux64"));
        let extra = fmu(
            "d.fmu",
            &xml,
            &[("binaries/linux64/M.so", b"elf"), ("binaries/linux64/x.so", b"")],
            "<p/>",
            &notice("linux64"),
        );
        let doc = fmu("e.fmu", &xml, &[("binaries/win64/M.dll", b"pe")], "<h1/>", &notice("win64"));
        let out = scratch("refused.fmu");
        let e = merge(&out, &[linux.clone(), other.clone()]).unwrap_err();
        assert!(e.contains("GUID {1}") && e.contains("GUID {2}"), "{e}");
        let e = merge(&out, &[linux.clone(), clash.clone()]).unwrap_err();
        assert!(e.contains("binaries/linux64") && e.contains("different content"), "{e}");
        let e = merge(&out, &[linux.clone(), extra.clone()]).unwrap_err();
        assert!(e.contains("different content"), "{e}");
        let e = merge(&out, &[linux.clone(), doc.clone()]).unwrap_err();
        assert!(e.contains("documentation/index.html"), "{e}");
        assert!(merge(&out, std::slice::from_ref(&linux)).is_err());
        assert!(!out.exists());
        for p in [linux, other, clash, extra, doc] {
            std::fs::remove_file(p).unwrap();
        }
    }
}
