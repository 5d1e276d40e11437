//! Shared by the CLI end-to-end tests.

use std::path::PathBuf;

/// The packaged FMU: `RSDDPG_FMU` (set by `cargo xtask test`) or the
/// workspace's `target/fmu/QuadrotorAttitude.fmu`.
pub fn fmu() -> PathBuf {
    let p = std::env::var_os("RSDDPG_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/QuadrotorAttitude.fmu")
        });
    assert!(
        p.is_file(),
        "{} missing: run `cargo xtask fmu`",
        p.display()
    );
    p
}
