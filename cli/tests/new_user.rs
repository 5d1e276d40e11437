//! What a new user tries first (issue #24's list): a plain simulation of an
//! FMU that is not the quadrotor, with no task; a task's own step; traces
//! from a task evaluation; the controller FMU of a task at the task's step;
//! the commands run from outside the workspace; the help telling the
//! defaults a user gets.

use std::path::{Path, PathBuf};

mod common;
use common::servo_task;
use std::process::Output;

use common::rsddpg_in as rsddpg;

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The rows of a CSV file: header, then numbers (empty fields as NaN).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

/// `rsddpg simulate --fmu X` open loop and with no `--task` on `fmu`, in a
/// fresh directory: the trace's header and rows.
fn simulate_plain(fmu: &Path, extra: &[&str]) -> (Vec<String>, Vec<Vec<f64>>) {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["simulate", "--fmu", fmu.to_str().unwrap(), "--out", "t.csv"];
    args.extend_from_slice(extra);
    let o = rsddpg(dir.path(), &args);
    ok(&o);
    read_csv(&dir.path().join("t.csv"))
}

#[test]
fn simulate_without_a_task_runs_any_fmu_open_loop() {
    // The regression: with no --task every command checked the FMU against
    // the built-in quadrotor task, so an open-loop simulation of any other
    // FMU stopped with "phi_meas is not a variable of …".
    let (h, rows) = simulate_plain(
        &rsddpg_fixtures::servo_fmu(),
        &["--t-end", "1", "--dt", "0.1", "--set", "theta0=0.25"],
    );
    assert_eq!(&h[..3], ["time", "theta", "omega"]);
    assert_eq!(rows.len(), 11);
    // u = 0 and the shaft at rest: it stays at theta0.
    assert!(rows.iter().all(|r| r[1] == 0.25), "{rows:?}");
    // The controller FMU is not a plant either: its outputs follow its
    // inputs' start values (u = PD(0) = 0).
    let template = rsddpg_fixtures::workspace_root().join("target/fmu/RsddpgController.fmu");
    rsddpg_fixtures::plant_fmu(); // builds the three FMUs when missing
    let (h, rows) = simulate_plain(&template, &["--t-end", "0.05"]);
    assert!(h.iter().any(|c| c == "u_x"), "{h:?}");
    assert_eq!(rows.len(), 6);
    // A controller still needs a task: the built-in one does not fit.
    let dir = tempfile::tempdir().unwrap();
    let servo = rsddpg_fixtures::servo_fmu();
    let o = rsddpg(
        dir.path(),
        &[
            "simulate",
            "--fmu",
            servo.to_str().unwrap(),
            "--controller",
            "pd",
            "--out",
            "t.csv",
        ],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not fit"));
}

#[test]
#[ignore = "needs the pythonfmu FMU and its venv (cargo xtask test builds them)"]
fn simulate_loads_a_pythonfmu_fmu_without_ld_preload() {
    // A pythonfmu binary expects its host to provide libpython; the command
    // makes it global itself (no LD_PRELOAD from the user).
    let fmu = PathBuf::from(
        std::env::var_os("RSDDPG_PYTHONFMU_FMU").expect("RSDDPG_PYTHONFMU_FMU (cargo xtask test)"),
    );
    let (h, rows) = simulate_plain(&fmu, &["--t-end", "0.5", "--set", "x0=0.5"]);
    let x = h.iter().position(|c| c == "x").expect("an x column");
    assert_eq!(rows[0][x], 0.5);
    assert!(rows.last().unwrap()[x] < 0.5, "the spring pulls it back");
}

#[test]
fn simulate_with_a_task_steps_at_the_tasks_step() {
    let dir = tempfile::tempdir().unwrap();
    let task = servo_task(dir.path(), |v| v["step"] = 0.05.into());
    let o = rsddpg(
        dir.path(),
        &[
            "simulate",
            "--task",
            task.to_str().unwrap(),
            "--controller",
            "servo-pid",
            "--t-end",
            "1",
            "--out",
            "t.csv",
        ],
    );
    ok(&o);
    let (_, rows) = read_csv(&dir.path().join("t.csv"));
    assert_eq!(rows.len(), 21, "0.05 s steps over 1 s");
    assert_eq!(rows[1][0], 0.05);
}

#[test]
fn evaluate_on_a_task_writes_the_asked_for_traces() {
    let dir = tempfile::tempdir().unwrap();
    let task = servo_task(dir.path(), |_| {});
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            task.to_str().unwrap(),
            "--controller",
            "servo-pid",
            "--runs",
            "6",
            "--traces",
            "3",
            "--out",
            "ev",
        ],
    );
    ok(&o);
    let (h, rows) = read_csv(&dir.path().join("ev/monte-carlo-traces.csv"));
    assert_eq!(
        h,
        [
            "run",
            "time",
            "e_theta_ref",
            "omega",
            "obs_theta_meas",
            "obs_omega_meas",
            "a_u"
        ]
    );
    let mut runs: Vec<u64> = rows.iter().map(|r| r[0] as u64).collect();
    runs.dedup();
    assert_eq!(runs, [0, 1, 2], "the first 3 runs of the plan");
    // Each run: 3 s at 0.01 s, 301 samples; the last has no command.
    assert_eq!(rows.len(), 3 * 301);
    assert!(rows[300][6].is_nan() && rows[299][6].is_finite());
    // The traces are the runs the per-run table reports: run 1's error at
    // t = 0 is its e0 there.
    let (rh, rrows) = read_csv(&dir.path().join("ev/monte-carlo-runs.csv"));
    let e0 = rh.iter().position(|c| c == "e0").unwrap();
    assert_eq!(rows[301][2].abs(), rrows[1][e0]);
}

#[test]
fn export_fmu_of_a_task_policy_steps_at_the_tasks_step_and_runs_outside_the_workspace() {
    // A task policy (a few episodes are enough: this is about the export).
    let dir = tempfile::tempdir().unwrap();
    let task = servo_task(dir.path(), |v| v["step"] = 0.02.into());
    let t = task.to_str().unwrap();
    ok(&rsddpg(
        dir.path(),
        &[
            "train",
            "--task",
            t,
            "--episodes",
            "2",
            "--set",
            "eval_every=2",
            "--set",
            "eval_states=1",
            "--set",
            "warmup_steps=100",
            "--out",
            "run",
        ],
    ));
    // The temporary directory is outside the workspace: the template is
    // found through the binary's own workspace.
    rsddpg_fixtures::plant_fmu();
    let o = rsddpg(
        dir.path(),
        &[
            "export-fmu",
            "--controller",
            "run/policy.json",
            "--task",
            t,
            "--out",
            "c.fmu",
        ],
    );
    ok(&o);
    let f = std::fs::File::open(dir.path().join("c.fmu")).unwrap();
    let mut z = zip::ZipArchive::new(f).unwrap();
    let mut md = String::new();
    std::io::Read::read_to_string(&mut z.by_name("modelDescription.xml").unwrap(), &mut md)
        .unwrap();
    assert!(
        md.contains(r#"<DefaultExperiment startTime="0" stopTime="3" stepSize="0.02"/>"#),
        "{md}"
    );
}

#[test]
fn train_help_names_the_built_in_tasks_episodes() {
    let root = rsddpg_fixtures::workspace_root();
    let task: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("tasks/quadrotor.json")).unwrap())
            .unwrap();
    let episodes = task["config"]["episodes"].as_u64().unwrap();
    let o = rsddpg(&root, &["train", "--help"]);
    ok(&o);
    let help = String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        help.contains(&format!("{episodes} for the built-in quadrotor task")),
        "{help}"
    );
}
