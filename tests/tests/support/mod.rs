//! Shared by the end-to-end tests: where the packaged FMU and the fmpy
//! python are. (The task's definitions, settling time and the nominal
//! state among them, are the `rsddpg-task` crate's.)

#![allow(dead_code)]

use std::path::PathBuf;

pub mod msd;

/// The workspace root.
pub fn root() -> PathBuf {
    std::env::var_os("RSDDPG_ROOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".."))
}

/// The packaged QuadrotorAttitude.fmu ([`rsddpg_fixtures::plant_fmu`]:
/// `RSDDPG_FMU`, else the workspace's `target/fmu/QuadrotorAttitude.fmu`,
/// built when missing).
pub fn quadrotor_fmu() -> PathBuf {
    rsddpg_fixtures::plant_fmu()
}

/// A python with fmpy: `RSDDPG_PYTHON`, else `<root>/.venv/bin/python`.
/// Panics with instructions when neither exists. Tests that need it are
/// `#[ignore = "needs Python with fmpy: run by cargo xtask test"]`
/// (`cargo xtask test` runs them with `--include-ignored`).
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("RSDDPG_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = root().join(".venv/bin/python");
    assert!(
        venv.is_file(),
        "no python with fmpy: set RSDDPG_PYTHON or run `cargo xtask test` (it creates .venv)"
    );
    venv
}
