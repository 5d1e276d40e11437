//! `rsddpg study` end to end on the packaged FMU: plan (job count, resolved
//! configs, every bad-input error), run (`--jobs 1`, `--jobs 2` and
//! `--index` give byte-identical run folders; a killed job resumes to the
//! same bytes; a locked job refuses; a pre-trained folder is taken when its
//! config matches and refused when it differs) and summarize (every job
//! named; a partial study lists the missing ones).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::fmu;

/// Runs rsddpg (with `--fmu` for every subcommand but `study plan`).
fn rsddpg(args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rsddpg"));
    c.args(args);
    if args.get(1) != Some(&"plan") {
        c.arg("--fmu").arg(fmu());
    }
    c.output().unwrap()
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

/// The tiny study: 2 variants × 2 seeds, 4 episodes of 50 steps (well
/// under a second per job).
fn tiny_study() -> serde_json::Value {
    serde_json::json!({
        "name": "tiny",
        "description": "a test study",
        "preset": "rs-ddpg",
        "set": {
            "episode_steps": 50, "eval_every": 2, "eval_states": 2,
            "warmup_steps": 50, "batch_size": 16,
            "actor_hidden": [16, 16], "critic_hidden": [16, 16]
        },
        "episodes": 4,
        "seeds": [0, 1],
        "variants": [
            {"name": "base"},
            {"name": "sharp", "set": {"k_eta": 20.0}}
        ],
        "evaluation": {"mc_runs": 8, "mc_seed": 2027}
    })
}

fn write_study(dir: &Path, study: &serde_json::Value) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("study.json");
    std::fs::write(&p, serde_json::to_string_pretty(study).unwrap()).unwrap();
    p
}

fn plan(tmp: &Path, name: &str, study: &serde_json::Value) -> PathBuf {
    let f = write_study(&tmp.join(format!("{name}-src")), study);
    let dir = tmp.join(name);
    ok(&rsddpg(&[
        "study",
        "plan",
        f.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]));
    dir
}

/// Every file under `root`, relative path → bytes.
fn files_under(root: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

/// Every file under DIR/runs.
fn run_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    files_under(&dir.join("runs"))
}

fn assert_same_runs(a: &Path, b: &Path) {
    let (fa, fb) = (run_files(a), run_files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "same files"
    );
    for (k, v) in &fa {
        assert!(
            v == &fb[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn read_plan(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap()
}

#[test]
fn plan_resolves_every_variant_and_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let mut study = tiny_study();
    study["seeds"] = serde_json::json!([0, 1, 2]);
    let dir = plan(tmp.path(), "p", &study);
    let p = read_plan(&dir);
    // No task: the plan is as it was before tasks existed.
    assert!(p.get("task").is_none() && p["study"].get("task").is_none());
    let jobs = p["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 2 * 3, "variants × seeds");
    for (i, j) in jobs.iter().enumerate() {
        assert_eq!(j["index"], i);
        let (v, s) = (j["variant"].as_str().unwrap(), j["seed"].as_u64().unwrap());
        // Seed-major order.
        assert_eq!(s, (i / 2) as u64);
        assert_eq!(v, ["base", "sharp"][i % 2]);
        assert_eq!(j["run"], format!("runs/{v}/seed{s}"));
        let c = &j["config"];
        assert_eq!(c["seed"], s);
        assert_eq!(c["episodes"], 4);
        assert_eq!(c["episode_steps"], 50);
        assert_eq!(c["actor_hidden"], serde_json::json!([16, 16]));
        assert_eq!(c["k_eta"], if v == "sharp" { 20.0 } else { 5.0 });
        assert_eq!(c["preset"], "rs-ddpg");
        // The built-in quadrotor task's training layer, as `rsddpg train`
        // takes it (the real loop).
        assert_eq!(c["action_history"], 4);
        assert_eq!(c["eval_both"], true);
        assert!(c["randomize"].get("actuator_dead_time").is_some());
        assert_eq!(j["config_hash"].as_str().unwrap().len(), 16);
    }
    let hashes: std::collections::BTreeSet<&str> = jobs
        .iter()
        .map(|j| j["config_hash"].as_str().unwrap())
        .collect();
    assert_eq!(hashes.len(), 6, "every job's config is different");
    // Planning again gives the same plan.
    let again = plan(tmp.path(), "p2", &study);
    assert_eq!(read_plan(&again)["jobs"], p["jobs"]);
}

/// An edit of the tiny study that makes it invalid.
type Edit = Box<dyn Fn(&mut serde_json::Value)>;

#[test]
fn plan_rejects_bad_input_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "unknown key",
            Box::new(|s| s["variants"][1]["set"]["k_etaa"] = 3.into()),
            "unknown config key \"k_etaa\"",
        ),
        (
            "bad value",
            Box::new(|s| s["variants"][1]["set"]["reward"] = "cubic".into()),
            "invalid config",
        ),
        (
            "out of range",
            Box::new(|s| s["variants"][0]["set"]["critics"] = 3.into()),
            "critics must be 1 or 2",
        ),
        (
            "duplicate variant",
            Box::new(|s| s["variants"][1]["name"] = "base".into()),
            "two variants are named \"base\"",
        ),
        (
            "unknown preset",
            Box::new(|s| s["preset"] = "ppo".into()),
            "unknown preset",
        ),
        (
            "unknown study field",
            Box::new(|s| s["seedz"] = serde_json::json!([0])),
            "unknown field `seedz`",
        ),
        (
            "seed in set",
            Box::new(|s| s["variants"][0]["set"]["seed"] = 3.into()),
            "must not hold \"seed\"",
        ),
        (
            "mc seed equals the training evaluation seed",
            Box::new(|s| s["evaluation"]["mc_seed"] = 12345.into()),
            "equals the training evaluation seed",
        ),
        (
            "bad variant name",
            Box::new(|s| s["variants"][0]["name"] = "a/b".into()),
            "names a folder",
        ),
    ];
    for (what, edit, msg) in cases {
        let mut study = tiny_study();
        edit(&mut study);
        let src = write_study(&tmp.path().join("src"), &study);
        let out_dir = tmp.path().join(what.replace(' ', "-"));
        let err = fails(&rsddpg(&[
            "study",
            "plan",
            src.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]));
        assert!(err.contains(msg), "{what}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{what}: one line: {err}");
        assert!(!out_dir.join("plan.json").exists(), "{what}: no plan");
    }
}

#[test]
fn runners_give_byte_identical_run_folders_and_a_killed_job_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tiny_study();
    let (a, b, c, d) = (
        plan(tmp.path(), "a", &study),
        plan(tmp.path(), "b", &study),
        plan(tmp.path(), "c", &study),
        plan(tmp.path(), "d", &study),
    );
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    ok(&rsddpg(&["study", "run", &s(&a), "--jobs", "1"]));
    ok(&rsddpg(&["study", "run", &s(&b), "--jobs", "2"]));
    for i in 0..4 {
        ok(&rsddpg(&[
            "study",
            "run",
            &s(&c),
            "--index",
            &i.to_string(),
        ]));
    }
    let files = run_files(&a);
    assert_eq!(
        files.len(),
        4 * 6,
        "4 run folders of 6 files: {:?}",
        files.keys()
    );
    assert!(files.keys().all(|k| !k.ends_with("study.lock")));
    assert_same_runs(&a, &b);
    assert_same_runs(&a, &c);
    // The attempt records (wall clock, host) live outside the run folders.
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("jobs/sharp/seed1.json")).unwrap())
            .unwrap();
    assert_eq!(rec["attempts"][0]["outcome"], "completed");

    // Job 1 of d killed after 3 episodes: a checkpoint after episode 2, a
    // longer curve, the lock left behind; the re-run resumes and matches.
    for i in [0, 2, 3] {
        ok(&rsddpg(&[
            "study",
            "run",
            &s(&d),
            "--index",
            &i.to_string(),
        ]));
    }
    let err = fails(&rsddpg(&[
        "study",
        "run",
        &s(&d),
        "--index",
        "1",
        "--kill-after-episodes",
        "3",
    ]));
    assert!(err.contains("simulated kill"), "{err}");
    let run1 = d.join("runs/sharp/seed0");
    assert!(run1.join("checkpoint.bin").is_file());
    assert!(!run1.join("summary.json").exists());
    assert!(run1.join("study.lock").is_file(), "a kill leaves the lock");
    let curve = std::fs::read_to_string(run1.join("curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), 1 + 3, "{curve}");
    let err = ok(&rsddpg(&["study", "run", &s(&d), "--jobs", "2"]));
    assert!(err.contains("stale lock"), "{err}");
    assert!(err.contains("resuming after episode 2"), "{err}");
    assert!(err.contains("3 complete, 1 to run"), "{err}");
    assert_same_runs(&a, &d);

    // A finished study: nothing runs, nothing changes.
    let before = run_files(&a);
    let err = ok(&rsddpg(&["study", "run", &s(&a), "--jobs", "2"]));
    assert!(err.contains("4 complete, 0 to run"), "{err}");
    let err = ok(&rsddpg(&["study", "run", &s(&a), "--index", "3"]));
    assert!(err.contains("complete (4 episodes): skipped"), "{err}");
    assert!(before == run_files(&a));
}

#[test]
fn a_locked_job_refuses_and_a_mismatched_folder_is_never_overwritten() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = plan(tmp.path(), "l", &tiny_study());
    let s = dir.to_str().unwrap();
    // A live holder: this test process, on this host.
    let run0 = dir.join("runs/base/seed0");
    std::fs::create_dir_all(&run0).unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_owned();
    let lock = serde_json::json!({"pid": std::process::id(), "host": host}).to_string();
    std::fs::write(run0.join("study.lock"), &lock).unwrap();
    let err = fails(&rsddpg(&["study", "run", s, "--index", "0"]));
    assert!(err.contains("is locked by pid"), "{err}");
    assert!(err.contains("--force-unlock"), "{err}");
    assert_eq!(
        std::fs::read_to_string(run0.join("study.lock")).unwrap(),
        lock
    );
    assert!(!run0.join("config.json").exists(), "nothing written");
    let err = ok(&rsddpg(&[
        "study",
        "run",
        s,
        "--index",
        "0",
        "--force-unlock",
    ]));
    assert!(err.contains("forced lock"), "{err}");
    assert!(run0.join("summary.json").is_file());
    assert!(!run0.join("study.lock").exists(), "released");

    // A lock from another node: refused while fresh, stale once untouched
    // for --stale-after seconds (default 30 min).
    let run3 = dir.join("runs/sharp/seed1");
    std::fs::create_dir_all(&run3).unwrap();
    let other = serde_json::json!({"pid": 1, "host": "another-node"}).to_string();
    std::fs::write(run3.join("study.lock"), &other).unwrap();
    let err = fails(&rsddpg(&["study", "run", s, "--index", "3"]));
    assert!(err.contains("pid 1 on host another-node"), "{err}");
    let f = std::fs::File::options()
        .append(true)
        .open(run3.join("study.lock"))
        .unwrap();
    let two_hours = std::time::Duration::from_secs(7200);
    f.set_modified(std::time::SystemTime::now() - two_hours)
        .unwrap();
    let err = ok(&rsddpg(&["study", "run", s, "--index", "3"]));
    assert!(err.contains("taking over a stale lock"), "{err}");
    assert!(run3.join("summary.json").is_file());

    // Pre-trained with `rsddpg train` and the planned config: complete.
    let p = read_plan(&dir);
    let cfg1 = dir.join("job1.json");
    std::fs::write(&cfg1, p["jobs"][1]["config"].to_string()).unwrap();
    let run1 = dir.join("runs/sharp/seed0");
    ok(&rsddpg(&[
        "train",
        "--config",
        cfg1.to_str().unwrap(),
        "--out",
        run1.to_str().unwrap(),
    ]));
    // Pre-trained with another config: refused, left as it is.
    let run2 = dir.join("runs/base/seed1");
    ok(&rsddpg(&[
        "train",
        "--config",
        cfg1.to_str().unwrap(),
        "--set",
        "seed=1",
        "--set",
        "k_eta=7",
        "--out",
        run2.to_str().unwrap(),
    ]));
    let before = std::fs::read(run2.join("curve.csv")).unwrap();
    let err = fails(&rsddpg(&["study", "run", s, "--jobs", "2"]));
    assert!(err.contains("config differs from the plan"), "{err}");
    assert!(err.contains("k_eta: 7.0 (run) vs 5.0 (plan)"), "{err}");
    assert!(err.contains("nothing was started"), "{err}");
    let err = fails(&rsddpg(&["study", "run", s, "--index", "2"]));
    assert!(err.contains("config differs from the plan"), "{err}");
    assert_eq!(std::fs::read(run2.join("curve.csv")).unwrap(), before);
    let err = ok(&rsddpg(&["study", "run", s, "--index", "1"]));
    assert!(err.contains("skipped"), "{err}");
}

#[test]
fn summarize_names_every_job_and_lists_the_missing_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = plan(tmp.path(), "s", &tiny_study());
    let s = dir.to_str().unwrap();
    ok(&rsddpg(&["study", "run", s, "--index", "0"]));
    fails(&rsddpg(&[
        "study",
        "run",
        s,
        "--index",
        "3",
        "--kill-after-episodes",
        "3",
    ]));
    ok(&rsddpg(&["study", "summarize", s]));
    let md = std::fs::read_to_string(dir.join("STUDY.md")).unwrap();
    assert!(md.contains("# Study: tiny"), "{md}");
    assert!(md.contains("## Missing (3 of 4)"), "{md}");
    assert!(md.contains("- sharp seed0 (job 1): not started"), "{md}");
    assert!(md.contains("- base seed1 (job 2): not started"), "{md}");
    assert!(
        md.contains("- sharp seed1 (job 3): in progress: checkpoint after episode 2 of 4"),
        "{md}"
    );
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4);
    assert!(csv.contains("base,0,job 0,complete,"), "{csv}");

    ok(&rsddpg(&["study", "run", s, "--jobs", "2"]));
    let err = ok(&rsddpg(&["study", "summarize", s]));
    assert!(err.contains("4 of 4 runs evaluated"), "{err}");
    let md = std::fs::read_to_string(dir.join("STUDY.md")).unwrap();
    for (v, seed, job) in [
        ("base", 0, 0),
        ("sharp", 0, 1),
        ("base", 1, 2),
        ("sharp", 1, 3),
    ] {
        assert!(
            md.contains(&format!("| {v} | {seed} | job {job} | ")),
            "{v} seed{seed}: {md}"
        );
    }
    assert!(md.contains("Every job is complete."), "{md}");
    assert!(md.contains("Generated by `rsddpg study summarize"), "{md}");
    assert!(md.contains("8 Monte Carlo starts (seed 2027"), "{md}");
    // The command's smoothness beside the settling, in both tables and the CSV.
    assert_eq!(md.matches("| mean abs u | TV(u) |").count(), 2, "{md}");
    assert!(!md.contains("## Deployment"), "{md}");
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(header.len(), row.len(), "{csv}");
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    assert!(col("mc_u_tv").parse::<f64>().is_ok(), "{csv}");
    assert_eq!(col("deployment_success"), "", "{csv}");
    assert!(dir.join("study.png").is_file());
    assert!(dir.join("eval/sharp/seed1/monte-carlo.json").is_file());
    // Cached: the same report again.
    ok(&rsddpg(&["study", "summarize", s]));
    let md2 = std::fs::read_to_string(dir.join("STUDY.md")).unwrap();
    assert_eq!(md, md2);

    // Compacted (tools/results/compact.sh: curves gzipped, policies out of
    // the tree, POLICIES.md): summarising again refuses and leaves the
    // decided STUDY.md and study.csv as they were.
    let compact = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/results/compact.sh");
    let out = Command::new("sh").arg(&compact).arg(&dir).output().unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        said.contains("4 curves gzipped, 8 policy files removed"),
        "{said}"
    );
    assert!(dir.join("runs/base/seed0/curve.csv.gz").is_file());
    assert!(dir.join("POLICIES.md").is_file());
    let err = fails(&rsddpg(&["study", "summarize", s]));
    assert!(
        err.contains("was compacted (POLICIES.md): 4 finished run(s) have no policy.json"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(dir.join("STUDY.md")).unwrap(), md);
    assert_eq!(std::fs::read_to_string(dir.join("study.csv")).unwrap(), csv);
}

#[test]
fn reproduce_plan_only_is_a_study_of_presets_by_seeds() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("results");
    let o = out.to_str().unwrap();
    let err = ok(&rsddpg(&[
        "reproduce",
        "--plan-only",
        "--presets",
        "rs-ddpg,td3",
        "--seeds",
        "2",
        "--episodes",
        "2",
        "--set",
        "episode_steps=50",
        "--set",
        "warmup_steps=50",
        "--set",
        "batch_size=16",
        "--set",
        "eval_states=2",
        "--set",
        "actor_hidden=[16,16]",
        "--set",
        "critic_hidden=[16,16]",
        "--out",
        o,
    ]));
    assert!(err.contains("4 jobs (2 presets × 2 seeds"), "{err}");
    let p = read_plan(&out);
    let jobs = p["jobs"].as_array().unwrap();
    let runs: Vec<&str> = jobs.iter().map(|j| j["run"].as_str().unwrap()).collect();
    assert_eq!(
        runs,
        [
            "runs/rs-ddpg/seed0",
            "runs/td3/seed0",
            "runs/rs-ddpg/seed1",
            "runs/td3/seed1"
        ]
    );
    assert_eq!(jobs[3]["config"]["preset"], "td3");
    assert_eq!(jobs[3]["config"]["critics"], 2);
    // Every preset trains for the real loop (the quadrotor task's layer).
    for j in jobs {
        assert_eq!(j["config"]["action_history"], 4);
        assert_eq!(j["config"]["w_du"], 0.3);
    }
    assert_eq!(
        jobs[3]["config"]["actor_hidden"],
        serde_json::json!([16, 16])
    );
    assert!(!out.join("runs").exists(), "nothing trained");
    // Any runner then trains it into reproduce's layout.
    ok(&rsddpg(&["study", "run", o, "--index", "3"]));
    assert!(out.join("runs/td3/seed1/summary.json").is_file());
}

#[test]
fn external_runs_are_summarised_and_never_trained() {
    let tmp = tempfile::tempdir().unwrap();
    // A run trained elsewhere (here: a tiny `rsddpg train`).
    let prior = tmp.path().join("elsewhere/seed3");
    ok(&rsddpg(&[
        "train",
        "--seed",
        "3",
        "--episodes",
        "2",
        "--set",
        "episode_steps=50",
        "--set",
        "warmup_steps=50",
        "--set",
        "batch_size=16",
        "--set",
        "eval_states=2",
        "--set",
        "actor_hidden=[16,16]",
        "--set",
        "critic_hidden=[16,16]",
        "--out",
        prior.to_str().unwrap(),
    ]));
    let before = files_under(&tmp.path().join("elsewhere"));
    let mut study = tiny_study();
    study["seeds"] = serde_json::json!([0]);
    study["evaluation"]["deployment"] = true.into();
    study["variants"] = serde_json::json!([
        {"name": "base"},
        {"name": "prior", "runs": {"3": "../elsewhere/seed3"}}
    ]);
    let dir = plan(tmp.path(), "x", &study);
    let p = read_plan(&dir);
    assert_eq!(p["jobs"].as_array().unwrap().len(), 1);
    let ext = &p["external"][0];
    assert_eq!(
        (ext["variant"].as_str(), ext["seed"].as_u64()),
        (Some("prior"), Some(3))
    );
    assert!(ext["run"].as_str().unwrap().ends_with("elsewhere/seed3"));
    let s = dir.to_str().unwrap();
    let err = ok(&rsddpg(&["study", "run", s, "--jobs", "2"]));
    assert!(err.contains("1 jobs, 0 complete, 1 to run"), "{err}");
    ok(&rsddpg(&["study", "summarize", s]));
    let md = std::fs::read_to_string(dir.join("STUDY.md")).unwrap();
    assert!(md.contains("| prior | 3 | external | "), "{md}");
    // The deployment scenario, evaluated and cached per run.
    assert!(md.contains("## Deployment"), "{md}");
    assert!(md.contains("| **prior** | mean ± sd |"), "{md}");
    assert!(dir.join("eval/prior/seed3/deployment.json").is_file());
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let i = header
        .iter()
        .position(|h| *h == "deployment_success")
        .unwrap();
    for row in csv.lines().skip(1) {
        let v: f64 = row.split(',').nth(i).unwrap().parse().unwrap();
        assert!((0.0..=1.0).contains(&v), "{csv}");
    }
    assert!(md.contains("| base | 0 | job 0 | "), "{md}");
    assert!(md.contains("Every job is complete."), "{md}");
    // The external run is read, never written.
    assert!(before == files_under(&tmp.path().join("elsewhere")));

    // A missing external folder is a plan error.
    study["variants"][1]["runs"]["4"] = "../elsewhere/seed4".into();
    let src = write_study(&tmp.path().join("y-src"), &study);
    let err = fails(&rsddpg(&[
        "study",
        "plan",
        src.to_str().unwrap(),
        "--out",
        tmp.path().join("y").to_str().unwrap(),
    ]));
    assert!(err.contains("variant \"prior\" seed 4"), "{err}");
}

#[test]
fn a_child_refuses_a_job_the_study_was_planned_again_for() {
    // `--jobs` hands each child the config hash it read; a plan made again
    // in between (another job at that index) is refused, not trained.
    let tmp = tempfile::tempdir().unwrap();
    let dir = plan(tmp.path(), "replanned", &tiny_study());
    let p = read_plan(&dir);
    let h0 = p["jobs"][0]["config_hash"].as_str().unwrap().to_owned();
    let h1 = p["jobs"][1]["config_hash"].as_str().unwrap().to_owned();
    assert_ne!(h0, h1);
    let d = dir.to_str().unwrap();
    let err = fails(&rsddpg(&[
        "study",
        "run",
        d,
        "--index",
        "0",
        "--expect-config-hash",
        &h1,
    ]));
    assert!(err.contains("planned again"), "{err}");
    assert!(
        !dir.join("runs/base/seed0/config.json").exists(),
        "nothing trained"
    );
    ok(&rsddpg(&[
        "study",
        "run",
        d,
        "--index",
        "0",
        "--expect-config-hash",
        &h0,
    ]));
}
