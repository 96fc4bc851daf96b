//! The `.fmu` zip: deflate, forward slashes, no `./` prefix, fixed timestamps
//! (so the same build gives the same archive).

use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

pub fn write(fmu: &Path, model_identifier: &str, xml: &str, binary: &[u8], html: &str) -> Result<(), String> {
    let file = std::fs::File::create(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut zip = ZipWriter::new(file);
    let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    let entries: [(String, &[u8], u32); 3] = [
        ("modelDescription.xml".to_string(), xml.as_bytes(), 0o644),
        (format!("binaries/linux64/{model_identifier}.so"), binary, 0o755),
        ("documentation/index.html".to_string(), html.as_bytes(), 0o644),
    ];
    for (name, bytes, mode) in entries {
        zip.start_file(name.as_str(), options.unix_permissions(mode))
            .and_then(|_| zip.write_all(bytes).map_err(Into::into))
            .map_err(|e| format!("{}: {name}: {e}", fmu.display()))?;
    }
    zip.finish().map_err(|e| format!("{}: {e}", fmu.display()))?;
    Ok(())
}
