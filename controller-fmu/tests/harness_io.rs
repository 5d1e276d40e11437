//! A policy with a task io packaged as an FMU (`package::fmu_bytes` around
//! this build's cdylib) and loaded as any importer would, through the
//! harness: its variable table is the io's (inputs `theta_meas`,
//! `omega_meas`, output `u`, tunable setpoint `theta_ref`), and stepped
//! once per communication point it equals `Policy::act_raw` bit for bit —
//! alone on a grid (packaged as FMI 2.0 and as FMI 3.0: the same binary
//! behind either ABI), and in closed loop around the ServoMotor plant FMU.

use std::path::PathBuf;

use rsddpg_controller::Policy;
use rsddpg_controller_fmu::package::{fmu_bytes, fmu_bytes_for};
use rsddpg_controller_fmu::Law;
use rsddpg_harness::model_description::{Causality, Variability};
use rsddpg_harness::{Fmu, Instance};

const DT: f64 = 0.01;

/// The cdylib cargo built for this test (the test binary lives in
/// `target/<profile>/deps`, the library beside it and one level up).
fn cdylib() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let name = "librsddpg_controller_fmu.so";
    [deps.join(name), deps.parent().unwrap().join(name)]
        .into_iter()
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("no {name} beside {}", exe.display()))
}

/// The servo io fixture (`range`, `trim`, history `k`) packaged as an FMU
/// in `dir`; its policy text.
fn package(dir: &std::path::Path, range: [f64; 2], trim: f64, k: usize) -> (PathBuf, String) {
    package_for(dir, range, trim, k, 2)
}

/// [`package`] as FMI `version` 2 or 3.
fn package_for(
    dir: &std::path::Path,
    range: [f64; 2],
    trim: f64,
    k: usize,
    version: u8,
) -> (PathBuf, String) {
    let policy = rsddpg_fixtures::servo_io_policy(range, trim, k);
    let so = std::fs::read(cdylib()).unwrap();
    let bytes = if version == 2 {
        fmu_bytes(&so, Law::Policy, Some(policy.as_bytes())).unwrap()
    } else {
        fmu_bytes_for(&so, Law::Policy, Some(policy.as_bytes()), None, version).unwrap()
    };
    let path = dir.join(format!("servo-io-{k}-fmi{version}.fmu"));
    std::fs::write(&path, bytes).unwrap();
    (path, policy)
}

fn policy_of(text: &str) -> Policy {
    Policy::new(serde_json::from_str(text).unwrap()).unwrap()
}

fn init(inst: &mut Instance) {
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
}

const CASES: [([f64; 2], f64, usize); 3] = [
    ([-1.0, 1.0], 0.0, 0),
    ([-2.0, 6.0], 0.5, 2),
    ([-0.6, 1.0], 0.1, 1),
];

#[test]
fn the_io_fmu_declares_the_io_s_variables() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = package(dir.path(), [-2.0, 6.0], 0.5, 2);
    let fmu = Fmu::open(&path).unwrap();
    let md = fmu.model_description();
    let v = |n: &str| md.variable(n).unwrap();
    for n in ["theta_meas", "omega_meas"] {
        assert_eq!(v(n).causality, Causality::Input, "{n}");
    }
    assert_eq!(v("u").causality, Causality::Output);
    let r = v("theta_ref");
    assert_eq!(
        (r.causality, r.variability),
        (Causality::Parameter, Variability::Tunable)
    );
    assert!(md.variable("law").is_err() && md.variable("phi").is_err());
}

#[test]
fn the_io_fmu_stepped_once_per_point_equals_act_raw_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    for ((range, trim, k), version) in CASES.into_iter().flat_map(|c| [(c, 2), (c, 3)]) {
        let (path, text) = package_for(dir.path(), range, trim, k, version);
        let fmu = Fmu::open(&path).unwrap();
        assert_eq!(fmu.version(), format!("{version}.0"));
        let mut inst = Instance::new(&fmu, "ctrl").unwrap();
        let vr = |n: &str| inst.value_reference(n).unwrap();
        let (vth, vw, vu, vr_ref) = (vr("theta_meas"), vr("omega_meas"), vr("u"), vr("theta_ref"));
        init(&mut inst);
        let mut policy = policy_of(&text);
        let mut u = [0.0];
        // The setpoint's start (1) and zero inputs before any set.
        inst.get_real(&[vr_ref], &mut u).unwrap();
        assert_eq!(u, [1.0]);
        let mut saturated = 0;
        for step in 0..300 {
            let raw = [
                ((step * 7) as f64 * 0.29).sin() * 4.0,
                ((step * 3) as f64 * 0.5).cos() * 12.0,
            ];
            // The setpoint changes mid-run (tunable), once far off.
            let r = match step {
                0..100 => 1.0,
                100..200 => -0.4,
                _ => 2.5,
            };
            inst.set_real(&[vth, vw, vr_ref], &[raw[0], raw[1], r])
                .unwrap();
            inst.get_real(&[vu], &mut u).unwrap();
            let mut want = [0.0];
            policy.act_raw(&raw, &[r], &mut want);
            assert_eq!(
                u[0].to_bits(),
                want[0].to_bits(),
                "{range:?} trim {trim} k {k}: step {step}: FMU {} vs act_raw {}",
                u[0],
                want[0]
            );
            assert!(u[0] >= range[0] && u[0] <= range[1]);
            saturated += usize::from(u[0] == range[0] || u[0] == range[1]);
            inst.do_step(step as f64 * DT, DT, true).unwrap();
            // After the step the output still holds the command.
            inst.get_real(&[vu], &mut u).unwrap();
            assert_eq!(u[0].to_bits(), want[0].to_bits());
        }
        assert!(saturated < 300, "the grid reaches inside the range");
        // At the setpoint and at rest after a reset: the trim exactly.
        inst.reset().unwrap();
        init(&mut inst);
        inst.set_real(&[vth, vw, vr_ref], &[0.7, 0.0, 0.7]).unwrap();
        inst.get_real(&[vu], &mut u).unwrap();
        assert_eq!(u, [trim]);
    }
}

/// θ after each step of the servo plant in closed loop with `law`
/// (the command from the measured outputs and the setpoint 1 rad).
fn servo_loop(mut law: impl FnMut(f64, f64) -> f64) -> Vec<f64> {
    let plant = Fmu::open(rsddpg_fixtures::servo_fmu()).expect("ServoMotor.fmu");
    let mut p = Instance::new(&plant, "plant").unwrap();
    let vr = |n: &str| p.value_reference(n).unwrap();
    let (vu, vth, vw, vtheta) = (vr("u"), vr("theta_meas"), vr("omega_meas"), vr("theta"));
    init(&mut p);
    let (mut y, mut th) = ([0.0; 2], [0.0]);
    (0..150)
        .map(|k| {
            p.get_real(&[vth, vw], &mut y).unwrap();
            let u = law(y[0], y[1]);
            p.set_real(&[vu], &[u]).unwrap();
            p.do_step(k as f64 * DT, DT, true).unwrap();
            p.get_real(&[vtheta], &mut th).unwrap();
            th[0]
        })
        .collect()
}

#[test]
fn closed_loop_around_the_servo_plant_equals_act_raw_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    for (range, trim, k) in CASES {
        let (path, text) = package(dir.path(), range, trim, k);
        let ctrl = Fmu::open(&path).unwrap();
        let mut c = Instance::new(&ctrl, "ctrl").unwrap();
        let vr = |n: &str| c.value_reference(n).unwrap();
        let (vth, vw, vu) = (vr("theta_meas"), vr("omega_meas"), vr("u"));
        init(&mut c);
        let mut t = 0.0;
        let through_fmu = servo_loop(|th, w| {
            let mut u = [0.0];
            c.set_real(&[vth, vw], &[th, w]).unwrap();
            c.get_real(&[vu], &mut u).unwrap();
            c.do_step(t, DT, true).unwrap();
            t += DT;
            u[0]
        });
        let mut policy = policy_of(&text);
        let direct = servo_loop(|th, w| {
            let mut u = [0.0];
            policy.act_raw(&[th, w], &[1.0], &mut u);
            u[0]
        });
        assert_eq!(through_fmu.len(), direct.len());
        for (i, (a, b)) in through_fmu.iter().zip(&direct).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "{range:?} k {k}: step {i}");
        }
        assert!(direct.iter().any(|th| th.abs() > 1e-6), "the plant moved");
    }
}
