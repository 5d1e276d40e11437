//! Where this process is, for a supervisor that reports a crash: when the
//! environment variable `RSDDPG_BREADCRUMB` names a file, [`fmu`] and
//! [`at`] keep it holding the lines `fmu=<the FMU being run>` and
//! `at=<what runs now>` (a training episode, a block of evaluation runs),
//! and [`kept`] a third, `kept=<where what finished is>` (an evaluation's
//! partial runs file).
//! A process killed by a signal inside an FMU leaves no message of its own;
//! the supervisor (`rsddpg`'s, which re-runs each FMU command in a child
//! process) reads the file and says in one line what died where.
//!
//! Without the variable both calls are a load of a `OnceLock` and nothing
//! else; with it, one small rewrite of the file per call (an episode, a
//! block of runs: never per step).

use std::io::{Seek, SeekFrom, Write};
use std::sync::{Mutex, OnceLock};

/// The environment variable naming the breadcrumb file.
pub const ENV: &str = "RSDDPG_BREADCRUMB";

struct Crumbs {
    file: std::fs::File,
    fmu: String,
    at: String,
    kept: String,
}

fn crumbs() -> Option<&'static Mutex<Crumbs>> {
    static C: OnceLock<Option<Mutex<Crumbs>>> = OnceLock::new();
    C.get_or_init(|| {
        let path = std::env::var_os(ENV)?;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(true)
            .open(path)
            .ok()?;
        Some(Mutex::new(Crumbs {
            file,
            fmu: String::new(),
            at: String::new(),
            kept: String::new(),
        }))
    })
    .as_ref()
}

fn update(f: impl FnOnce(&mut Crumbs)) {
    let Some(m) = crumbs() else { return };
    let mut c = m.lock().unwrap_or_else(|p| p.into_inner());
    f(&mut c);
    let text = format!("fmu={}\nat={}\nkept={}\n", c.fmu, c.at, c.kept);
    let _ = c.file.set_len(0);
    let _ = c.file.seek(SeekFrom::Start(0));
    let _ = c.file.write_all(text.as_bytes());
}

/// Opens the breadcrumb file now, if the environment names one (so that
/// the caller may then remove the variable: a subprocess this one starts
/// is supervised on its own).
pub fn init() -> bool {
    crumbs().is_some()
}

/// Records the FMU this process runs (`what()` is called only when a
/// supervisor listens).
pub fn fmu(what: impl FnOnce() -> String) {
    if crumbs().is_some() {
        update(|c| c.fmu = what());
    }
}

/// Records what runs now.
pub fn at(what: impl FnOnce() -> String) {
    if crumbs().is_some() {
        update(|c| c.at = what());
    }
}

/// Records where what finished so far is kept (empty: nothing).
pub fn kept(what: impl FnOnce() -> String) {
    if crumbs().is_some() {
        update(|c| c.kept = what());
    }
}

/// A breadcrumb file read back; a field is empty when it was never set.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Crumb {
    /// The FMU the process ran.
    pub fmu: String,
    /// What it was running.
    pub at: String,
    /// Where what had finished is kept.
    pub kept: String,
}

/// Reads a breadcrumb file back (every field empty when it is missing).
pub fn read(path: &std::path::Path) -> Crumb {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let get = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_default()
            .to_owned()
    };
    Crumb {
        fmu: get("fmu="),
        at: get("at="),
        kept: get("kept="),
    }
}
