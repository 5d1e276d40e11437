//! Where the QuadrotorAttitude.fmu comes from when `--fmu` is not given
//! (and the AttitudeController.fmu template, [`resolve_controller`]).
//!
//! The default is `target/fmu/QuadrotorAttitude.fmu` under the workspace (or
//! the current directory). When it is missing and we are inside the rsddpg
//! workspace, it is built with `cargo xtask fmu`; otherwise the error says
//! how to build it. [`open`] opens it with the tool's instance options.

use anyhow::{bail, Context, Result};
use rsddpg_harness::{Fmu, InstanceOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The packaged FMU's path relative to the workspace root.
pub const DEFAULT_FMU: &str = "target/fmu/QuadrotorAttitude.fmu";

/// The controller FMU template's path relative to the workspace root
/// (`cargo xtask fmu` builds it beside the plant; law pd).
pub const DEFAULT_CONTROLLER_FMU: &str = "target/fmu/AttitudeController.fmu";

/// Returns `explicit` if given (it must exist), else the default FMU,
/// building it first if needed.
pub fn resolve(explicit: Option<&Path>) -> Result<PathBuf> {
    resolve_packaged(explicit, DEFAULT_FMU, "--fmu")
}

/// As [`resolve`], for the AttitudeController.fmu template that
/// `rsddpg export-fmu` / `export-ssp` copy the controller binary from.
pub fn resolve_controller(explicit: Option<&Path>) -> Result<PathBuf> {
    resolve_packaged(explicit, DEFAULT_CONTROLLER_FMU, "--controller-template")
}

fn resolve_packaged(explicit: Option<&Path>, default: &str, flag: &str) -> Result<PathBuf> {
    if let Some(p) = explicit {
        if !p.is_file() {
            bail!("FMU {} does not exist", p.display());
        }
        return Ok(p.to_owned());
    }
    let root = workspace_root();
    let path = root.as_deref().unwrap_or(Path::new(".")).join(default);
    build_if_missing(path, root, default, flag)
}

/// A task file's FMU: `explicit` (`--fmu`) if given, else `named` (the
/// task's `fmu`, relative to its file); one of the workspace's own FMUs
/// (`target/fmu/*.fmu`) is built when missing.
pub fn resolve_task_fmu(explicit: Option<&Path>, named: &Path) -> Result<PathBuf> {
    if explicit.is_some() {
        return resolve_packaged(explicit, DEFAULT_FMU, "--fmu");
    }
    if named.is_file() {
        return Ok(named.to_owned());
    }
    let root = workspace_root();
    let own = root.as_ref().and_then(|r| {
        let dir = std::fs::canonicalize(r.join("target/fmu")).ok()?;
        let parent = std::fs::canonicalize(named.parent()?).ok()?;
        (parent == dir).then_some(())
    });
    if own.is_none() {
        bail!(
            "the task's FMU {} does not exist (pass --fmu PATH or fix the task's \"fmu\")",
            named.display()
        );
    }
    build_if_missing(
        named.to_owned(),
        root,
        &named.display().to_string(),
        "--fmu",
    )
}

fn build_if_missing(
    path: PathBuf,
    root: Option<PathBuf>,
    default: &str,
    flag: &str,
) -> Result<PathBuf> {
    if path.is_file() {
        return Ok(path);
    }
    let Some(root) = root else {
        bail!(
            "no FMU at {default}; build it in the rsddpg workspace with `cargo xtask fmu` or pass {flag} PATH"
        );
    };
    eprintln!(
        "{} is missing: building it with `cargo xtask fmu` ...",
        path.display()
    );
    // The build's own output (xtask prints the paths it wrote) goes to our
    // stderr: stdout belongs to the command's result (`--json` prints JSON
    // and nothing else there).
    let status = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
        .args(["xtask", "fmu"])
        .current_dir(&root)
        .stdout(std::io::stderr())
        .status()
        .context("running `cargo xtask fmu`")?;
    if !status.success() || !path.is_file() {
        bail!("`cargo xtask fmu` failed; fix the build or pass {flag} PATH");
    }
    Ok(path)
}

/// Opens the .fmu at `path` with the command line's instance options:
/// `RSDDPG_FMU_LOG=1` (any value but empty or `0`) echoes every message
/// the FMU logs to stderr, with the FMU's loggingOn on (some FMUs, e.g.
/// pythonfmu's, log nothing without it). (The harness library reads no
/// environment variable; this is where the tool turns the option on.)
pub fn open(path: &Path) -> Result<Fmu> {
    let log = std::env::var_os("RSDDPG_FMU_LOG").is_some_and(|v| !v.is_empty() && v != "0");
    let options = InstanceOptions {
        echo_log: log,
        logging_on: log,
        ..InstanceOptions::default()
    };
    Ok(Fmu::open(path)
        .with_context(|| format!("opening {}", path.display()))?
        .with_instance_options(options))
}

/// The rsddpg workspace root: the nearest ancestor of the current directory
/// holding both `Cargo.toml` and `xtask/`.
pub fn workspace_root() -> Option<PathBuf> {
    let cwd = std::env::current_dir().ok()?;
    cwd.ancestors()
        .find(|d| d.join("Cargo.toml").is_file() && d.join("xtask").is_dir())
        .map(Path::to_owned)
}
