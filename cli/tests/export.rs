//! `rsddpg export-fmu` / `export-ssp` end to end (the controller template
//! is built with `cargo xtask fmu` when missing), and `simulate
//! --controller-delay`: archives as documented (a policy with a task io:
//! its own variable table, the servo loop wired by the io); bad input gives
//! a one-line error, a non-zero exit and writes nothing.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::fmu;

fn rsddpg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rsddpg"))
        .args(args)
        .output()
        .unwrap()
}

/// `rsddpg export-fmu --controller SPEC --out OUT`, which must succeed; its
/// log (stderr).
fn export_fmu(spec: &str, out: &Path) -> String {
    let o = rsddpg(&[
        "export-fmu",
        "--controller",
        spec,
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "export-fmu {spec}: {err}");
    err
}

fn entries(path: &Path) -> Vec<String> {
    let z = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut v: Vec<String> = z.file_names().map(String::from).collect();
    v.sort();
    v
}

fn entry(path: &Path, name: &str) -> String {
    let mut z = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut s = String::new();
    z.by_name(name).unwrap().read_to_string(&mut s).unwrap();
    s
}

/// A policy file without a task io (the ideal-loop default's, trained
/// before issue 18's io): exported on the template, `law` 0.
fn policy_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/ideal-loop/rs-ddpg/seed0/policy.json")
}

/// The reproduction's selected policy: trained through the quadrotor task,
/// so it records the task's io (issue 18).
fn saved_policy_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/rs-ddpg-policy.json")
}

/// The `law` ScalarVariable's Integer start in a model description.
fn law_start(md: &str) -> &str {
    let at = md.find(r#"name="law""#).expect("law variable");
    let rest = &md[at..];
    let s = rest.find("start=\"").unwrap() + 7;
    &rest[s..s + rest[s..].find('"').unwrap()]
}

#[test]
fn export_fmu_writes_the_law_and_the_policy() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.fmu");
    export_fmu("cascade", &out);
    assert_eq!(
        entries(&out),
        [
            "binaries/linux64/RsddpgController.so",
            "modelDescription.xml",
            "resources/README.txt",
            "resources/controller.json"
        ]
    );
    assert_eq!(law_start(&entry(&out, "modelDescription.xml")), "2");

    let policy = policy_path();
    let out = dir.path().join("p.fmu");
    export_fmu(policy.to_str().unwrap(), &out);
    assert_eq!(law_start(&entry(&out, "modelDescription.xml")), "0");
    assert_eq!(
        entry(&out, "resources/policy.json"),
        std::fs::read_to_string(&policy).unwrap(),
        "the policy file is copied byte for byte"
    );

    // A policy with the quadrotor task's io gets the io's table: the
    // same inputs and outputs, the task's setpoints, no law switch.
    let saved = saved_policy_path();
    let out = dir.path().join("s.fmu");
    export_fmu(saved.to_str().unwrap(), &out);
    let md = entry(&out, "modelDescription.xml");
    for v in ["phi", "r", "phi_ref", "psi_ref", "u_x", "u_z"] {
        assert!(md.contains(&format!("name=\"{v}\"")), "{v}: {md}");
    }
    assert!(!md.contains(r#"name="law""#), "{md}");
    assert_eq!(
        entry(&out, "resources/policy.json"),
        std::fs::read_to_string(&saved).unwrap(),
        "the policy file is copied byte for byte"
    );
}

#[test]
fn export_fmu_bad_input_is_a_one_line_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let malformed = dir.path().join("malformed.json");
    std::fs::write(
        &malformed,
        "{\"format\": \"rsddpg-policy/1\", \"layers\": [",
    )
    .unwrap();
    let shape = dir.path().join("shape.json");
    std::fs::write(
        &shape,
        r#"{"format": "rsddpg-policy/1", "obs_scale": [1, 1],
            "layers": [{"inputs": 2, "outputs": 3, "activation": "tanh",
                        "weights": [0, 0, 0, 0, 0, 0], "bias": [0, 0, 0]}]}"#,
    )
    .unwrap();
    let missing = dir.path().join("missing.json");
    let cases = [
        (missing.to_str().unwrap(), "cannot read policy file"),
        (malformed.to_str().unwrap(), "is not a policy file"),
        (shape.to_str().unwrap(), "6 → 3"),
        ("zero", "unknown controller"),
        ("lqr", "unknown controller"),
    ];
    for (spec, why) in cases {
        for cmd in ["export-fmu", "export-ssp"] {
            let out = dir.path().join("out.bin");
            let o = rsddpg(&[cmd, "--controller", spec, "--out", out.to_str().unwrap()]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{cmd} {spec}: {err}");
            assert_eq!(err.lines().count(), 1, "{cmd} {spec}: one line: {err}");
            assert!(
                err.starts_with("error: ") && err.contains(why),
                "{cmd} {spec}: {err}"
            );
            assert!(!out.exists(), "{cmd} {spec}: nothing written");
        }
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn export_ssp_connects_both_fmus_and_binds_start_values() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("loop.ssp");
    let plant = fmu();
    let o = rsddpg(&[
        "export-ssp",
        "--controller",
        "pd",
        "--fmu",
        plant.to_str().unwrap(),
        "--set",
        "phi0=0.5235987755982988",
        "--set",
        "disturbance_mode=2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        entries(&out),
        [
            "SystemStructure.ssd",
            "resources/QuadrotorAttitude.fmu",
            "resources/RsddpgController.fmu"
        ]
    );
    let ssd = entry(&out, "SystemStructure.ssd");
    assert!(ssd.contains(r#"<ssv:Parameter name="phi0"><ssv:Real value="0.5235987755982988"/>"#));
    assert!(ssd.contains(r#"<ssv:Parameter name="disturbance_mode"><ssv:Integer value="2"/>"#));
    assert_eq!(ssd.matches("<ssd:Connection ").count(), 9);

    for (set, why) in [
        ("nope=1", "not a variable"),
        ("phi=0.1", "only the plant's parameters"),
        ("disturbance_mode=1.5", "not an integer"),
    ] {
        let bad = dir.path().join("bad.ssp");
        let o = rsddpg(&[
            "export-ssp",
            "--controller",
            "pd",
            "--fmu",
            plant.to_str().unwrap(),
            "--set",
            set,
            "--out",
            bad.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(why), "{set}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!bad.exists());
    }
}

#[test]
fn a_task_io_policy_exports_its_own_table_and_wires_the_servo_loop() {
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("servo-io.json");
    let text = rsddpg_fixtures::servo_io_policy([-0.6, 1.0], 0.1, 1);
    std::fs::write(&policy, &text).unwrap();
    let out = dir.path().join("c.fmu");
    let err = export_fmu(policy.to_str().unwrap(), &out);
    assert!(
        err.contains("task io: inputs theta_meas, omega_meas; setpoints theta_ref; outputs u"),
        "{err}"
    );
    let md = entry(&out, "modelDescription.xml");
    for want in [
        r#"name="theta_meas" valueReference="0""#,
        r#"name="omega_meas" valueReference="1""#,
        r#"name="u" valueReference="2""#,
        r#"name="theta_ref" valueReference="3""#,
        r#"<Real min="-0.6" max="1"/>"#,
    ] {
        assert!(md.contains(want), "{want}");
    }
    assert!(!md.contains(r#"name="law""#) && !md.contains(r#"name="phi""#));
    assert_eq!(entry(&out, "resources/policy.json"), text, "byte for byte");

    let ssp = dir.path().join("servo.ssp");
    let servo = rsddpg_fixtures::servo_fmu();
    let o = rsddpg(&[
        "export-ssp",
        "--controller",
        policy.to_str().unwrap(),
        "--fmu",
        servo.to_str().unwrap(),
        "--set",
        "sensor_noise_theta=0.001",
        "--out",
        ssp.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        entries(&ssp),
        [
            "SystemStructure.ssd",
            "resources/RsddpgController.fmu",
            "resources/ServoMotor.fmu"
        ]
    );
    let ssd = entry(&ssp, "SystemStructure.ssd");
    assert_eq!(ssd.matches("<ssd:Connection ").count(), 3);
    for want in [
        r#"startElement="plant" startConnector="theta_meas" endElement="controller" endConnector="theta_meas""#,
        r#"startElement="plant" startConnector="omega_meas" endElement="controller" endConnector="omega_meas""#,
        r#"startElement="controller" startConnector="u" endElement="plant" endConnector="u""#,
        r#"source="resources/ServoMotor.fmu""#,
        r#"<ssv:Parameter name="sensor_noise_theta"><ssv:Real value="0.001"/>"#,
    ] {
        assert!(ssd.contains(want), "{want}\n{ssd}");
    }

    // On the quadrotor (the default plant) the io's variables are missing:
    // one line, nothing written.
    let bad = dir.path().join("bad.ssp");
    let o = rsddpg(&[
        "export-ssp",
        "--controller",
        policy.to_str().unwrap(),
        "--fmu",
        fmu().to_str().unwrap(),
        "--out",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains(r#"no Real output "omega_meas" to feed the controller"#),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!bad.exists());
}

#[test]
fn simulate_controller_delay_holds_the_previous_command() {
    let dir = tempfile::tempdir().unwrap();
    let plant = fmu();
    let run = |delay: &str, fill: &str, name: &str| -> (Vec<String>, Vec<Vec<f64>>) {
        let out = dir.path().join(name);
        let o = rsddpg(&[
            "simulate",
            "--fmu",
            plant.to_str().unwrap(),
            "--controller",
            "pd",
            "--set",
            "phi0=0.5",
            "--t-end",
            "0.05",
            "--controller-delay",
            delay,
            "--controller-delay-fill",
            fill,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&out).unwrap();
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_owned)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        (header, rows)
    };
    let (header, d0) = run("0", "initial", "d0.csv");
    let u_x = header
        .iter()
        .position(|c| c == "u_x")
        .expect("a u_x column");
    let (_, d1) = run("1", "initial", "d1.csv");
    let (_, z1) = run("1", "zero", "z1.csv");
    assert_eq!(d1[0][u_x], d0[0][u_x], "u_0 = law(y_0)");
    assert_eq!(d1[1][u_x], d0[0][u_x], "u_1 = law(y_0)");
    assert_ne!(d1[2][u_x], d0[2][u_x]);
    assert_eq!(z1[0][u_x], 0.0, "u_0 = 0 (start value)");
    assert_eq!(z1[1][u_x], 0.0, "u_1 = law(0) = 0 for PD");

    let o = rsddpg(&["simulate", "--controller-delay", "1", "--out", "x.csv"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("needs --controller"),
        "{err}"
    );
}

/// A random 12 → 10 relu → 3 policy with an action history of 2 commands
/// and the subtract correction.
fn history_policy(dir: &Path) -> std::path::PathBuf {
    let mut s: u64 = 0x2545_f491_4f6c_dd1d;
    let mut w = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * scale
            })
            .collect()
    };
    let text = serde_json::json!({
        "format": "rsddpg-policy/2",
        "obs_scale": rsddpg_quadrotor::plant::STATE_SCALE,
        "layers": [
            {"inputs": 12, "outputs": 10, "activation": "relu", "weights": w(120, 1.5), "bias": w(10, 0.2)},
            {"inputs": 10, "outputs": 3, "activation": "linear", "weights": w(30, 2.0), "bias": w(3, 0.2)}
        ],
        "actor_zero": {"form": "subtract", "x_ref": vec![0.0; 12], "activation": "tanh"},
        "history": 2,
        "meta": {"preset": "tiny-history"}
    });
    let path = dir.join("history-policy.json");
    std::fs::write(&path, text.to_string()).unwrap();
    path
}

/// The columns `names` of a trace CSV, by header name.
fn columns(path: &Path, names: &[&str]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| header.iter().position(|h| h == n).unwrap())
        .collect();
    lines
        .map(|l| {
            let row: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            idx.iter().map(|&i| row[i]).collect()
        })
        .collect()
}

#[test]
fn export_fmu_packages_a_history_policy() {
    let dir = tempfile::tempdir().unwrap();
    let policy = history_policy(dir.path());
    let out = dir.path().join("RsddpgController.fmu");
    export_fmu(policy.to_str().unwrap(), &out);
    assert_eq!(
        entry(&out, "resources/policy.json"),
        std::fs::read_to_string(&policy).unwrap()
    );
    // A history policy whose first layer does not fit is refused.
    let mut bad: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&policy).unwrap()).unwrap();
    bad["history"] = 3.into();
    let bad_path = dir.path().join("bad.json");
    std::fs::write(&bad_path, bad.to_string()).unwrap();
    let o = rsddpg(&[
        "export-fmu",
        "--controller",
        bad_path.to_str().unwrap(),
        "--out",
        dir.path().join("bad.fmu").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("history 3 × 3"),
        "{err}"
    );
}

#[test]
fn simulate_acts_through_a_history_policy_once_per_step() {
    use rsddpg_controller::Controller;
    let dir = tempfile::tempdir().unwrap();
    let policy = history_policy(dir.path());
    let plant = fmu();
    let obs = rsddpg_quadrotor::plant::OBS;
    let cmd = ["u_x", "u_y", "u_z"];
    let run = |delay: &str, fill: &str, name: &str| {
        let out = dir.path().join(name);
        let o = rsddpg(&[
            "simulate",
            "--fmu",
            plant.to_str().unwrap(),
            "--controller",
            policy.to_str().unwrap(),
            "--set",
            "phi0=0.5",
            "--set",
            "theta0=-0.3",
            "--t-end",
            "1",
            "--controller-delay",
            delay,
            "--controller-delay-fill",
            fill,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (columns(&out, &obs), columns(&out, &cmd))
    };
    // Row k: y_k and the command held on [t_k, t_k+1). Replayed through a
    // fresh Policy (history zero at the start: the run resets it).
    for (delay, fill) in [("0", "initial"), ("1", "initial"), ("1", "zero")] {
        let (y, u) = run(delay, fill, "t.csv");
        let mut p = rsddpg_controller::Policy::load(&policy).unwrap();
        let mut changed = 0;
        for k in 0..y.len() - 1 {
            let mut want = [0.0; 3];
            match (delay, fill, k) {
                ("0", _, _) => p.act(&y[k], &mut want),
                (_, "initial", 0) => p.peek(&y[0], &mut want),
                (_, "zero", 0) => {}
                (_, "zero", 1) => p.act(&[0.0; 6], &mut want),
                _ => p.act(&y[k - 1], &mut want),
            }
            assert_eq!(u[k], want, "delay {delay} fill {fill}: row {k}");
            changed += usize::from(p.history()[..3] != p.history()[3..]);
        }
        assert!(changed > 50, "the history moves: {changed}");
    }
}

#[test]
fn export_fmu_writes_an_fmi3_archive_that_acts_as_the_fmi2_one() {
    let dir = tempfile::tempdir().unwrap();
    let mut outs = Vec::new();
    for v in ["2", "3"] {
        let out = dir.path().join(format!("c{v}.fmu"));
        let o = rsddpg(&[
            "export-fmu",
            "--controller",
            policy_path().to_str().unwrap(),
            "--fmi",
            v,
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert!(err.contains(&format!("(FMI {v}.0, law policy")), "{err}");
        outs.push(out);
    }
    let names = entries(&outs[1]);
    assert!(names.contains(&"binaries/x86_64-linux/RsddpgController.so".to_owned()));
    assert!(entry(&outs[1], "modelDescription.xml").contains(r#"fmiVersion="3.0""#));
    // The same law through either ABI: the same commands, bit for bit.
    let commands = |path: &Path| {
        let fmu = rsddpg_harness::Fmu::open(path).unwrap();
        let mut inst = rsddpg_harness::Instance::new(&fmu, "c").unwrap();
        inst.setup_experiment(None, 0.0, None).unwrap();
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        let vr = |n: &str| inst.value_reference(n).unwrap();
        let ins: Vec<u32> = ["phi", "theta", "psi", "p", "q", "r"].map(vr).to_vec();
        let outs: Vec<u32> = ["u_x", "u_y", "u_z"].map(vr).to_vec();
        let mut got = Vec::new();
        for k in 0..50 {
            let y: Vec<f64> = (0..6).map(|i| ((k * 7 + i) as f64 * 0.37).sin()).collect();
            inst.set_real(&ins, &y).unwrap();
            let mut u = [0.0; 3];
            inst.get_real(&outs, &mut u).unwrap();
            got.extend(u.map(f64::to_bits));
            inst.do_step(k as f64 * 0.01, 0.01, true).unwrap();
        }
        got
    };
    assert_eq!(commands(&outs[0]), commands(&outs[1]));
    // Only 2 and 3.
    let o = rsddpg(&[
        "export-fmu",
        "--controller",
        "pd",
        "--fmi",
        "4",
        "--out",
        dir.path().join("x.fmu").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(!dir.path().join("x.fmu").exists());
}
