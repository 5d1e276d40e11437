//! One model, two ABIs: the plant and the servo packaged as FMI 3.0
//! (`target/fmu/fmi3/`, the same binary behind its `fmi3*` functions and a
//! 3.0 model description generated from the same table) give the FMI 2.0
//! packages' trajectories bit for bit through the importer, and a training
//! run over the 3.0 servo gives the 2.0 run's curve and policy byte for
//! byte. (fmpy's view of the 3.0 packages: tests/fmi3_vs_fmpy.rs.)

use rsddpg_harness::{simulate, EnvSpec, Fmu, FmuEnv, SimOptions};
use rsddpg_trainer::{train, Preset, TrainOptions};

fn trace(fmu: &std::path::Path, start_values: &[(&str, f64)], dt: f64) -> Vec<u8> {
    let fmu = Fmu::open(fmu).unwrap();
    let opts = SimOptions {
        t_end: 2.0,
        dt,
        start_values: start_values
            .iter()
            .map(|(n, v)| ((*n).to_owned(), *v))
            .collect(),
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    };
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.csv");
    simulate(&fmu, &opts, None).unwrap().write_csv(&p).unwrap();
    std::fs::read(p).unwrap()
}

#[test]
fn the_fmi3_packages_give_the_fmi2_trajectories_bit_for_bit() {
    for (name, start, dt) in [
        (
            "QuadrotorAttitude.fmu",
            vec![
                ("phi0", 0.5),
                ("q0", -0.7),
                ("r0", 1.1),
                ("disturbance_mode", 2.0),
            ],
            0.01,
        ),
        (
            "ServoMotor.fmu",
            vec![("theta0", 1.0), ("sensor_noise_theta", 0.01)],
            0.005,
        ),
    ] {
        let two = match name {
            "QuadrotorAttitude.fmu" => rsddpg_fixtures::plant_fmu(),
            _ => rsddpg_fixtures::servo_fmu(),
        };
        let three = rsddpg_fixtures::fmi3_fmu(name);
        let md = Fmu::open(&three).unwrap();
        assert_eq!(md.model_description().fmi_version, "3.0", "{name}");
        assert_eq!(md.version(), "3.0");
        assert_eq!(trace(&two, &start, dt), trace(&three, &start, dt), "{name}");
    }
}

#[test]
fn training_over_the_fmi3_servo_is_the_fmi2_run_byte_for_byte() {
    let spec = EnvSpec {
        obs: vec!["theta_meas".into(), "omega_meas".into()],
        state: vec!["theta".into(), "omega".into()],
        act: vec!["u".into()],
        x0_params: vec!["theta0".into(), "omega0".into()],
        dt: 0.01,
    };
    let mut cfg = Preset::RsDdpg.config();
    cfg.episodes = 3;
    cfg.episode_steps = 100;
    cfg.warmup_steps = 100;
    cfg.eval_every = 3;
    cfg.eval_states = 2;
    cfg.obs_scale = vec![1.0, 10.0];
    cfg.x0_range = Some(vec![[-1.0, 1.0], [-2.0, 2.0]]);
    cfg.eval_nominal = None;
    let run = |fmu: std::path::PathBuf| {
        let dir = tempfile::tempdir().unwrap();
        let mut env = FmuEnv::new(&Fmu::open(fmu).unwrap(), spec.clone()).unwrap();
        train(&cfg, &mut env, dir.path(), TrainOptions::default()).unwrap();
        let read = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
        (read("curve.csv"), read("policy.json"))
    };
    let two = run(rsddpg_fixtures::servo_fmu());
    let three = run(rsddpg_fixtures::fmi3_fmu("ServoMotor.fmu"));
    assert!(two.0.len() > 100);
    assert_eq!(two, three);
}
