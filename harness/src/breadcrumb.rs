//! Where this process is, for a supervisor that reports a crash: when the
//! environment variable `RSDDPG_BREADCRUMB` names a file, [`fmu`] and
//! [`at`] keep it holding two lines, `fmu=<the FMU being run>` and
//! `at=<what runs now>` (a training episode, a block of evaluation runs).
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
        }))
    })
    .as_ref()
}

fn update(f: impl FnOnce(&mut Crumbs)) {
    let Some(m) = crumbs() else { return };
    let mut c = m.lock().unwrap_or_else(|p| p.into_inner());
    f(&mut c);
    let text = format!("fmu={}\nat={}\n", c.fmu, c.at);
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

/// Reads a breadcrumb file back: (fmu, at), empty when missing.
pub fn read(path: &std::path::Path) -> (String, String) {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let get = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_default()
            .to_owned()
    };
    (get("fmu="), get("at="))
}
