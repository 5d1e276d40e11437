//! Issue #26 from the command line, on the servo FMU: a task with
//! integral-of-error observations trains and its policy carries them;
//! `rsddpg baseline` tunes a PID that every command takes, the same seed
//! giving the same file; `evaluate --randomized` draws the task's plant per
//! run and says so.

mod common;
use common::rsddpg_in as rsddpg;
use common::servo_task;

/// The servo task with the integral on (the default) and its gain-like
/// parameters drawn per episode.
fn uncertain_servo(dir: &std::path::Path) -> std::path::PathBuf {
    servo_task(dir, |v| {
        v.as_object_mut().unwrap().remove("integral");
        v["randomize"] =
            serde_json::json!({"K": {"scale": [0.8, 1.2]}, "J": {"scale": [0.8, 1.25]}});
        v["baselines"] = serde_json::json!(["servo-pid", "pid.json"]);
    })
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned() + &String::from_utf8_lossy(&o.stdout)
}

/// The JSON summary a successful `--json` command printed on stdout.
fn stdout_json(o: &std::process::Output) -> serde_json::Value {
    ok(o);
    serde_json::from_slice(&o.stdout).expect("stdout is JSON")
}

/// Trains 2 episodes of `task` into `out` with `warmup` steps before the
/// first update (and `extra` arguments): a run that shows the task trains,
/// not what it learns. Returns what it printed.
fn train_two(dir: &std::path::Path, task: &str, warmup: &str, out: &str, extra: &[&str]) -> String {
    let warmup = format!("warmup_steps={warmup}");
    let mut args = vec![
        "train",
        "--task",
        task,
        "--episodes",
        "2",
        "--set",
        "eval_every=2",
        "--set",
        "eval_states=2",
        "--set",
        &warmup,
        "--out",
        out,
    ];
    args.extend(extra);
    ok(&rsddpg(dir, &args))
}

/// A file of the run folder `dir` as JSON.
fn json_of(dir: &std::path::Path, file: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join(file)).unwrap()).unwrap()
}

#[test]
fn a_task_with_integrals_trains_a_residual_on_its_tuned_baseline_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let t = uncertain_servo(dir.path());
    let t = t.to_str().unwrap();
    // The task names pid.json as its baseline, and there is none yet:
    // train tunes it first, as `rsddpg baseline` does with its defaults.
    let log = train_two(dir.path(), t, "300", "run", &[]);
    assert!(log.contains("does not exist yet: tuning it first"), "{log}");
    let tuned = std::fs::read_to_string(dir.path().join("pid.json")).expect("the tuned baseline");
    ok(&rsddpg(
        dir.path(),
        &["baseline", "--task", t, "--out", "again.json"],
    ));
    assert_eq!(
        tuned,
        std::fs::read_to_string(dir.path().join("again.json")).unwrap()
    );
    // The run is a residual on it: it starts as the baseline (a zero
    // correction, evaluated before the first episode) and every
    // evaluation draws the task's plant.
    let c = json_of(dir.path(), "run/config.json");
    let pid: serde_json::Value = serde_json::from_str(&tuned).unwrap();
    assert_eq!(c["base_law"]["pid"], pid);
    assert_eq!(
        (
            &c["actor_out_init"],
            &c["eval_at_start"],
            &c["eval_randomize"]
        ),
        (
            &serde_json::json!(0.0),
            &serde_json::json!(true),
            &serde_json::json!(true)
        )
    );
    // Its correction is gated near the setpoint: over the tracking
    // observation (the angle), 3 success floors wide, in the policy too.
    let floor = json_of(dir.path(), t)["success"]["floor"].as_f64().unwrap();
    let gate = serde_json::json!({"inputs": [0], "width": 3.0 * floor});
    assert_eq!(c["residual_gate"], gate, "{c}");
    let p = json_of(dir.path(), "run/policy.json");
    assert_eq!(p["base"]["pid"], pid, "the policy carries its base");
    assert_eq!(p["residual_gate"], gate);
    // Two observations and one integral (of the angle error).
    assert_eq!(p["obs_scale"].as_array().unwrap().len(), 3);
    assert_eq!(p["io"]["integral"]["inputs"], serde_json::json!([0]));
    // The pure policy: --no-residual, or "residual": false in the task.
    let log = train_two(dir.path(), t, "300", "pure", &["--no-residual"]);
    assert!(!log.contains("tuning"), "{log}");
    let sub = |name: &str| {
        let d = dir.path().join(name);
        std::fs::create_dir(&d).unwrap();
        d
    };
    let pure_task = servo_task(&sub("pure-task"), |v| {
        v.as_object_mut().unwrap().remove("integral");
        v["residual"] = false.into();
    });
    train_two(dir.path(), pure_task.to_str().unwrap(), "300", "pure2", &[]);
    for run in ["pure", "pure2"] {
        let c = json_of(dir.path(), &format!("{run}/config.json"));
        assert!(c["base_law"].is_null(), "{run}: {c}");
        assert!(c.get("eval_at_start").is_none(), "{run}: {c}");
        assert!(c.get("residual_gate").is_none(), "{run}: {c}");
        let p = json_of(dir.path(), &format!("{run}/policy.json"));
        assert!(p["base"].is_null() && p.get("residual_gate").is_none());
    }
    // A task's config can turn the gate off.
    let ungated_dir = sub("ungated-task");
    std::fs::copy(dir.path().join("pid.json"), ungated_dir.join("pid.json")).unwrap();
    let ungated = servo_task(&ungated_dir, |v| {
        v.as_object_mut().unwrap().remove("integral");
        v["baselines"] = serde_json::json!(["servo-pid", "pid.json"]);
        v["config"]["residual_gate"] = serde_json::Value::Null;
    });
    train_two(dir.path(), ungated.to_str().unwrap(), "300", "ungated", &[]);
    let c = json_of(dir.path(), "ungated/config.json");
    assert!(
        !c["base_law"].is_null() && c.get("residual_gate").is_none(),
        "{c}"
    );
    // Without a baseline file among its baselines the task's is
    // results/baselines/<name>.json, tuned there and judged beside.
    let plain = servo_task(&sub("plain-task"), |v| {
        v.as_object_mut().unwrap().remove("integral");
    });
    let log = train_two(dir.path(), plain.to_str().unwrap(), "300", "plain", &[]);
    assert!(
        log.contains("results/baselines/servo-position.json does not exist yet"),
        "{log}"
    );
    assert!(dir
        .path()
        .join("results/baselines/servo-position.json")
        .is_file());
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            plain.to_str().unwrap(),
            "--controller",
            "nope",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("results/baselines/servo-position.json, a policy file"),
        "{err}"
    );
    // A task whose law has more gains than the search tunes trains the
    // pure policy, and says so.
    let wide = servo_task(&sub("wide-task"), |v| {
        v.as_object_mut().unwrap().remove("integral");
        v["name"] = "wide".into();
        let o = v["observations"].as_array_mut().unwrap();
        for i in 0..22 {
            o.push(serde_json::json!({"variable": "omega_meas", "scale": 10.0, "controller_input": format!("w{i}")}));
        }
    });
    let log = train_two(dir.path(), wide.to_str().unwrap(), "300", "wide", &[]);
    assert!(
        log.contains("25 gains") && log.contains("training the pure policy"),
        "{log}"
    );
    assert!(json_of(dir.path(), "wide/config.json")["base_law"].is_null());
    // A residual on a task without integrals is refused, one line.
    let bad = servo_task(&sub("bad-task"), |v| v["residual"] = true.into());
    let o = rsddpg(
        dir.path(),
        &["train", "--task", bad.to_str().unwrap(), "--episodes", "1"],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("residual: the baseline's I terms read the integral observations"),
        "{err}"
    );
    // It evaluates and simulates with them (the simulate path integrates
    // as the task environment does).
    let out = ok(&rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "run/policy.json",
            "--runs",
            "3",
        ],
    ));
    assert!(out.contains("nominal plant"), "{out}");
    ok(&rsddpg(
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
            "0.3",
            "--out",
            "sim.csv",
        ],
    ));
}

#[test]
fn the_tuned_baseline_reproduces_from_its_seed_and_every_command_takes_it() {
    let dir = tempfile::tempdir().unwrap();
    let t = uncertain_servo(dir.path());
    let t = t.to_str().unwrap();
    let tune = |out: &str| {
        ok(&rsddpg(
            dir.path(),
            &[
                "baseline",
                "--task",
                t,
                "--seed",
                "3",
                "--episodes",
                "3",
                "--population",
                "6",
                "--iterations",
                "2",
                "--out",
                out,
            ],
        ))
    };
    let log = tune("pid.json");
    assert!(log.contains("plants drawn: J, K"), "{log}");
    tune("again.json");
    let a = std::fs::read_to_string(dir.path().join("pid.json")).unwrap();
    assert_eq!(
        a,
        std::fs::read_to_string(dir.path().join("again.json")).unwrap()
    );
    let f: serde_json::Value = serde_json::from_str(&a).unwrap();
    assert_eq!(f["format"], "rsddpg-pid/1");
    // 1 command × (2 observations + 1 integral).
    assert_eq!(f["gain"][0].as_array().unwrap().len(), 2);
    assert_eq!(f["integral_gain"][0].as_array().unwrap().len(), 1);
    // By path, and as the task's baseline (relative to the task file).
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "pid.json",
            "--runs",
            "4",
            "--randomized",
            "--json",
        ],
    );
    let s = stdout_json(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("plant drawn per run: J, K"), "{err}");
    assert_eq!(s["randomized"], serde_json::json!(["J", "K"]));
    // Each run's drawn values are in its parameters (runs.csv).
    ok(&rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "pid.json",
            "--runs",
            "4",
            "--randomized",
            "--out",
            "ev",
        ],
    ));
    let runs = std::fs::read_to_string(dir.path().join("ev/monte-carlo-runs.csv")).unwrap();
    let rows: Vec<&str> = runs.lines().skip(1).collect();
    assert_eq!(rows.len(), 5);
    assert!(
        !rows[0].contains("J="),
        "the nominal run keeps the nominal plant: {}",
        rows[0]
    );
    assert!(
        rows[1..]
            .iter()
            .all(|r| r.contains("J=") && r.contains("K=")),
        "{runs}"
    );
    assert_ne!(rows[1].split(',').nth(4), rows[2].split(',').nth(4));
    // A residual on it starts as it: the actor's zero output layer is the
    // first candidate (episode 0), and without an update (the warm-up
    // outlasts the run) nothing beats it, so the selected policy is the
    // baseline's law, evaluated to the same numbers.
    ok(&rsddpg(
        dir.path(),
        &[
            "train",
            "--task",
            t,
            "--residual",
            "pid.json",
            "--episodes",
            "2",
            "--set",
            "eval_every=1",
            "--set",
            "eval_states=3",
            "--set",
            "warmup_steps=100000",
            "--out",
            "res",
        ],
    ));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("res/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["best_episode"], 0, "{summary}");
    let selection = summary["selection"].as_str().unwrap();
    assert!(
        selection.contains("episode 0 (before training) of 3 evaluations")
            && selection.starts_with("confirmed on 100 fresh evaluation states"),
        "{summary}"
    );
    let eval_of = |controller: &str| {
        stdout_json(&rsddpg(
            dir.path(),
            &[
                "evaluate",
                "--task",
                t,
                "--controller",
                controller,
                "--runs",
                "6",
                "--randomized",
                "--json",
            ],
        ))
    };
    let (res, pid) = (eval_of("res/policy.json"), eval_of("pid.json"));
    for key in [
        "success_rate",
        "settling_time_median",
        "tracking_error_median",
        "u_tv_median",
    ] {
        assert_eq!(res[key], pid[key], "{key}: {res} vs {pid}");
    }
    // On the task without its integral observations it keeps them itself.
    let plain = servo_task(dir.path(), |v| {
        v["randomize"] =
            serde_json::json!({"K": {"scale": [0.8, 1.2]}, "J": {"scale": [0.8, 1.25]}});
    });
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            plain.to_str().unwrap(),
            "--controller",
            "pid.json",
            "--runs",
            "4",
            "--json",
        ],
    );
    let with = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "pid.json",
            "--runs",
            "4",
            "--json",
        ],
    );
    let (a, b) = (stdout_json(&o), stdout_json(&with));
    assert_eq!(
        a["settling_time_median"], b["settling_time_median"],
        "the same law either way"
    );
    // A baseline tuned on another task is refused.
    let other = servo_task(dir.path(), |v| {
        v["observations"].as_array_mut().unwrap().pop();
    });
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            other.to_str().unwrap(),
            "--controller",
            "pid.json",
            "--runs",
            "2",
        ],
    );
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("tuned on another task"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn randomized_evaluation_needs_a_task_with_randomize() {
    let dir = tempfile::tempdir().unwrap();
    let t = servo_task(dir.path(), |_| {});
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t.to_str().unwrap(),
            "--controller",
            "servo-pid",
            "--runs",
            "2",
            "--randomized",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("has no \"randomize\" parameters"), "{err}");
}

/// The issue-26 plants (pythonfmu FMUs, built by `tools/pythonfmu/build.sh`
/// when missing): each task fits its FMU, trains through it, and its
/// committed tuned baseline holds the plant drawn per run. (The heated
/// tank's initial state, an absolute temperature, is invalid at 0: the
/// trainer's probe of its plant variants starts from the nominal state.
/// Its transport delay is measured at load.)
#[test]
#[ignore = "needs pythonfmu and libpython: run by cargo xtask test"]
fn the_hard_plants_train_and_their_tuned_baselines_hold_them() {
    let root = rsddpg_fixtures::workspace_root();
    let dir = tempfile::tempdir().unwrap();
    for (task, floor) in [
        ("coupled-lags", 0.9),
        ("cart-pole", 0.6),
        ("heated-tank", 0.9),
        ("inverse-response", 0.9),
    ] {
        let t = root.join(format!("tasks/{task}.json"));
        let t = t.to_str().unwrap();
        let b = root.join(format!("results/baselines/{task}.json"));
        let s = stdout_json(&rsddpg(
            dir.path(),
            &[
                "evaluate",
                "--task",
                t,
                "--controller",
                b.to_str().unwrap(),
                "--runs",
                "40",
                "--randomized",
                "--json",
            ],
        ));
        let rate = s["success_rate"].as_f64().unwrap();
        assert!(
            rate >= floor,
            "{task}: the tuned baseline settles {rate} of 40 drawn plants"
        );
        // The default: a residual on the committed baseline; the policy
        // sees its last commands where the plant delays them (the heated
        // tank's 3 s transport delay is 3 steps), and nowhere else.
        let log = train_two(dir.path(), t, "100", task, &[]);
        assert!(json_of(&dir.path().join(task), "policy.json")["base"]["pid"].is_object());
        let history = json_of(&dir.path().join(task), "config.json")["action_history"].clone();
        let delayed = task == "heated-tank";
        assert_eq!(history, if delayed { 3 } else { 0 }, "{task}");
        assert_eq!(log.contains("only after 3 steps"), delayed, "{task}: {log}");
        assert!(
            dir.path().join(task).join("policy.json").is_file(),
            "{task}"
        );
    }
}

#[test]
fn confirm_reselects_among_the_best_evaluations_on_fresh_states() {
    let dir = tempfile::tempdir().unwrap();
    let t = uncertain_servo(dir.path());
    let t = t.to_str().unwrap();
    let train = |out: &str| {
        ok(&rsddpg(
            dir.path(),
            &[
                "train",
                "--task",
                t,
                "--episodes",
                "8",
                "--set",
                "eval_every=2",
                "--set",
                "eval_states=3",
                "--set",
                "eval_randomize=true",
                "--set",
                r#"confirm={"top":2,"states":6}"#,
                "--no-residual",
                "--out",
                out,
            ],
        ))
    };
    train("a");
    let read = |p: &str| std::fs::read(dir.path().join(p)).unwrap();
    let s: serde_json::Value = serde_json::from_slice(&read("a/summary.json")).unwrap();
    let c = s["confirmation"].as_array().expect("a confirmation");
    assert_eq!(c.len(), 2, "{s}");
    // The summary keeps each candidate's aggregates, not its per-state values.
    for e in c {
        assert!(e["eval"]["success"].is_number(), "{s}");
        assert!(e["eval"].get("returns").is_none() && e["eval"].get("settling_times").is_none());
    }
    let best = s["best_episode"].as_u64().unwrap();
    // The selected one is the better of the two on the fresh states.
    let (w, other) = if c[0]["episode"] == best {
        (&c[0], &c[1])
    } else {
        (&c[1], &c[0])
    };
    assert_eq!(w["episode"], best, "{s}");
    let succ = |x: &serde_json::Value| x["eval"]["success"].as_f64().unwrap();
    assert!(succ(w) >= succ(other), "{s}");
    assert!(
        s["selection"]
            .as_str()
            .unwrap()
            .starts_with("confirmed on 6 fresh evaluation states"),
        "{s}"
    );
    let p: serde_json::Value = serde_json::from_slice(&read("a/policy.json")).unwrap();
    assert_eq!(p["meta"]["episode"].as_u64(), Some(best));
    // The same seed, the same run.
    train("b");
    assert_eq!(read("a/summary.json"), read("b/summary.json"));
    assert_eq!(read("a/policy.json"), read("b/policy.json"));
    // A residual keeps its base law (the untrained actor, episode 0) among
    // the candidates whatever its rank in training.
    ok(&rsddpg(dir.path(), &common::tiny_baseline(t, "pid.json")));
    ok(&rsddpg(
        dir.path(),
        &[
            "train",
            "--task",
            t,
            "--residual",
            "pid.json",
            "--episodes",
            "8",
            "--set",
            "eval_every=2",
            "--set",
            "eval_states=3",
            "--set",
            "eval_randomize=true",
            "--set",
            r#"confirm={"top":1,"states":6}"#,
            "--out",
            "res",
        ],
    ));
    let s: serde_json::Value = serde_json::from_slice(&read("res/summary.json")).unwrap();
    let episodes: Vec<u64> = s["confirmation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["episode"].as_u64().unwrap())
        .collect();
    assert!(episodes.contains(&0) && episodes.len() <= 2, "{s}");
}
