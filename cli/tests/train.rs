//! `rsddpg train` and `rsddpg bench train` end to end on the packaged FMU:
//! the run folder, resume, the benchmark's JSON line, one-line errors.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::fmu;

fn rsddpg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args(args)
        .arg("--fmu")
        .arg(fmu())
        .output()
        .unwrap()
}

const QUICK: [&str; 8] = [
    "--set",
    "episode_steps=50",
    "--set",
    "eval_every=2",
    "--set",
    "warmup_steps=60",
    "--set",
    "eval_states=3",
];

fn train(out: &Path, episodes: &str) -> Output {
    let mut args = vec![
        "train",
        "--preset",
        "td3",
        "--seed",
        "3",
        "--episodes",
        episodes,
        "--out",
    ];
    let out = out.to_str().unwrap();
    args.push(out);
    args.extend(QUICK);
    rsddpg(&args)
}

#[test]
fn train_writes_the_run_folder_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = train(&out, "4");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "config.json",
        "curve.csv",
        "policy.json",
        "final_policy.json",
        "checkpoint.bin",
        "summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let cfg: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(
        (
            cfg["preset"].as_str(),
            cfg["seed"].as_u64(),
            cfg["critics"].as_u64()
        ),
        (Some("td3"), Some(3), Some(2))
    );
    assert_eq!(cfg["episode_steps"], 50);
    let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), 5);
    // The default (the quadrotor task's real-loop layer): both evaluations'
    // columns beside the selected one, and each episode's draws of the
    // plant's loop parameters.
    let header: Vec<&str> = curve.lines().next().unwrap().split(',').collect();
    assert_eq!(header.len(), 8 + 6 + 5, "{header:?}");
    assert!(header.contains(&"eval_real_success") && header.contains(&"param:actuator_dead_time"));
    assert_eq!(
        curve.lines().nth(2).unwrap().split(',').count(),
        header.len()
    );
    rsddpg_controller::Policy::load(out.join("policy.json")).unwrap();

    // A second run into the same folder is refused; --resume of a finished
    // run changes nothing.
    let o = train(&out, "4");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("already holds a run"));
    let o = rsddpg(&["train", "--resume", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("curve.csv")).unwrap(),
        curve
    );
}

#[test]
fn resume_before_the_first_checkpoint_starts_over_and_a_missing_folder_is_one_error() {
    let dir = tempfile::tempdir().unwrap();
    // A run killed before its first checkpoint leaves only config.json.
    let out = dir.path().join("run");
    let o = train(&out, "2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    for f in [
        "curve.csv",
        "policy.json",
        "final_policy.json",
        "checkpoint.bin",
        "summary.json",
    ] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    let o = rsddpg(&["train", "--resume", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("starting the run over"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("curve.csv")).unwrap(),
        curve
    );
    // A folder that does not exist: one clear line, the OS error not repeated.
    let o = rsddpg(&[
        "train",
        "--resume",
        dir.path().join("nope").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("no such run folder"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    // A folder without config.json: the cause appears once.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = rsddpg(&["train", "--resume", empty.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

#[test]
fn fmu_set_reaches_the_config_and_bad_names_fail_before_training() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut args = vec![
        "train",
        "--episodes",
        "2",
        "--fmu-set",
        "Ixx=0.015",
        "--fmu-set",
        "disturbance_mode=1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(QUICK);
    let o = rsddpg(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cfg: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(
        cfg["fmu_set"],
        serde_json::json!({"Ixx": 0.015, "disturbance_mode": 1.0})
    );
    let bad = dir.path().join("bad");
    let o = rsddpg(&[
        "train",
        "--fmu-set",
        "phi=1",
        "--out",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("\"phi\" is an output"), "{err}");
    assert!(!bad.join("config.json").exists());
}

#[test]
fn bad_overrides_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let o = rsddpg(&[
        "train",
        "--set",
        "episods=3",
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unknown config key \"episods\""), "{err}");
    let o = rsddpg(&[
        "train",
        "--preset",
        "sac",
        "--out",
        dir.path().join("y").to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown preset"));
}

#[test]
fn bench_train_prints_one_json_line() {
    let o = rsddpg(&[
        "bench",
        "train",
        "--updates",
        "20",
        "--env-steps",
        "300",
        "--fill",
        "1000",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(text.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    for k in [
        "updates_per_s",
        "flops_per_update",
        "gflops",
        "env_steps_per_s",
    ] {
        assert!(v[k].as_f64().is_some_and(|x| x > 0.0), "{k} in {text}");
    }
    assert_eq!(v["preset"], "rs-ddpg");
}

#[test]
fn bench_quality_times_the_training_evaluations() {
    let dir = tempfile::tempdir().unwrap();
    let task = common::servo_task(dir.path(), |_| {});
    let o = common::rsddpg_in(
        dir.path(),
        &[
            "bench",
            "quality",
            "--task",
            task.to_str().unwrap(),
            "--episodes",
            "20",
            "--success",
            "0.5",
            "--target-median",
            "100",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(text.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["task"], "servo-position");
    let total = v["total_seconds"].as_f64().unwrap();
    // Reached (a generous target): its time is within the run, and the
    // median target changes nothing when any median passes.
    let first = &v["first_success"];
    assert!(first["success"].as_f64().unwrap() >= 0.5, "{text}");
    let t = first["seconds"].as_f64().unwrap();
    assert!(t > 0.0 && t <= total, "{text}");
    assert_eq!(v["first_quality"]["episode"], first["episode"], "{text}");
    // Refused: a resumed run, a success outside [0, 1].
    let o = common::rsddpg_in(dir.path(), &["bench", "quality", "--success", "2"]);
    assert!(!o.status.success());
}
