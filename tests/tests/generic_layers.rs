//! The generic layers know no plant (issue #24): no quadrotor name appears
//! in the sources of the FMI slave machinery, the importer, the task crate,
//! the generic evaluation, the trainer, the controller crate's generic
//! modules or the controller FMU's. What is the quadrotor's lives in
//! `rsddpg-quadrotor`, `cli/src/quadrotor/`, the controller's `quadrotor`
//! module (its PD and cascade) and the controller FMU's (its fixed table),
//! [`PLANT_MODULES`]. The exceptions, [`ALLOWED`], are named here with
//! their reasons.

use std::path::{Path, PathBuf};

/// The crates checked, relative to the workspace root.
const GENERIC: [&str; 7] = [
    "fmi2-slave/src",
    "harness/src",
    "task/src",
    "eval/src",
    "trainer/src",
    "controller/src",
    "controller-fmu/src",
];

/// A plant's own module inside a generic crate, skipped.
const PLANT_MODULES: [&str; 2] = [
    "controller/src/quadrotor.rs",
    "controller-fmu/src/quadrotor.rs",
];

/// Lines allowed to name the quadrotor: (file, text the line contains).
/// The `rs-ddpg-residual` preset is the residual on the quadrotor's cascade
/// (docs/spec.md §3); a task's residual is `base_law` pid (`train
/// --residual FILE`), which names no plant.
/// The controller crate's root declares the plant's module and names its
/// laws as the crate's named laws (the one plug-in point); the controller
/// FMU's root declares its fixed table's module and makes it the binary's.
const ALLOWED: [(&str, &str); 6] = [
    (
        "trainer/src/config.rs",
        "rs-ddpg as a residual on the cascade",
    ),
    (
        "trainer/src/config.rs",
        "base_law: Some(BaseLaw::Named(NamedLaw::Cascade)),",
    ),
    ("controller/src/lib.rs", "pub mod quadrotor;"),
    (
        "controller/src/lib.rs",
        "pub use quadrotor::Law as NamedLaw;",
    ),
    ("controller-fmu/src/lib.rs", "pub mod quadrotor;"),
    (
        "controller-fmu/src/lib.rs",
        "pub type Table = quadrotor::Table;",
    ),
];

/// Words that name the quadrotor, matched without regard to case.
const WORDS: [&str; 3] = ["quadrotor", "cascade", "attitudecontroller"];
/// Names of its tables, matched as written.
const NAMES: [&str; 4] = ["phi_meas", "NOMINAL_X0", "STATE_SCALE", "DEFAULT_INERTIA"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every line of `files` that names the quadrotor, as `path:line: text`.
fn offending(root: &Path, files: &[PathBuf]) -> Vec<String> {
    let mut hits = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let rel = f.strip_prefix(root).unwrap_or(f);
            let allowed = ALLOWED
                .iter()
                .any(|(file, text)| rel == Path::new(file) && line.contains(text));
            if !allowed
                && (WORDS.iter().any(|w| lower.contains(w))
                    || NAMES.iter().any(|n| line.contains(n)))
            {
                hits.push(format!("{}:{}: {}", rel.display(), i + 1, line.trim()));
            }
        }
    }
    hits
}

#[test]
fn no_quadrotor_name_in_the_generic_crates() {
    let root = rsddpg_fixtures::workspace_root();
    let mut files = Vec::new();
    for dir in GENERIC {
        rust_files(&root.join(dir), &mut files);
    }
    files.retain(|f| !PLANT_MODULES.iter().any(|m| f.ends_with(m)));
    assert!(files.len() > 20, "found {} source files", files.len());
    let hits = offending(&root, &files);
    assert!(
        hits.is_empty(),
        "the generic crates name the quadrotor:\n{}",
        hits.join("\n")
    );
}

#[test]
fn the_check_finds_a_quadrotor_name() {
    // The check itself, on a file that names the plant.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.rs");
    std::fs::write(
        &f,
        "fn f() {}\n// the Quadrotor's\nconst X: [f64; 6] = STATE_SCALE;\n",
    )
    .unwrap();
    let hits = offending(dir.path(), &[f]);
    assert_eq!(hits.len(), 2, "{hits:?}");
    assert!(hits[0].starts_with("x.rs:2:"), "{hits:?}");
}
