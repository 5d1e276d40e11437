//! Shared by the CLI end-to-end tests.

use std::path::PathBuf;

/// The packaged FMU ([`rsddpg_fixtures::plant_fmu`]: `RSDDPG_FMU`, set by
/// `cargo xtask test`, else the workspace's
/// `target/fmu/QuadrotorAttitude.fmu`, built when missing).
#[allow(dead_code)] // not every test binary uses it
pub fn fmu() -> PathBuf {
    rsddpg_fixtures::plant_fmu()
}

/// A copy of tasks/servo.json in `dir` as `task.json` (its FMU path made
/// absolute: the fixture's ServoMotor.fmu), with `edit` applied.
#[allow(dead_code)] // not every test binary uses it
pub fn servo_task(dir: &std::path::Path, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["fmu"] = rsddpg_fixtures::servo_fmu().display().to_string().into();
    edit(&mut v);
    let path = dir.join("task.json");
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    path
}

/// Runs the `rsddpg` binary with `args` in the directory `dir`.
#[allow(dead_code)] // not every test binary uses it
pub fn rsddpg_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run rsddpg")
}

/// `rsddpg baseline` on `task` into `out` with the smallest search (2
/// episodes, 4 candidates, 1 iteration): a file, not a tuned law.
#[allow(dead_code)] // not every test binary uses it
pub fn tiny_baseline<'a>(task: &'a str, out: &'a str) -> [&'a str; 11] {
    [
        "baseline",
        "--task",
        task,
        "--episodes",
        "2",
        "--population",
        "4",
        "--iterations",
        "1",
        "--out",
        out,
    ]
}
