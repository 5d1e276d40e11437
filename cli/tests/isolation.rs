//! FMUs that crash, share state between instances or leak on
//! instantiate, through the commands (issue 25), on fixture builds of the
//! FMI 3.0 test FMU Decay3 (`rsddpg_fixtures::decay3_variant`) and a task
//! over it — which is also a task file over an FMI 3.0 FMU, with array
//! elements for names, that trains, evaluates and exports like any other:
//! - a segfault at the N-th step never ends a command silently: one line
//!   names the FMU, the signal and where it died; a training run resumes
//!   from its last checkpoint and finishes;
//! - an FMU not known to be thread-safe (any FMU not the project's) runs
//!   its parallel work on one thread, and says so: an FMU whose instances
//!   share global state then evaluates exactly as one that does not;
//! - an FMU that can be instantiated only a few times per process still
//!   trains and evaluates hundreds of episodes (instances are reused
//!   through reset).

mod common;
use common::rsddpg_in as rsddpg;

use std::path::{Path, PathBuf};

/// A task over Decay3 in `dir` (its FMU `fmu`): track x[1] to a setpoint
/// with u. It sets `action_history`, so `train` does not step the FMU to
/// measure its dead time first: a build's `CRASH_AT_STEP` counts the
/// training's steps alone.
fn decay3_task(dir: &Path, fmu: &Path) -> PathBuf {
    let task = serde_json::json!({
        "format": "rsddpg-task/1",
        "name": "decay3",
        "description": "Decay3 (FMI 3.0, C): take x[1] to a setpoint with u",
        "fmu": fmu.display().to_string(),
        "step": 0.1,
        "episode_time": 2.0,
        "observations": [{"variable": "x[1]", "scale": 1.0, "target": "x_ref"}],
        "targets": [{"name": "x_ref", "variable": "x[1]", "setpoint": [0.2, 0.8], "nominal": 0.5}],
        "actions": [{"variable": "u", "range": [-1.0, 1.0]}],
        "integral": false,
        "success": {"floor": 0.05, "time": 1.5},
        "config": {"episodes": 4, "eval_every": 1, "eval_states": 2, "warmup_steps": 20,
                   "batch_size": 16, "action_history": 0}
    });
    let path = dir.join(format!(
        "task-{}.json",
        fmu.file_stem().unwrap().to_string_lossy()
    ));
    std::fs::write(&path, serde_json::to_string_pretty(&task).unwrap()).unwrap();
    path
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The stderr of a command that must have failed.
fn failed(o: &std::process::Output) -> String {
    assert!(
        !o.status.success(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_task_over_an_fmi3_fmu_trains_evaluates_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = rsddpg_fixtures::decay3_fmu(dir.path(), None);
    let t = decay3_task(dir.path(), &fmu);
    let t = t.to_str().unwrap();
    ok(&rsddpg(dir.path(), &["train", "--task", t, "--out", "run"]));
    let log = ok(&rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "run/policy.json",
            "--runs",
            "8",
        ],
    ));
    assert!(log.contains("its instances run on one thread"), "{log}");
    for v in ["2", "3"] {
        let out = format!("c{v}.fmu");
        ok(&rsddpg(
            dir.path(),
            &[
                "export-fmu",
                "--controller",
                "run/policy.json",
                "--task",
                t,
                "--fmi",
                v,
                "--out",
                &out,
            ],
        ));
    }
}

#[test]
fn a_segfault_is_one_line_and_training_resumes_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    // 20 steps an episode, 2 evaluation episodes after each: step 100 is
    // in the third training episode, after two checkpoints.
    let crash = rsddpg_fixtures::decay3_variant(dir.path(), None, &["CRASH_AT_STEP=100"]);
    let t = decay3_task(dir.path(), &crash);
    let t = t.to_str().unwrap();
    let o = rsddpg(dir.path(), &["train", "--task", t, "--out", "run"]);
    let err = failed(&o);
    let last = err.lines().last().unwrap();
    assert!(last.starts_with("error: the process running "), "{err}");
    assert!(last.contains("Decay3-CRASH_AT_STEP100.fmu"), "{last}");
    assert!(
        last.contains("signal 11 (SIGSEGV) during training episode"),
        "{last}"
    );
    assert!(last.contains("rsddpg train --resume DIR"), "{last}");
    assert!(dir.path().join("run/checkpoint.bin").is_file(), "{err}");
    // Resumed on the FMU that does not crash, the run finishes.
    let good = rsddpg_fixtures::decay3_fmu(dir.path(), None);
    ok(&rsddpg(
        dir.path(),
        &["train", "--resume", "run", "--fmu", good.to_str().unwrap()],
    ));
    assert!(dir.path().join("run/summary.json").is_file());
    // simulate and evaluate die the same way, in one line.
    let o = rsddpg(
        dir.path(),
        &[
            "simulate",
            "--fmu",
            crash.to_str().unwrap(),
            "--t-end",
            "20",
            "--dt",
            "0.1",
            "--out",
            "s.csv",
        ],
    );
    let err = failed(&o);
    assert!(err.contains("died from signal 11 (SIGSEGV)"), "{err}");
    assert!(!dir.path().join("s.csv").exists());
    // An evaluation keeps the runs that finished before the crash (20
    // steps a run on one instance: runs 0-3), in a file marked incomplete.
    let o = rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "zero",
            "--runs",
            "10",
            "--out",
            "ev",
        ],
    );
    let err = failed(&o);
    let last = err.lines().last().unwrap();
    assert!(
        last.contains("died from signal 11 (SIGSEGV) during runs 4..5 of 11"),
        "{last}"
    );
    let kept = dir.path().join("ev/monte-carlo-runs.incomplete.csv");
    assert!(
        last.ends_with(&format!("marked incomplete: {}", kept.display()))
            || last.ends_with("marked incomplete: ev/monte-carlo-runs.incomplete.csv"),
        "{last}"
    );
    let rows = std::fs::read_to_string(&kept).unwrap();
    let runs: Vec<&str> = rows
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(runs, ["0", "1", "2", "3"], "{rows}");
    assert!(!dir.path().join("ev/monte-carlo.json").exists());
    // On the FMU that does not crash the evaluation is written whole and
    // the incomplete file is gone.
    ok(&rsddpg(
        dir.path(),
        &[
            "evaluate",
            "--task",
            t,
            "--controller",
            "zero",
            "--runs",
            "10",
            "--out",
            "ev",
            "--fmu",
            good.to_str().unwrap(),
        ],
    ));
    assert!(dir.path().join("ev/monte-carlo.json").is_file());
    assert!(!kept.exists());
    let whole = std::fs::read_to_string(dir.path().join("ev/monte-carlo-runs.csv")).unwrap();
    assert!(whole.starts_with(rows.lines().next().unwrap()));
    assert!(
        whole.contains(rows.lines().nth(4).unwrap()),
        "{whole}\n{rows}"
    );
    // sweep and a study's jobs die the same way: one line, never silent.
    let o = rsddpg(
        dir.path(),
        &[
            "sweep",
            "--task",
            t,
            "--controller",
            "zero",
            "--param",
            "k",
            "--values",
            "1,2",
            "--runs",
            "10",
            "--out",
            "sw",
        ],
    );
    let err = failed(&o);
    assert!(
        err.lines()
            .last()
            .unwrap()
            .contains("died from signal 11 (SIGSEGV)"),
        "{err}"
    );
    let study = serde_json::json!({
        "name": "crash", "task": t, "episodes": 4, "seeds": [0],
        "variants": [{"name": "v"}], "evaluation": {"mc_runs": 4}
    });
    std::fs::write(dir.path().join("study.json"), study.to_string()).unwrap();
    ok(&rsddpg(
        dir.path(),
        &["study", "plan", "study.json", "--out", "st"],
    ));
    let o = rsddpg(dir.path(), &["study", "run", "st", "--jobs", "1"]);
    let err = failed(&o);
    assert!(
        err.contains("died from signal 11 (SIGSEGV) during training episode"),
        "{err}"
    );
    assert!(
        err.contains("`rsddpg study run DIR` again resumes the job"),
        "{err}"
    );
    assert!(dir.path().join("st/runs/v/seed0/checkpoint.bin").is_file());
}

#[test]
fn shared_state_is_safe_on_one_thread_and_a_leak_on_instantiate_is_no_limit() {
    let dir = tempfile::tempdir().unwrap();
    let plain = rsddpg_fixtures::decay3_fmu(dir.path(), None);
    let t = decay3_task(dir.path(), &plain);
    let t = t.to_str().unwrap();
    ok(&rsddpg(dir.path(), &["train", "--task", t, "--out", "run"]));
    let eval = |fmu: &Path, extra: &[&str]| {
        let mut args = vec![
            "evaluate",
            "--task",
            t,
            "--controller",
            "run/policy.json",
            "--runs",
            "200",
            "--jobs",
            "2",
            "--json",
            "--fmu",
        ];
        let f = fmu.to_str().unwrap().to_owned();
        args.push(&f);
        args.extend_from_slice(extra);
        let o = rsddpg(dir.path(), &args);
        let err = ok(&o);
        let mut s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        s.as_object_mut().unwrap().remove("fmu");
        (s, err)
    };
    // The project's own classification: not ours, so one thread.
    let (reference, err) = eval(&plain, &[]);
    assert!(
        err.contains("Decay3 is not known to be thread-safe"),
        "{err}"
    );
    // Instances that share one global state, evaluated with --jobs 2: on
    // one thread, exactly the independent FMU's numbers.
    let global = rsddpg_fixtures::decay3_variant(dir.path(), None, &["GLOBAL_STATE"]);
    let (shared, _) = eval(&global, &[]);
    assert_eq!(shared, reference);
    // Told it is thread-safe, the plain FMU runs on 2 threads, the same
    // numbers (they never depend on the number of workers), no note.
    let (threaded, err) = eval(&plain, &["--fmu-thread-safe", "yes"]);
    assert_eq!(threaded, reference);
    assert!(!err.contains("not known to be thread-safe"), "{err}");
    // An FMU that runs out after 3 instantiations in a process: 200 runs
    // and a training run reuse their instances.
    let leaky = rsddpg_fixtures::decay3_variant(dir.path(), None, &["MAX_INSTANCES=3"]);
    let (few, _) = eval(&leaky, &[]);
    assert_eq!(few, reference);
    ok(&rsddpg(
        dir.path(),
        &[
            "train",
            "--task",
            t,
            "--fmu",
            leaky.to_str().unwrap(),
            "--out",
            "leaky",
        ],
    ));
}
