//! `rsddpg study` and `rsddpg sweep` on a task other than the quadrotor
//! (issue #18), end to end on the packaged ServoMotor.fmu: a tiny servo
//! study plans (the task's config layer, its path relative to the study
//! folder), runs and summarises (every run, the task's baseline as a
//! reference row; summarising again is served from the cache), and
//! `sweep --task --param` runs a Monte Carlo per value of an FMU parameter.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn rsddpg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "failed: {err}");
    err
}

fn fails(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "should have failed: {err}");
    err
}

/// tasks/servo.json with its `fmu` pointing at the packaged servo FMU,
/// written to `path`.
fn write_servo_task(path: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut task: serde_json::Value = serde_json::from_str(&text).unwrap();
    let fmu = rsddpg_fixtures::servo_fmu().canonicalize().unwrap();
    task["fmu"] = fmu.to_str().unwrap().into();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string_pretty(&task).unwrap()).unwrap();
}

/// 2 variants × 1 seed × 5 episodes on the servo task, small networks, 20
/// Monte Carlo starts in the summary.
fn servo_study() -> serde_json::Value {
    serde_json::json!({
        "name": "servo-tiny",
        "description": "a test study on the servo",
        "task": "task/servo.json",
        "set": {
            "eval_every": 2, "eval_states": 2,
            "warmup_steps": 100, "batch_size": 16,
            "actor_hidden": [16, 16], "critic_hidden": [16, 16]
        },
        "episodes": 5,
        "seeds": [0],
        "variants": [
            {"name": "base"},
            {"name": "sharp", "set": {"k_eta": 20.0}}
        ],
        "evaluation": {"mc_runs": 20, "mc_seed": 2027}
    })
}

fn write_study(dir: &Path, study: &serde_json::Value) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("study.json");
    std::fs::write(&p, serde_json::to_string_pretty(study).unwrap()).unwrap();
    p
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn a_servo_study_plans_runs_and_summarises_with_its_baseline() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    write_servo_task(&src.join("task/servo.json"));
    let study = write_study(&src, &servo_study());
    let dir = tmp.path().join("s");
    let s = dir.to_str().unwrap();

    // Plan: the task's layer, its path relative to the study folder.
    ok(&rsddpg(&[
        "study",
        "plan",
        study.to_str().unwrap(),
        "--out",
        s,
    ]));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["task"], "../src/task/servo.json");
    let jobs = plan["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 2);
    for j in jobs {
        let c = &j["config"];
        assert_eq!(c["task"], "../src/task/servo.json");
        assert_eq!(c["episodes"], 5);
        assert_eq!(c["episode_steps"], 300, "the task's 3 s of 10 ms steps");
        assert!(c["io"].is_object(), "the task's io: {c}");
    }
    assert_eq!(jobs[1]["config"]["k_eta"], 20.0);

    // The quadrotor's evaluation options and a `task` in `set` are refused.
    let mut bad = servo_study();
    bad["evaluation"]["deployment"] = true.into();
    let f = write_study(&tmp.path().join("bad1"), &bad);
    write_servo_task(&tmp.path().join("bad1/task/servo.json"));
    let out = tmp.path().join("bad1-out");
    let err = fails(&rsddpg(&[
        "study",
        "plan",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(err.contains("deployment is the quadrotor's"), "{err}");
    assert!(!out.join("plan.json").exists());
    let mut bad = servo_study();
    bad["variants"][0]["set"] = serde_json::json!({"task": "other.json"});
    let f = write_study(&tmp.path().join("bad1"), &bad);
    let err = fails(&rsddpg(&[
        "study",
        "plan",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(err.contains("must not hold \"task\""), "{err}");

    // Run: each job trains inside the study folder, where the recorded
    // task path leads to the task file.
    ok(&rsddpg(&["study", "run", s, "--jobs", "1"]));
    for v in ["base", "sharp"] {
        let run = dir.join("runs").join(v).join("seed0");
        assert!(run.join("policy.json").is_file(), "{v}");
        let cfg = std::fs::read_to_string(run.join("config.json")).unwrap();
        assert!(
            cfg.contains("\"task\": \"../src/task/servo.json\""),
            "{cfg}"
        );
    }

    // Summarise: every run, and the baseline as a reference row.
    let err = ok(&rsddpg(&["study", "summarize", s]));
    assert!(err.contains("2 of 2 runs evaluated, 1 baselines"), "{err}");
    let md = std::fs::read_to_string(dir.join("STUDY.md")).unwrap();
    assert!(md.contains("# Study: servo-tiny"), "{md}");
    assert!(md.contains("Task **servo-position**"), "{md}");
    assert!(md.contains("20 Monte Carlo starts"), "{md}");
    assert!(
        md.contains("| variant | seeds | success | median t_s | p95 t_s | nominal t_s | tracking error | mean abs u | TV(u) | best return | wall time |"),
        "{md}"
    );
    assert!(md.contains("| base | 1 | "), "{md}");
    assert!(md.contains("| sharp | 1 | "), "{md}");
    assert!(md.contains("| servo-pid (baseline) | — | "), "{md}");
    assert!(md.contains("| base | 0 | job 0 | "), "{md}");
    assert!(md.contains("| sharp | 0 | job 1 | "), "{md}");
    assert!(
        md.contains("| servo-pid (baseline) | — | baseline | "),
        "{md}"
    );
    assert!(md.contains("Every job is complete."), "{md}");
    for quad in ["## Deployment", "## Robustness", "0.5°", "π(0)"] {
        assert!(!md.contains(quad), "{quad}: {md}");
    }
    // Every table row has its header's columns.
    for table in md.split("\n\n").filter(|t| t.starts_with("| variant")) {
        let cols = |l: &str| l.matches(" | ").count();
        let mut lines = table.lines();
        let n = cols(lines.next().unwrap());
        for l in lines.skip(1) {
            assert_eq!(cols(l), n, "{l}");
        }
    }
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 + 1, "{csv}");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for l in csv.lines().skip(1) {
        assert_eq!(l.split(',').count(), header.len(), "{l}");
    }
    assert!(csv.contains("\nbase,0,job 0,complete,"), "{csv}");
    assert!(csv.contains("\nservo-pid,,baseline,complete,"), "{csv}");
    let base: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = |name: &str| base[header.iter().position(|h| *h == name).unwrap()];
    assert!(col("success").parse::<f64>().is_ok(), "{csv}");
    assert!(col("u_tv").parse::<f64>().is_ok(), "{csv}");
    assert!(dir.join("study.png").is_file());
    let cached = [
        dir.join("eval/base/seed0/monte-carlo.json"),
        dir.join("eval/sharp/seed0/monte-carlo.json"),
        dir.join("eval/baselines/servo-pid.json"),
    ];
    let before: Vec<_> = cached.iter().map(|p| mtime(p)).collect();

    // Again: nothing is evaluated, the report is the same.
    let err = ok(&rsddpg(&["study", "summarize", s]));
    assert_eq!(err.matches(": cached").count(), 3, "{err}");
    assert!(!err.contains("evaluated in"), "{err}");
    let after: Vec<_> = cached.iter().map(|p| mtime(p)).collect();
    assert_eq!(before, after, "the cache files were not rewritten");
    assert_eq!(md, std::fs::read_to_string(dir.join("STUDY.md")).unwrap());
}

#[test]
fn sweep_task_param_is_a_monte_carlo_per_value() {
    let tmp = tempfile::tempdir().unwrap();
    let task = tmp.path().join("servo.json");
    write_servo_task(&task);
    let t = task.to_str().unwrap();
    let sweep = |out: &Path| {
        rsddpg(&[
            "sweep",
            "--task",
            t,
            "--param",
            "dead_zone",
            "--values",
            "0,0.1",
            "--runs",
            "20",
            "--controller",
            "servo-pid",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let a = tmp.path().join("a");
    let o = sweep(&a);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(stdout.lines().count(), 1 + 2, "{stdout}");
    let csv = std::fs::read_to_string(a.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(&header[..5], ["param", "value", "runs", "seed", "success"]);
    assert!(lines[1].starts_with("dead_zone,0,20,0,"), "{csv}");
    assert!(lines[2].starts_with("dead_zone,0.1,20,0,"), "{csv}");
    for l in &lines[1..] {
        let row: Vec<&str> = l.split(',').collect();
        assert_eq!(row.len(), header.len(), "{l}");
        let success: f64 = row[4].parse().unwrap();
        assert!((0.0..=1.0).contains(&success), "{l}");
    }
    let metrics = |l: &str| l.split(',').skip(4).map(str::to_owned).collect::<Vec<_>>();
    assert_ne!(
        metrics(lines[1]),
        metrics(lines[2]),
        "the dead zone changes the loop"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("sweep.json")).unwrap()).unwrap();
    let summaries = json.as_array().unwrap();
    assert_eq!(summaries.len(), 2);
    assert_eq!(
        summaries[1]["params"],
        serde_json::json!([["dead_zone", 0.1]])
    );
    assert_eq!(summaries[1]["controller"], "servo-pid");
    assert!(a.join("sweep.png").is_file());
    // The same starts, the same bytes.
    let b = tmp.path().join("b");
    ok(&sweep(&b));
    assert_eq!(csv, std::fs::read_to_string(b.join("sweep.csv")).unwrap());

    // Errors: one line each, nothing written.
    let c = tmp.path().join("c");
    let bad = |args: &[&str]| {
        let mut a = vec!["sweep", "--task", t, "--controller", "servo-pid"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--out", c.to_str().unwrap()]);
        fails(&rsddpg(&a))
    };
    for (args, want) in [
        (
            &["--param", "dead_zon", "--values", "0"][..],
            "--param dead_zon",
        ),
        (&["--param", "theta0", "--values", "0"][..], "initial state"),
        (
            &["--param", "dead_zone", "--values", "-1"][..],
            "declared range",
        ),
        (&[][..], "--param NAME --values LIST"),
    ] {
        let err = bad(args);
        assert!(err.contains(want), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    assert!(!c.exists());
}

#[test]
fn a_study_on_a_task_with_integrals_plans_the_residual_once_its_baseline_exists() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("st");
    let task = dir.join("task/servo.json");
    write_servo_task(&task);
    // The servo with its integral on, naming a tuned baseline file.
    let mut t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&task).unwrap()).unwrap();
    t.as_object_mut().unwrap().remove("integral");
    t["baselines"] = serde_json::json!(["pid.json"]);
    std::fs::write(&task, serde_json::to_string_pretty(&t).unwrap()).unwrap();
    let f = write_study(&dir, &servo_study());
    let out = tmp.path().join("out");
    let plan = || {
        rsddpg(&[
            "study",
            "plan",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let err = fails(&plan());
    assert!(
        err.contains("which does not exist yet: tune it first (`rsddpg baseline --task"),
        "{err}"
    );
    assert!(!out.join("plan.json").exists());
    // A study of the pure policy alone needs no baseline.
    let mut pure = servo_study();
    pure["variants"] = serde_json::json!([{"name": "pure", "residual": false}]);
    let fp = write_study(&tmp.path().join("pure"), &pure);
    std::fs::create_dir_all(tmp.path().join("pure/task")).unwrap();
    std::fs::copy(&task, tmp.path().join("pure/task/servo.json")).unwrap();
    let pout = tmp.path().join("pure-out");
    ok(&rsddpg(&[
        "study",
        "plan",
        fp.to_str().unwrap(),
        "--out",
        pout.to_str().unwrap(),
    ]));
    let pid = dir.join("task/pid.json");
    ok(&rsddpg(&common::tiny_baseline(
        task.to_str().unwrap(),
        pid.to_str().unwrap(),
    )));
    // The study's variants, and one that trains the pure policy.
    let mut st = servo_study();
    st["variants"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"name": "pure", "residual": false}));
    write_study(&dir, &st);
    ok(&plan());
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    let law: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&pid).unwrap()).unwrap();
    let jobs = p["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 3);
    for j in jobs {
        let c = &j["config"];
        if j["variant"] == "pure" {
            assert!(
                c["base_law"].is_null() && c.get("eval_at_start").is_none(),
                "{c}"
            );
            continue;
        }
        assert_eq!(c["base_law"]["pid"], law, "{c}");
        assert_eq!(
            (&c["eval_at_start"], &c["actor_out_init"]),
            (&true.into(), &0.0.into())
        );
    }
}
