//! `--task FILE` from the command line: a bad task file is refused before
//! anything runs (every problem one line, nothing written); a good one
//! trains, evaluates (`--json` is JSON) and simulates a plant that is not
//! the quadrotor.

use std::path::{Path, PathBuf};

mod common;
use common::servo_task;

use common::rsddpg_in as rsddpg;

#[test]
fn a_bad_task_is_every_problem_one_line_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let task = servo_task(dir.path(), |v| {
        v["observations"][0]["variable"] = "thet_meas".into();
        v["actions"][0]["variable"] = "theta".into();
        v["initial"][0]["parameter"] = "tau_c".into();
        v["initial"][0]["range"] = serde_json::json!([-1.0, 1.0]);
    });
    let out = dir.path().join("run");
    let o = rsddpg(
        dir.path(),
        &[
            "train",
            "--task",
            task.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert!(
        lines[0].starts_with("error: task ") && lines[0].contains("does not fit"),
        "{err}"
    );
    assert_eq!(lines.len(), 4, "one line per problem:\n{err}");
    assert!(
        err.contains("\"thet_meas\" is not a variable of ServoMotor"),
        "{err}"
    );
    assert!(
        err.contains("\"theta\" is an output of ServoMotor, not an input"),
        "{err}"
    );
    assert!(
        err.contains("\"tau_c\": range [-1, 1] is outside the declared range [0, inf]"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // Not a task file at all: one line.
    std::fs::write(&task, "{\"format\": \"rsddpg-task/1\"}").unwrap();
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            task.to_str().unwrap(),
            "--controller",
            "zero",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not a task file") && err.contains("missing field"),
        "{err}"
    );
}

#[test]
fn a_servo_task_trains_evaluates_and_simulates() {
    let dir = tempfile::tempdir().unwrap();
    let task = servo_task(dir.path(), |_| {});
    let t = task.to_str().unwrap();
    let o = rsddpg(
        dir.path(),
        &[
            "train",
            "--task",
            t,
            "--episodes",
            "3",
            "--set",
            "eval_every=3",
            "--set",
            "eval_states=2",
            "--set",
            "warmup_steps=300",
            "--out",
            "run",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("run/config.json")).unwrap())
            .unwrap();
    assert_eq!(cfg["episode_steps"], 300);
    assert_eq!(cfg["task"], t);
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "run/policy.json",
            "--runs",
            "5",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert_eq!(s["runs"], 5);
    assert_eq!(s["task"], "servo-position");
    // The baseline by name; a quadrotor law is not one of this task's.
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "servo-pid",
            "--runs",
            "5",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "cascade",
            "--runs",
            "5",
        ],
    );
    assert!(!o.status.success());
    let o = rsddpg(
        dir.path(),
        &[
            "simulate",
            "--task",
            t,
            "--controller",
            "run/policy.json",
            "--setpoint",
            "theta_ref=0.5",
            "--t-end",
            "0.5",
            "--out",
            "sim.csv",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.path().join("sim.csv")).unwrap();
    assert!(csv.starts_with("time,theta,omega"), "{}", &csv[..80]);
    assert_eq!(csv.lines().count(), 52);
}

/// A copy of a repository task file in `dir`, its FMU path made absolute.
fn repo_task(dir: &Path, name: &str) -> PathBuf {
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks").join(name)).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["fmu"] = rsddpg_fixtures::plant_fmu().display().to_string().into();
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    path
}

#[test]
fn the_ideal_loop_task_is_the_quadrotor_with_its_scenarios_and_baselines() {
    // tasks/quadrotor-ideal.json differs from the built-in task only in its
    // training layers: the cascade (a quadrotor baseline) and the quadrotor's
    // §4 scenarios run on it, as on the built-in task.
    let dir = tempfile::tempdir().unwrap();
    let task = repo_task(dir.path(), "quadrotor-ideal.json");
    let fmu = rsddpg_fixtures::plant_fmu().display().to_string();
    let run = |task: Option<&Path>| {
        let mut args = vec![
            "evaluate",
            "--fmu",
            fmu.as_str(),
            "--controller",
            "cascade",
            "--scenario",
            "nominal",
            "--json",
        ];
        let t;
        if let Some(p) = task {
            t = p.display().to_string();
            args.extend(["--task", t.as_str()]);
        }
        let o = rsddpg(dir.path(), &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("--json is JSON")
    };
    assert_eq!(run(Some(&task)), run(None), "the same evaluation");
}

#[test]
fn a_task_declares_the_quadrotor_extension_and_it_is_checked() {
    let dir = tempfile::tempdir().unwrap();
    let root = rsddpg_fixtures::workspace_root();
    let write = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let text = std::fs::read_to_string(root.join("tasks/quadrotor-ideal.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["fmu"] = rsddpg_fixtures::plant_fmu().display().to_string().into();
        edit(&mut v);
        let p = dir.path().join(name);
        std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
        p.display().to_string()
    };
    let evaluate = |task: &str, scenario: &str| {
        rsddpg(
            dir.path(),
            &[
                "evaluate",
                "--task",
                task,
                "--controller",
                "zero",
                "--scenario",
                scenario,
                "--runs",
                "3",
            ],
        )
    };
    // A quadrotor task with another success time is not the quadrotor's
    // problem: declaring the extension is refused, naming the field.
    let changed = write("changed.json", &|v| v["success"]["time"] = 2.0.into());
    let o = evaluate(&changed, "nominal");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("extension \"quadrotor\" does not serve this task: its success differ"),
        "{err}"
    );
    // Without the key it is a generic task: monte-carlo and nominal only.
    let generic = write("generic.json", &|v| {
        v["success"]["time"] = 2.0.into();
        v.as_object_mut().unwrap().remove("extension");
    });
    let o = evaluate(&generic, "monte-carlo");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = evaluate(&generic, "deployment");
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("has the scenarios monte-carlo and nominal")
    );
    // An extension the tool does not have.
    let unknown = write("unknown.json", &|v| v["extension"] = "hexacopter".into());
    let o = evaluate(&unknown, "nominal");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("extension \"hexacopter\" is not one this tool has (quadrotor)"),
        "{err}"
    );
}
