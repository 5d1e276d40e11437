//! Shared by the CLI end-to-end tests.

use std::path::PathBuf;

/// The packaged FMU ([`rsddpg_fixtures::plant_fmu`]: `RSDDPG_FMU`, set by
/// `cargo xtask test`, else the workspace's
/// `target/fmu/QuadrotorAttitude.fmu`, built when missing).
pub fn fmu() -> PathBuf {
    rsddpg_fixtures::plant_fmu()
}
