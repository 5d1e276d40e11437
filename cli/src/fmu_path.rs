//! Where a command's FMU comes from when `--fmu` is not given (and the
//! RsddpgController.fmu template, [`resolve_controller`]); shared by
//! every subcommand that takes `--fmu`.
//!
//! The default is `target/fmu/QuadrotorAttitude.fmu` under the workspace:
//! the nearest ancestor of the current directory that is the rsddpg
//! workspace, else the workspace the running `rsddpg` binary was built in
//! (so the commands work from any directory). One of the workspace's own
//! FMUs that is missing is built ([`OWN_FMUS`]: `cargo xtask fmu`, or
//! `tools/pythonfmu/build.sh` for the pythonfmu example), under a file lock
//! so that two commands never build it at once; otherwise the error says
//! how to build it. [`open`] opens an FMU with the tool's instance options
//! and makes a pythonfmu FMU's libpython global first.

use anyhow::{bail, Context, Result};
use rsddpg_harness::{Fmu, InstanceOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The packaged FMU's path relative to the workspace root.
pub const DEFAULT_FMU: &str = "target/fmu/QuadrotorAttitude.fmu";

/// The controller FMU template's path relative to the workspace root
/// (`cargo xtask fmu` builds it beside the plant; law pd).
pub const DEFAULT_CONTROLLER_FMU: &str = "target/fmu/RsddpgController.fmu";

/// The workspace's own FMUs (file names under `target/fmu/`) and the
/// command, run at the workspace root, that builds each.
pub const OWN_FMUS: &[(&str, &[&str])] = &[
    ("QuadrotorAttitude.fmu", &["cargo", "xtask", "fmu"]),
    ("RsddpgController.fmu", &["cargo", "xtask", "fmu"]),
    ("ServoMotor.fmu", &["cargo", "xtask", "fmu"]),
    (
        "MassSpringDamper.fmu",
        &["bash", "tools/pythonfmu/build.sh", "MassSpringDamper"],
    ),
    (
        "CoupledLags.fmu",
        &["bash", "tools/pythonfmu/build.sh", "CoupledLags"],
    ),
    (
        "CartPole.fmu",
        &["bash", "tools/pythonfmu/build.sh", "CartPole"],
    ),
    (
        "HeatedTank.fmu",
        &["bash", "tools/pythonfmu/build.sh", "HeatedTank"],
    ),
    (
        "InverseResponse.fmu",
        &["bash", "tools/pythonfmu/build.sh", "InverseResponse"],
    ),
];

/// Returns `explicit` if given (it must exist), else the default FMU,
/// building it first if needed.
pub fn resolve(explicit: Option<&Path>) -> Result<PathBuf> {
    resolve_packaged(explicit, DEFAULT_FMU, "--fmu")
}

/// As [`resolve`], for the RsddpgController.fmu template that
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
    build_if_missing(path, root, flag)
}

/// A task file's FMU: `explicit` (`--fmu`) if given, else `named` (the
/// task's `fmu`, relative to its file); one of the workspace's own FMUs
/// (`target/fmu/*.fmu`, [`OWN_FMUS`]) is built when missing.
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
    if own.is_none() || builder(named).is_none() {
        bail!(
            "the task's FMU {} does not exist (pass --fmu PATH or fix the task's \"fmu\")",
            named.display()
        );
    }
    build_if_missing(named.to_owned(), root, "--fmu")
}

/// The command that builds `path` if it is one of [`OWN_FMUS`].
fn builder(path: &Path) -> Option<&'static [&'static str]> {
    let name = path.file_name()?.to_str()?;
    OWN_FMUS.iter().find(|(n, _)| *n == name).map(|(_, c)| *c)
}

fn build_if_missing(path: PathBuf, root: Option<PathBuf>, flag: &str) -> Result<PathBuf> {
    if path.is_file() {
        return Ok(path);
    }
    let shown = path.display().to_string();
    let Some(cmd) = builder(&path) else {
        bail!("no FMU at {shown}; pass {flag} PATH");
    };
    let how = cmd.join(" ");
    let Some(root) = root else {
        bail!(
            "no FMU at {shown}; build it in the rsddpg workspace with `{how}` or pass {flag} PATH"
        );
    };
    let dir = path.parent().expect("a file under target/fmu");
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    // One build at a time across processes: a second command waits for the
    // first and then finds the FMU.
    let _lock = lock(&dir.join(".build.lock"))?;
    if path.is_file() {
        return Ok(path);
    }
    eprintln!("{shown} is missing: building it with `{how}` ...");
    let program = match cmd[0] {
        "cargo" => std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()),
        other => other.into(),
    };
    // The build's own output (xtask prints the paths it wrote) goes to our
    // stderr: stdout belongs to the command's result (`--json` prints JSON
    // and nothing else there).
    let status = Command::new(program)
        .args(&cmd[1..])
        .current_dir(&root)
        .stdout(std::io::stderr())
        .status()
        .with_context(|| format!("running `{how}` in {}", root.display()))?;
    if !status.success() {
        bail!("`{how}` failed ({status}); fix the build or pass {flag} PATH");
    }
    if !path.is_file() {
        bail!("`{how}` succeeded but wrote no {shown}; pass {flag} PATH");
    }
    Ok(path)
}

/// An exclusive lock on `path` (created if missing), held until dropped.
fn lock(path: &Path) -> Result<std::fs::File> {
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    f.lock()
        .with_context(|| format!("locking {}", path.display()))?;
    Ok(f)
}

/// Opens the .fmu at `path` with the command line's instance options:
/// `RSDDPG_FMU_LOG=1` (any value but empty or `0`) echoes every message
/// the FMU logs to stderr, with the FMU's loggingOn on (some FMUs, e.g.
/// pythonfmu's, log nothing without it). (The harness library reads no
/// environment variable; this is where the tool turns the option on.)
///
/// A binary that expects its host to provide the CPython C API (a
/// pythonfmu FMU) is opened after making a libpython global
/// ([`rsddpg_harness::fmu::preload_global`]): `$RSDDPG_LIBPYTHON` if set,
/// else the shared libpython of the workspace's `.venv-pythonfmu` python
/// (the one `tools/pythonfmu/build.sh` builds with), else of `python3`.
pub fn open(path: &Path) -> Result<Fmu> {
    let log = std::env::var_os("RSDDPG_FMU_LOG").is_some_and(|v| !v.is_empty() && v != "0");
    let options = InstanceOptions {
        echo_log: log,
        logging_on: log,
        ..InstanceOptions::default()
    };
    let fmu = match Fmu::open(path) {
        Err(rsddpg_harness::Error::LoadLibrary { message, .. })
            if rsddpg_harness::fmu::needs_host_python(&message) =>
        {
            let lib = libpython().with_context(|| {
                format!(
                    "{} is a pythonfmu FMU: it needs a shared libpython (set RSDDPG_LIBPYTHON)",
                    path.display()
                )
            })?;
            rsddpg_harness::fmu::preload_global(&lib)
                .with_context(|| format!("loading {}", lib.display()))?;
            eprintln!(
                "{}: loaded {} for its CPython calls",
                path.display(),
                lib.display()
            );
            Fmu::open(path)
        }
        other => other,
    };
    Ok(fmu
        .with_context(|| format!("opening {}", path.display()))?
        .with_instance_options(options))
}

/// The shared libpython to preload for a pythonfmu FMU (see [`open`]).
fn libpython() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("RSDDPG_LIBPYTHON") {
        return Ok(p.into());
    }
    let venv = workspace_root()
        .map(|r| r.join(".venv-pythonfmu/bin/python"))
        .filter(|p| p.is_file());
    let python = venv.unwrap_or_else(|| "python3".into());
    let out = Command::new(&python)
        .args([
            "-c",
            "import os, sysconfig as s; \
             print(os.path.join(s.get_config_var('LIBDIR') or '', s.get_config_var('INSTSONAME') or '') \
             if s.get_config_var('Py_ENABLE_SHARED') else '')",
        ])
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    let lib = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    if !out.status.success() || !lib.is_file() {
        bail!("{} has no shared libpython", python.display());
    }
    Ok(lib)
}

/// The rsddpg workspace root: the nearest ancestor of the current directory
/// holding both `Cargo.toml` and `xtask/`, else the nearest such ancestor of
/// the running executable (`target/release/rsddpg` run from elsewhere).
pub fn workspace_root() -> Option<PathBuf> {
    let is_root = |d: &Path| d.join("Cargo.toml").is_file() && d.join("xtask").is_dir();
    let cwd = std::env::current_dir().ok()?;
    if let Some(d) = cwd.ancestors().find(|d| is_root(d)) {
        return Some(d.to_owned());
    }
    let exe = std::env::current_exe().ok()?;
    let found = exe.ancestors().skip(1).find(|d| is_root(d));
    found.map(Path::to_owned)
}

/// `--fmu-thread-safe`, when given (set once, by `main`).
static THREAD_SAFE: std::sync::OnceLock<Option<bool>> = std::sync::OnceLock::new();

/// Records `--fmu-thread-safe yes|no` (None: not given).
pub fn set_thread_safe_override(v: Option<bool>) {
    let _ = THREAD_SAFE.set(v);
}

/// Whether `fmu`'s instances may run on several threads at once, and why:
/// `--fmu-thread-safe`, else the task file's `thread_safe`, else yes for
/// the project's own FMUs (their generationTool is `rsddpg-…`: no global
/// state, tested threaded) and no for any other (FMI promises nothing; many
/// exported FMUs keep process-global state).
pub fn thread_safe(fmu: &Fmu, task_key: Option<bool>) -> (bool, &'static str) {
    if let Some(v) = THREAD_SAFE.get().copied().flatten() {
        return (v, "--fmu-thread-safe");
    }
    if let Some(v) = task_key {
        return (v, "the task file's thread_safe");
    }
    let own = fmu
        .model_description()
        .generation_tool
        .as_deref()
        .is_some_and(|t| t.starts_with("rsddpg-"));
    if own {
        (true, "one of the project's own FMUs")
    } else {
        (false, "not known to be thread-safe")
    }
}

/// The parallel workers to use for `requested` (0: one per core) on `fmu`:
/// `requested`, or 1 when the FMU is not known to be thread-safe (said once
/// on stderr when that changes anything).
pub fn workers(fmu: &Fmu, task_key: Option<bool>, requested: usize) -> usize {
    let (safe, why) = thread_safe(fmu, task_key);
    if safe || requested == 1 {
        return requested;
    }
    static SAID: std::sync::Once = std::sync::Once::new();
    SAID.call_once(|| {
        eprintln!(
            "note: {} is {why}: its instances run on one thread (FMI does not promise that \
             instances on several threads are independent); `\"thread_safe\": true` in the task \
             file or --fmu-thread-safe yes runs them in parallel",
            fmu.model_description().model_name
        )
    });
    1
}
