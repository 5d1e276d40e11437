//! `rsddpg evaluate`, `sweep` and `reproduce --skip-train` end to end on the
//! packaged FMU (small run counts; no training).

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::fmu;

fn rsddpg(cmd: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .arg(cmd)
        .arg("--fmu")
        .arg(fmu())
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// A one-layer PD-through-tanh policy (see eval/tests/fmu_scenarios.rs).
fn write_tiny_policy(path: &Path) {
    let deg = std::f64::consts::PI / 180.0;
    let c = [30.0 * deg, 30.0 * deg, 45.0 * deg, 1.0, 1.0, 1.0];
    let (kp, kd) = ([2.4, 2.4, 8.32], [0.6, 0.6, 2.08]);
    let mut w = vec![0.0f32; 18];
    for i in 0..3 {
        w[i * 6 + i] = (-kp[i] * c[i]) as f32;
        w[i * 6 + i + 3] = (-kd[i] * c[i + 3]) as f32;
    }
    let file = serde_json::json!({
        "format": "rsddpg-policy/1",
        "obs_scale": c,
        "layers": [{"inputs": 6, "outputs": 3, "activation": "tanh", "weights": w, "bias": [0.0, 0.0, 0.0]}],
        "meta": {"preset": "rs-ddpg"}
    });
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, file.to_string()).unwrap();
}

#[test]
fn evaluate_json_has_the_promised_fields_for_every_scenario() {
    for sc in [
        "nominal",
        "monte-carlo",
        "random-disturbance",
        "periodic-disturbance",
        "inertia",
        "sensor-noise",
        "actuator-lag",
        "latency",
        "deployment",
    ] {
        let out = ok(&rsddpg(
            "evaluate",
            &[
                "--controller",
                "pd",
                "--scenario",
                sc,
                "--runs",
                "3",
                "--json",
            ],
        ));
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        for f in [
            "scenario",
            "runs",
            "success_rate",
            "settling_time_median",
            "settling_time_p95",
            "settling_time_max",
            "rms_after",
            "peak_after",
            "u_mean_abs_median",
            "u_mean_abs_mean",
            "u_tv_median",
            "u_tv_mean",
        ] {
            assert!(v.get(f).is_some(), "{sc}: no {f} in {out}");
        }
        assert_eq!(v["scenario"], sc);
    }
}

#[test]
fn evaluate_delays_the_controller_as_simulate_does() {
    let json = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "--controller",
            "pd",
            "--scenario",
            "monte-carlo",
            "--runs",
            "4",
            "--json",
        ];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(&rsddpg("evaluate", &args))).unwrap()
    };
    let now = json(&[]);
    let late = json(&["--controller-delay", "3"]);
    let zero = json(&["--controller-delay", "3", "--controller-delay-fill", "zero"]);
    assert_eq!(now["controller_delay"], 0);
    assert_eq!(late["controller_delay"], 3);
    // Three steps late PD still settles, on another path; the fills differ.
    assert_eq!(late["success_rate"], 1.0);
    assert_ne!(late["iae_mean"], now["iae_mean"]);
    assert_ne!(late["iae_mean"], zero["iae_mean"]);
    // A deployment's 20 ms loop delay cannot hold 3 steps of exchange delay.
    let o = rsddpg(
        "evaluate",
        &[
            "--controller",
            "pd",
            "--scenario",
            "deployment",
            "--runs",
            "2",
            "--controller-delay",
            "3",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("shorter than the controller's exchange delay"),
        "{err}"
    );
}

#[test]
fn evaluate_out_writes_tables_traces_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("p.json");
    write_tiny_policy(&policy);
    let out = dir.path().join("ev");
    let o = rsddpg(
        "evaluate",
        &[
            "--controller",
            policy.to_str().unwrap(),
            "--scenario",
            "monte-carlo",
            "--runs",
            "5",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "Ixx=0.008",
        ],
    );
    let text = ok(&o);
    assert!(text.contains("success"), "{text}");
    let runs = std::fs::read_to_string(out.join("monte-carlo-runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 6);
    assert!(runs.contains("Ixx=0.008"));
    let traces = std::fs::read_to_string(out.join("monte-carlo-traces.csv")).unwrap();
    assert!(traces.starts_with("run,label,time,phi,theta,psi,p,q,r,u_x,u_y,u_z,tau_x,tau_y,tau_z"));
    assert_eq!(traces.lines().count(), 1 + 5 * 1001);
    assert!(out.join("fig06_monte_carlo.png").is_file());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("monte-carlo.json")).unwrap())
            .unwrap();
    assert_eq!(s["runs"], 5);
}

#[test]
fn bad_arguments_fail_with_one_line() {
    let o = rsddpg("evaluate", &["--controller", "pd", "--scenario", "nope"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unknown scenario"), "{err}");
    let o = rsddpg(
        "evaluate",
        &["--controller", "/no/such.json", "--scenario", "nominal"],
    );
    assert!(!o.status.success());
    let o = rsddpg(
        "evaluate",
        &[
            "--controller",
            "pd",
            "--scenario",
            "nominal",
            "--set",
            "Ixx",
        ],
    );
    assert!(!o.status.success());
}

#[test]
fn sweep_writes_csv_and_heatmap() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let text = ok(&rsddpg(
        "sweep",
        &[
            "--controller",
            "cascade",
            "--ixx-iyy-scales",
            "1,2",
            "--izz-scales",
            "1",
            "--runs",
            "3",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    assert_eq!(text.lines().count(), 3, "{text}");
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv"))
            .unwrap()
            .lines()
            .count(),
        3
    );
    assert!(out.join("sweep.png").is_file());
}

#[test]
fn reproduce_skip_train_evaluates_existing_runs_and_writes_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("results");
    for seed in ["seed0", "seed1"] {
        let run = root.join("runs/rs-ddpg").join(seed);
        write_tiny_policy(&run.join("policy.json"));
        std::fs::write(
            run.join("curve.csv"),
            "episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time\n1,5,0.1,1,1,,,\n2,6,0.1,1,1,1500,0.9,1.2\n",
        )
        .unwrap();
    }
    let o = rsddpg(
        "reproduce",
        &[
            "--skip-train",
            "--mc-runs",
            "6",
            "--sweep-runs",
            "2",
            "--ixx-iyy-scales",
            "1",
            "--izz-scales",
            "1,2",
            "--out",
            root.to_str().unwrap(),
        ],
    );
    ok(&o);
    let report = std::fs::read_to_string(root.join("REPORT.md")).unwrap();
    for needle in [
        "| rs-ddpg (2 seeds) |",
        "| pd (classical) |",
        "| cascade (classical) |",
        "Training skipped",
        "fig03_nominal_angles.png",
        "fig01_learning_curves.png",
        "Git revision",
    ] {
        assert!(report.contains(needle), "missing {needle:?}:\n{report}");
    }
    assert!(root.join("rs-ddpg-policy.json").is_file());
    assert!(root.join("eval/summary.csv").is_file());
    assert!(root.join("eval/rs-ddpg/seed1/monte-carlo.json").is_file());
    assert!(root.join("sweep/pd.csv").is_file());
    assert!(root.join("figures/sweep_rs-ddpg.png").is_file());
}

#[test]
fn plot_curves_groups_runs_by_preset() {
    let dir = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for (preset, seed) in [("rs-ddpg", 0), ("rs-ddpg", 1), ("ddpg", 0)] {
        let d = dir.path().join(format!("{preset}-{seed}"));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join("config.json"),
            format!("{{\"preset\": \"{preset}\"}}"),
        )
        .unwrap();
        let score = if preset == "ddpg" {
            -1e5
        } else {
            1500.0 + seed as f64
        };
        std::fs::write(
            d.join("curve.csv"),
            format!("episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time\n1,1,0.1,1,1,,,\n10,2,0.2,1,1,{score},0.5,1.5\n20,3,0.3,1,1,{score},0.7,1.2\n"),
        )
        .unwrap();
        runs.push(d);
    }
    let out = dir.path().join("c.png");
    let o = Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args(["plot", "curves"])
        .args(&runs)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("rs-ddpg: 2 runs"));
    assert!(out.is_file());
}

#[test]
fn a_misspelt_controller_is_unknown_in_evaluate_and_sweep() {
    for cmd in ["evaluate", "sweep"] {
        let mut args = vec!["--controller", "cascde"];
        if cmd == "evaluate" {
            args.extend(["--scenario", "nominal"]);
        }
        let o = rsddpg(cmd, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{cmd}");
        assert!(
            err.contains("unknown controller 'cascde' (pd, cascade, zero, or a policy file)"),
            "{cmd}: {err}"
        );
        assert_eq!(err.lines().count(), 1, "{cmd}: {err}");
    }
}
