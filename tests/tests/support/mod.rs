//! Shared by the end-to-end tests: where the packaged FMU and the fmpy
//! python are, and SPEC §4's settling time.

#![allow(dead_code)]

use std::path::PathBuf;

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

/// SPEC §4 nominal initial state: (30°, −20°, 45°, 0, 0, 0).
pub fn nominal_x0() -> [f64; 6] {
    let d = std::f64::consts::PI / 180.0;
    [30.0 * d, -20.0 * d, 45.0 * d, 0.0, 0.0, 0.0]
}

/// SPEC §4 settling time: the first t after which ‖η(t)‖ stays ≤
/// max(0.02·‖η(0)‖, floor) until the end. `None` if it never settles
/// (the last sample is outside the band).
pub fn settling_time(t: &[f64], eta_norm: &[f64], floor: f64) -> Option<f64> {
    let band = (0.02 * eta_norm[0]).max(floor);
    let last_out = eta_norm.iter().rposition(|&e| e > band);
    match last_out {
        None => Some(t[0]),
        Some(i) if i + 1 < t.len() => Some(t[i + 1]),
        Some(_) => None,
    }
}
