//! Writing `ServoMotor.fmu`: `modelDescription.xml` (generated from the
//! variable table), `binaries/linux64/ServoMotor.so` and
//! `resources/README.txt`, written atomically (a temporary file beside the
//! target, then a rename), with fixed zip timestamps so the same library
//! gives the same bytes.

use std::io::Write;
use std::path::Path;

use crate::model_description::{model_description_xml, model_description_xml3, MODEL_IDENTIFIER};

/// The library's path inside the archive.
pub fn binary_entry() -> String {
    format!("binaries/linux64/{MODEL_IDENTIFIER}.so")
}

const README: &str = "\
ServoMotor FMU (FMI 2.0 or 3.0 Co-Simulation, as modelDescription.xml says:
the binary exports both), built from Rust by the rsddpg project
(`cargo xtask fmu`). A DC motor position servo: voltage saturation, command
dead zone, Coulomb friction with stiction, load torque input, sensor noise on
theta_meas / omega_meas. Variables, units and defaults: modelDescription.xml.
License: MIT OR Apache-2.0. The FMU needs no resource files.
";

/// The archive bytes around the library `so`.
pub fn fmu_bytes(so: &[u8]) -> Result<Vec<u8>, String> {
    fmu_bytes_for(so, 2)
}

/// The archive for FMI `version` 2 or 3: the same binary (it exports both
/// ABIs), the version's model description and binaries folder.
pub fn fmu_bytes_for(so: &[u8], version: u8) -> Result<Vec<u8>, String> {
    let (xml, binary) = match version {
        2 => (model_description_xml(), binary_entry()),
        3 => (
            model_description_xml3(),
            format!("binaries/x86_64-linux/{MODEL_IDENTIFIER}.so"),
        ),
        v => return Err(format!("FMI version {v}: 2 or 3")),
    };
    let write = || -> zip::result::ZipResult<Vec<u8>> {
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644);
        zip.start_file("modelDescription.xml", opts)?;
        zip.write_all(xml.as_bytes())?;
        zip.start_file(binary, opts.unix_permissions(0o755))?;
        zip.write_all(so)?;
        zip.start_file("resources/README.txt", opts)?;
        zip.write_all(README.as_bytes())?;
        Ok(zip.finish()?.into_inner())
    };
    write().map_err(|e| format!("writing the FMU archive: {e}"))
}

/// Writes [`fmu_bytes`] to `out` atomically: on error nothing is left at `out`.
pub fn write_fmu(out: &Path, so: &[u8]) -> Result<(), String> {
    write_fmu_for(out, so, 2)
}

/// [`write_fmu`] for FMI `version` 2 or 3.
pub fn write_fmu_for(out: &Path, so: &[u8], version: u8) -> Result<(), String> {
    let bytes = fmu_bytes_for(so, version)?;
    let dir = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let name = out
        .file_name()
        .ok_or_else(|| format!("{} is not a file path", out.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let r = std::fs::write(&tmp, &bytes).and_then(|()| std::fs::rename(&tmp, out));
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("writing {}: {e}", out.display()));
    }
    Ok(())
}
