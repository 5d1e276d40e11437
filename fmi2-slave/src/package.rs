//! Writing `.fmu` archives, once for every FMU crate and `cargo xtask fmu`:
//! `modelDescription.xml`, the library under its FMI version's binaries
//! folder, then resource files, deflated with fixed timestamps (the same
//! inputs give the same bytes), written atomically (a temporary file beside
//! the target, then a rename: on any error nothing is left at the target).

use std::io::{Read, Write};
use std::path::Path;

/// The library's path inside an FMI `version` (2 or 3) archive for Linux
/// x86-64: `binaries/linux64/ID.so` (2.0) or `binaries/x86_64-linux/ID.so`
/// (3.0).
pub fn binary_entry(model_identifier: &str, version: u8) -> Result<String, String> {
    match version {
        2 => Ok(format!("binaries/linux64/{model_identifier}.so")),
        3 => Ok(format!("binaries/x86_64-linux/{model_identifier}.so")),
        v => Err(format!("FMI version {v}: 2 or 3")),
    }
}

/// How an entry goes into an archive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry {
    /// Deflated, mode 0644.
    File,
    /// Deflated, mode 0755 (a shared library).
    Executable,
    /// Stored as it is, mode 0644 (an archive inside an archive, e.g. an
    /// FMU inside an SSP).
    Stored,
}

/// A zip archive of `entries` (path, bytes, how), in order, with fixed
/// timestamps: the same entries give the same bytes.
pub fn zip_archive(entries: &[(&str, &[u8], Entry)]) -> Result<Vec<u8>, String> {
    let write = || -> zip::result::ZipResult<Vec<u8>> {
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644);
        for &(path, bytes, how) in entries {
            let o = match how {
                Entry::File => opts,
                Entry::Executable => opts.unix_permissions(0o755),
                Entry::Stored => opts.compression_method(zip::CompressionMethod::Stored),
            };
            zip.start_file(path, o)?;
            zip.write_all(bytes)?;
        }
        Ok(zip.finish()?.into_inner())
    };
    write().map_err(|e| format!("writing the archive: {e}"))
}

/// The `.fmu` bytes: `model_description` as `modelDescription.xml`, the
/// library `so` at `binary` (executable), then each `(path, bytes)` of
/// `resources` under `resources/`, in order.
pub fn archive(
    model_description: &str,
    binary: &str,
    so: &[u8],
    resources: &[(&str, &[u8])],
) -> Result<Vec<u8>, String> {
    let paths: Vec<String> = resources
        .iter()
        .map(|(p, _)| format!("resources/{p}"))
        .collect();
    let mut entries = vec![
        (
            "modelDescription.xml",
            model_description.as_bytes(),
            Entry::File,
        ),
        (binary, so, Entry::Executable),
    ];
    entries.extend(
        paths
            .iter()
            .zip(resources)
            .map(|(p, (_, b))| (p.as_str(), *b, Entry::File)),
    );
    zip_archive(&entries)
}

/// Writes `bytes` to `out` through a temporary file beside it and a rename
/// (its folder made if missing): on any error nothing is left at `out`.
pub fn write_atomically(out: &Path, bytes: &[u8]) -> Result<(), String> {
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
    let r = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, out));
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("writing {}: {e}", out.display()));
    }
    Ok(())
}

/// The entry `name` of the archive at `fmu` (e.g. a packaged library, to
/// package it again around another model description).
pub fn read_entry(fmu: &Path, name: &str) -> Result<Vec<u8>, String> {
    let f = std::fs::File::open(fmu).map_err(|e| format!("opening {}: {e}", fmu.display()))?;
    let mut z = zip::ZipArchive::new(f)
        .map_err(|e| format!("{} is not a zip archive: {e}", fmu.display()))?;
    let mut entry = z
        .by_name(name)
        .map_err(|e| format!("{}: no {name}: {e}", fmu.display()))?;
    let mut bytes = Vec::new();
    entry
        .read_to_end(&mut bytes)
        .map_err(|e| format!("reading {name} from {}: {e}", fmu.display()))?;
    Ok(bytes)
}

/// The body of a packager binary's `main` once its arguments are read:
/// reads the library `so`, writes the archive `package` makes of it to
/// `out`, and prints `out` (or the error, and fails).
pub fn run_packager(
    so: &Path,
    out: &Path,
    package: impl FnOnce(&[u8]) -> Result<Vec<u8>, String>,
) -> std::process::ExitCode {
    let result = std::fs::read(so)
        .map_err(|e| format!("reading {}: {e}", so.display()))
        .and_then(|bytes| package(&bytes))
        .and_then(|archive| write_atomically(out, &archive));
    match result {
        Ok(()) => {
            println!("{}", out.display());
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_inputs_give_the_same_bytes_and_the_entries_read_back() {
        let a = archive("<x/>", "binaries/linux64/M.so", b"ELF", &[("R.txt", b"r")]).unwrap();
        let b = archive("<x/>", "binaries/linux64/M.so", b"ELF", &[("R.txt", b"r")]).unwrap();
        assert_eq!(a, b);
        let dir = std::env::temp_dir().join(format!("rsddpg-fmi2-package-{}", std::process::id()));
        let out = dir.join("sub/M.fmu");
        write_atomically(&out, &a).unwrap();
        assert_eq!(read_entry(&out, "binaries/linux64/M.so").unwrap(), b"ELF");
        assert_eq!(read_entry(&out, "resources/R.txt").unwrap(), b"r");
        assert_eq!(read_entry(&out, "modelDescription.xml").unwrap(), b"<x/>");
        assert!(read_entry(&out, "nope").unwrap_err().contains("no nope"));
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(binary_entry("M", 3).unwrap(), "binaries/x86_64-linux/M.so");
        assert!(binary_entry("M", 1).is_err());
    }
}
