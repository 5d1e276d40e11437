//! Where the QuadrotorAttitude.fmu comes from when `--fmu` is not given.
//!
//! The default is `target/fmu/QuadrotorAttitude.fmu` under the workspace (or
//! the current directory). When it is missing and we are inside the rsddpg
//! workspace, it is built with `cargo xtask fmu`; otherwise the error says
//! how to build it.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The packaged FMU's path relative to the workspace root.
pub const DEFAULT_FMU: &str = "target/fmu/QuadrotorAttitude.fmu";

/// Returns `explicit` if given (it must exist), else the default FMU,
/// building it first if needed.
pub fn resolve(explicit: Option<&Path>) -> Result<PathBuf> {
    if let Some(p) = explicit {
        if !p.is_file() {
            bail!("FMU {} does not exist", p.display());
        }
        return Ok(p.to_owned());
    }
    let root = workspace_root();
    let path = root.as_deref().unwrap_or(Path::new(".")).join(DEFAULT_FMU);
    if path.is_file() {
        return Ok(path);
    }
    let Some(root) = root else {
        bail!(
            "no FMU at {DEFAULT_FMU}; build it in the rsddpg workspace with `cargo xtask fmu` or pass --fmu PATH"
        );
    };
    eprintln!(
        "{} is missing: building it with `cargo xtask fmu` ...",
        path.display()
    );
    let status = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
        .args(["xtask", "fmu"])
        .current_dir(&root)
        .status()
        .context("running `cargo xtask fmu`")?;
    if !status.success() || !path.is_file() {
        bail!("`cargo xtask fmu` failed; fix the build or pass --fmu PATH");
    }
    Ok(path)
}

/// The rsddpg workspace root: the nearest ancestor of the current directory
/// holding both `Cargo.toml` and `xtask/`.
fn workspace_root() -> Option<PathBuf> {
    let cwd = std::env::current_dir().ok()?;
    cwd.ancestors()
        .find(|d| d.join("Cargo.toml").is_file() && d.join("xtask").is_dir())
        .map(Path::to_owned)
}
