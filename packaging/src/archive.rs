//! The zip archives (`.fmu`, `.ssp`): forward slashes, no `./` prefix, fixed
//! timestamps (so the same build gives the same archive).

use crate::platform::Platform;
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// One file of an archive.
pub struct Entry<'a> {
    /// Path inside the archive.
    pub name: &'a str,
    pub bytes: &'a [u8],
    /// Unix permissions.
    pub mode: u32,
    pub compression: CompressionMethod,
}

impl<'a> Entry<'a> {
    /// A deflated, non-executable file.
    pub fn text(name: &'a str, bytes: &'a [u8]) -> Self {
        Entry { name, bytes, mode: 0o644, compression: CompressionMethod::Deflated }
    }

    /// A file that is stored as it is (an archive inside the archive).
    pub fn stored(name: &'a str, bytes: &'a [u8]) -> Self {
        Entry { name, bytes, mode: 0o644, compression: CompressionMethod::Stored }
    }
}

/// Writes `entries`, in their order, into a new zip file at `path`.
pub fn write_zip(path: &Path, entries: &[Entry]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = ZipWriter::new(file);
    for entry in entries {
        let options = SimpleFileOptions::default().compression_method(entry.compression).unix_permissions(entry.mode);
        zip.start_file(entry.name, options)
            .and_then(|_| zip.write_all(entry.bytes).map_err(Into::into))
            .map_err(|e| format!("{}: {}: {e}", path.display(), entry.name))?;
    }
    zip.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}

/// Writes the `.fmu`: model description, the binary for `platform`, then
/// `documentation` ((path inside the archive, bytes), in their order).
pub fn write(
    fmu: &Path,
    model_identifier: &str,
    xml: &str,
    platform: Platform,
    binary: &[u8],
    documentation: &[(String, Vec<u8>)],
) -> Result<(), String> {
    write_with_binary(fmu, xml, &platform.fmu_binary(model_identifier), binary, documentation)
}

/// Writes a `.fmu` whose binary is at `binary_name` inside the archive (the FMI 3.0 archive:
/// `binaries/<arch>-<sys>/<modelIdentifier>.<suffix>`); otherwise as [`write()`].
pub fn write_with_binary(
    fmu: &Path,
    xml: &str,
    binary_name: &str,
    binary: &[u8],
    documentation: &[(String, Vec<u8>)],
) -> Result<(), String> {
    let mut entries = vec![
        Entry::text("modelDescription.xml", xml.as_bytes()),
        Entry { mode: 0o755, ..Entry::text(binary_name, binary) },
    ];
    entries.extend(documentation.iter().map(|(name, bytes)| Entry::text(name, bytes)));
    write_zip(fmu, &entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    fn scratch(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("packaging-{}-{name}", std::process::id()))
    }

    #[test]
    fn entries_read_back_in_order_with_their_compression() {
        let path = scratch("entries.zip");
        write_zip(&path, &[Entry::text("a/b.xml", b"<a/>"), Entry::stored("c.fmu", b"PK..")]).unwrap();
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
        let names: Vec<_> = zip.file_names().map(str::to_string).collect();
        assert_eq!(zip.len(), 2, "{names:?}");
        let mut text = String::new();
        let mut first = zip.by_index(0).unwrap();
        assert_eq!((first.name(), first.compression()), ("a/b.xml", CompressionMethod::Deflated));
        first.read_to_string(&mut text).unwrap();
        assert_eq!(text, "<a/>");
        drop(first);
        let second = zip.by_index(1).unwrap();
        assert_eq!((second.name(), second.compression()), ("c.fmu", CompressionMethod::Stored));
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn the_same_entries_give_the_same_bytes() {
        let (a, b) = (scratch("same-a.zip"), scratch("same-b.zip"));
        for path in [&a, &b] {
            write_zip(path, &[Entry::text("x.ssd", b"<x/>")]).unwrap();
        }
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        for path in [a, b] {
            std::fs::remove_file(path).unwrap();
        }
    }
}
