//! Test support: builds the C test FMUs (Dahlquist, FMI 2.0, c-fmu/; Decay3,
//! FMI 3.0, c-fmu3/) and packs .fmu archives, including deliberately broken
//! ones.

#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The directory with the C test FMU's sources.
pub fn c_fmu_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c-fmu")
}

/// The Dahlquist model description (the one in c-fmu/).
pub fn dahlquist_xml() -> String {
    std::fs::read_to_string(c_fmu_dir().join("modelDescription.xml")).unwrap()
}

/// Compiles c-fmu/dahlquist.c into `out` with the system C compiler
/// ($CC, else cc). `defines` are passed as -D flags.
pub fn compile_dahlquist(out: &Path, defines: &[&str]) {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let mut cmd = Command::new(&cc);
    cmd.args([
        "-std=c99",
        "-O2",
        "-shared",
        "-fPIC",
        "-fvisibility=hidden",
        "-o",
    ])
    .arg(out)
    .arg(c_fmu_dir().join("dahlquist.c"));
    for d in defines {
        cmd.arg(format!("-D{d}"));
    }
    cmd.arg("-lm");
    let status = cmd
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler '{cc}': {e} (set CC)"));
    assert!(status.success(), "compiling dahlquist.c failed");
}

/// Writes a zip archive at `path` with the given (name, bytes) entries.
pub fn write_zip(path: &Path, entries: &[(&str, Vec<u8>)]) {
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        z.start_file(*name, opts).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap();
}

/// Builds Dahlquist.fmu in `dir` (with the given model description and
/// compile-time defines) and returns its path.
pub fn dahlquist_fmu_with(dir: &Path, xml: &str, defines: &[&str]) -> PathBuf {
    let so = dir.join(format!("Dahlquist-{}.so", defines.join("-")));
    compile_dahlquist(&so, defines);
    let fmu = dir.join(format!("Dahlquist-{}.fmu", defines.join("-")));
    write_zip(
        &fmu,
        &[
            ("modelDescription.xml", xml.as_bytes().to_vec()),
            ("binaries/linux64/Dahlquist.so", std::fs::read(&so).unwrap()),
            ("resources/README", b"test resources\n".to_vec()),
        ],
    );
    fmu
}

/// The Decay3 (FMI 3.0) model description.
pub fn decay3_xml() -> String {
    std::fs::read_to_string(rsddpg_fixtures::decay3_dir().join("modelDescription.xml")).unwrap()
}

/// Builds Decay3.fmu (FMI 3.0) in `dir` with the given model description.
pub fn decay3_fmu_with(dir: &Path, xml: &str) -> PathBuf {
    rsddpg_fixtures::decay3_fmu(dir, Some(xml))
}

/// Builds the standard Decay3.fmu in `dir`.
pub fn decay3_fmu(dir: &Path) -> PathBuf {
    rsddpg_fixtures::decay3_fmu(dir, None)
}

/// Builds the standard Dahlquist.fmu in `dir`.
pub fn dahlquist_fmu(dir: &Path) -> PathBuf {
    dahlquist_fmu_with(dir, &dahlquist_xml(), &[])
}
