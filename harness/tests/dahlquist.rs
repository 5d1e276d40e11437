//! The harness on an FMU that is not ours: Dahlquist (dx/dt = -k x + u),
//! built from C source (tests/c-fmu) in the test setup, against its exact
//! solution.
//!
//! The FMU integrates with RK4 on sub-steps of at most internal_step = 1 ms;
//! RK4's global error for dx/dt = -k x is about (k h)^4 / 120 · k t · |x|,
//! < 1e-13 here, so 1e-10 is an honest tolerance (and 1e-6 with the step
//! forced to 0.1 s, where the error is ~1e-7).

mod common;

use rsddpg_harness::model_description::{Causality, Value, VarType};
use rsddpg_harness::{
    simulate, Env, EnvSpec, Error, Feedback, Fmu, FmuEnv, InputTable, Instance, SimOptions, Status,
};

fn exact(x0: f64, k: f64, u: f64, t: f64) -> f64 {
    u / k + (x0 - u / k) * (-k * t).exp()
}

#[test]
fn parses_the_dahlquist_description() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let md = fmu.model_description();
    assert_eq!(md.model_name, "Dahlquist");
    assert_eq!(md.co_simulation.model_identifier, "Dahlquist");
    assert!(md.co_simulation.can_get_and_set_fmu_state);
    assert!(md.co_simulation.can_serialize_fmu_state);
    assert!(md.co_simulation.can_handle_variable_communication_step_size);
    assert!(!md.co_simulation.can_interpolate_inputs);
    let x = md.variable("x").unwrap();
    assert_eq!(x.causality, Causality::Output);
    assert_eq!(x.start, Some(Value::Real(1.0)));
    assert_eq!(md.variable("steps").unwrap().ty, VarType::Integer);
    assert_eq!(
        md.variable("enabled").unwrap().start,
        Some(Value::Boolean(true))
    );
    assert_eq!(
        md.variable("label").unwrap().start,
        Some(Value::String("dahlquist".into()))
    );
    assert_eq!(md.variable("k").unwrap().unit.as_deref(), Some("1/s"));
    assert_eq!(md.variable("der(x)").unwrap().derivative, Some(1));
    assert_eq!(md.model_structure.outputs.len(), 2);
    assert_eq!(
        md.model_structure.derivatives[0].dependencies,
        Some(vec![1, 3])
    );
    let de = md.default_experiment.unwrap();
    assert_eq!((de.stop_time, de.step_size), (Some(5.0), Some(0.1)));
    assert_eq!(fmu.types_platform(), "default");
    assert_eq!(fmu.version(), "2.0");
}

#[test]
fn free_decay_matches_exp() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    for (k, x0, dt) in [(1.0, 1.0, 0.1), (3.0, -2.0, 0.01), (0.5, 4.0, 0.037)] {
        let opts = SimOptions {
            t_end: 5.0,
            dt,
            start_values: vec![("k".into(), k), ("x".into(), x0)],
            start_strings: Vec::new(),
            input: None,
            tolerance: None,
        };
        let tr = simulate(&fmu, &opts, None).unwrap();
        let (t, x) = (tr.column("time").unwrap(), tr.column("x").unwrap());
        assert!((t[t.len() - 1] - 5.0).abs() < 1e-12, "last row at t_end");
        let err = t
            .iter()
            .zip(&x)
            .map(|(&t, &x)| (x - exact(x0, k, 0.0, t)).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-10, "k={k} dt={dt}: max error {err:e}");
    }
}

#[test]
fn coarse_internal_step_is_still_within_the_rk4_bound() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let opts = SimOptions {
        t_end: 5.0,
        dt: 0.1,
        start_values: vec![("internal_step".into(), 0.1)],
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    };
    let tr = simulate(&fmu, &opts, None).unwrap();
    let err = tr
        .column("time")
        .unwrap()
        .iter()
        .zip(tr.column("x").unwrap())
        .map(|(&t, x)| (x - exact(1.0, 1.0, 0.0, t)).abs())
        .fold(0.0, f64::max);
    // (k h)^4/120 · max(k t e^{-kt}) ≈ 8.3e-7 · 0.37
    assert!(err < 1e-6 && err > 1e-9, "max error {err:e}");
}

#[test]
fn staircase_input_with_edges_off_the_grid_is_a_true_zero_order_hold() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let edges = [0.0, 0.737, 1.5, 2.2049];
    let levels = [0.0, 2.0, -1.0, 0.5];
    let table = InputTable::new(
        vec!["u".into()],
        edges.to_vec(),
        levels.iter().map(|&v| vec![v]).collect(),
    )
    .unwrap();
    let k = 2.0;
    let opts = SimOptions {
        t_end: 4.0,
        dt: 0.1,
        start_values: vec![("k".into(), k)],
        start_strings: Vec::new(),
        input: Some(table),
        tolerance: None,
    };
    let tr = simulate(&fmu, &opts, None).unwrap();
    assert_eq!(tr.n_rows(), 41, "rows only on the grid");
    // Piecewise exact solution.
    let solution = |t: f64| {
        let mut x = 1.0;
        let mut tc = 0.0;
        for i in 0..edges.len() {
            let t1 = if i + 1 < edges.len() {
                edges[i + 1]
            } else {
                f64::INFINITY
            };
            let te = t.min(t1);
            if te > tc {
                x = exact(x, k, levels[i], te - tc);
                tc = te;
            }
        }
        x
    };
    let (t, x, u) = (
        tr.column("time").unwrap(),
        tr.column("x").unwrap(),
        tr.column("u").unwrap(),
    );
    for i in 0..t.len() {
        assert!(
            (x[i] - solution(t[i])).abs() < 1e-10,
            "t={} x={} exact={}",
            t[i],
            x[i],
            solution(t[i])
        );
        // The recorded input is the one applied from t on.
        let expect = levels[edges.iter().rposition(|&e| e <= t[i] + 1e-12).unwrap()];
        assert_eq!(u[i], expect, "u at t={}", t[i]);
    }
}

#[test]
fn feedback_closes_the_loop() {
    // u = -g x turns dx/dt = -k x + u into decay at k + g, up to the
    // zero-order hold of u over each step (dt = 1 ms makes that small).
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let g = 1.0;
    let fb = Feedback {
        obs: vec!["x".into()],
        act: vec!["u".into()],
        law: Box::new(move |obs, u| u[0] = -g * obs[0]),
    };
    let opts = SimOptions {
        t_end: 2.0,
        dt: 0.001,
        start_values: vec![],
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    };
    let tr = simulate(&fmu, &opts, Some(fb)).unwrap();
    let x_end = *tr.column("x").unwrap().last().unwrap();
    assert!((x_end - (-4.0f64).exp()).abs() < 1e-4, "x(2) = {x_end}");
    let u = tr.column("u").unwrap();
    assert_eq!(u[0], -g * 1.0);
}

#[test]
fn controller_and_table_on_the_same_input_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let fb = Feedback {
        obs: vec!["x".into()],
        act: vec!["u".into()],
        law: Box::new(|_, u| u[0] = 0.0),
    };
    let opts = SimOptions {
        t_end: 1.0,
        dt: 0.1,
        start_values: vec![],
        start_strings: Vec::new(),
        input: Some(InputTable::new(vec!["u".into()], vec![0.0], vec![vec![1.0]]).unwrap()),
        tolerance: None,
    };
    let e = simulate(&fmu, &opts, Some(fb)).unwrap_err();
    assert!(
        e.to_string()
            .contains("both the controller and the input table"),
        "{e}"
    );
}

#[test]
fn typed_access_by_name_and_reference() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let mut inst = Instance::new(&fmu, "typed").unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.set_real_by_name("k", 2.0).unwrap();
    inst.set_string(&[6], &["hello"]).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_eq!(inst.get_real_by_name("k").unwrap(), 2.0);
    assert_eq!(inst.get_string(&[6]).unwrap(), vec!["hello".to_string()]);
    assert!(inst.get_boolean_by_name("enabled").unwrap());
    inst.do_step(0.0, 0.01, true).unwrap();
    assert_eq!(inst.get_integer_by_name("steps").unwrap(), 10);
    inst.set_boolean_by_name("enabled", false).unwrap();
    let x1 = inst.get_real_by_name("x").unwrap();
    inst.do_step(0.01, 0.01, true).unwrap();
    assert_eq!(
        inst.get_real_by_name("x").unwrap(),
        x1,
        "frozen when disabled"
    );
    assert_eq!(inst.get_number("steps").unwrap(), 20.0);
    assert_eq!(inst.last_successful_time().unwrap(), 0.02);
    assert!(!inst.terminated().unwrap());
    // Type errors and unknown names.
    assert!(matches!(
        inst.get_integer_by_name("x"),
        Err(Error::WrongType { ref name, .. }) if name == "x"
    ));
    assert!(matches!(
        inst.set_number("nope", 1.0),
        Err(Error::UnknownVariable { ref name, .. }) if name == "nope"
    ));
    assert!(matches!(
        inst.set_number("enabled", 0.5),
        Err(Error::WrongType { .. })
    ));
    // Mismatched lengths are refused before the FMU sees them.
    assert!(matches!(
        inst.set_real(&[1, 2], &[1.0]),
        Err(Error::InvalidArgument(_))
    ));
    inst.terminate().unwrap();
}

#[test]
fn fmu_errors_carry_the_fmus_log_messages() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let mut inst = Instance::new(&fmu, "bad-k").unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.set_real_by_name("k", -1.5).unwrap();
    inst.enter_initialization_mode().unwrap();
    let e = inst.exit_initialization_mode().unwrap_err();
    match &e {
        Error::Call {
            function,
            status,
            instance,
            log,
            ..
        } => {
            assert_eq!(*function, "fmi2ExitInitializationMode");
            assert_eq!(*status, Status::Error);
            assert_eq!(instance, "bad-k");
            assert_eq!(log.0.len(), 1);
            // Formatted by the C shim from the FMU's "%s" + its own printf.
            assert_eq!(log.0[0].message, "k = -1.5 must be >= 0");
            assert_eq!(log.0[0].category, "logStatusError");
            assert_eq!(log.0[0].instance, "bad-k");
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(e.to_string().contains("k = -1.5 must be >= 0"), "{e}");
    // fmi2Reset recovers the instance.
    inst.reset().unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    // A step at the wrong time is refused with the FMU's explanation.
    let e = inst.do_step(1.0, 0.1, true).unwrap_err();
    assert!(e.to_string().contains("but the FMU is at 0"), "{e}");
}

#[test]
fn fmu_state_get_set_serialize() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let mut inst = Instance::new(&fmu, "state").unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.5, false).unwrap();
    let mut s = inst.get_fmu_state().unwrap();
    let x_half = inst.get_real_by_name("x").unwrap();
    inst.do_step(0.5, 0.5, false).unwrap();
    let x_one = inst.get_real_by_name("x").unwrap();
    inst.set_fmu_state(&s).unwrap();
    assert_eq!(inst.get_real_by_name("x").unwrap(), x_half);
    let bytes = inst.serialize_fmu_state(&s).unwrap();
    inst.do_step(0.5, 0.5, false).unwrap();
    assert_eq!(
        inst.get_real_by_name("x").unwrap(),
        x_one,
        "replay is bit-identical"
    );
    inst.update_fmu_state(&mut s).unwrap();
    // Deserialize into a second instance and continue there.
    let mut other = Instance::new(&fmu, "other").unwrap();
    let s2 = other.deserialize_fmu_state(&bytes).unwrap();
    other.set_fmu_state(&s2).unwrap();
    assert_eq!(other.get_real_by_name("x").unwrap(), x_half);
    other.do_step(0.5, 0.5, false).unwrap();
    assert_eq!(other.get_real_by_name("x").unwrap(), x_one);
    // A state is bound to its instance.
    assert!(matches!(
        inst.set_fmu_state(&s2),
        Err(Error::InvalidArgument(_))
    ));
    assert!(other.deserialize_fmu_state(b"junk").is_err());
    inst.free_fmu_state(s).unwrap();
    other.free_fmu_state(s2).unwrap();
}

#[test]
fn env_resets_per_episode_and_runs_in_parallel_threads() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let spec = EnvSpec {
        obs: vec!["x".into()],
        state: vec![],
        act: vec!["u".into()],
        x0_params: vec!["x".into()],
        dt: 0.1,
    };
    let handles: Vec<_> = (0..4)
        .map(|i| {
            let fmu = fmu.clone();
            let spec = spec.clone();
            std::thread::spawn(move || {
                let mut env = FmuEnv::new(&fmu, spec).unwrap();
                let mut obs = [0.0];
                let x0 = 1.0 + i as f64;
                for episode in 0..3 {
                    let k = if episode == 1 { 2.0 } else { 1.0 };
                    let params: Vec<(&str, f64)> = if episode == 1 {
                        vec![("k", 2.0)]
                    } else {
                        vec![]
                    };
                    env.reset(&[x0], &params, &mut obs).unwrap();
                    assert_eq!(obs[0], x0);
                    for _ in 0..20 {
                        env.step(&[0.0], &mut obs).unwrap();
                    }
                    assert!((env.time() - 2.0).abs() < 1e-12);
                    // The override lasted one episode only.
                    assert!(
                        (obs[0] - exact(x0, k, 0.0, 2.0)).abs() < 1e-10,
                        "episode {episode}"
                    );
                }
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap();
    }
}

#[test]
fn env_snapshots_branch_an_episode() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let spec = EnvSpec {
        obs: vec!["x".into()],
        state: vec![],
        act: vec!["u".into()],
        x0_params: vec![],
        dt: 0.1,
    };
    let mut env = FmuEnv::new(&fmu, spec).unwrap();
    let mut obs = [0.0];
    env.reset(&[], &[], &mut obs).unwrap();
    env.step(&[1.0], &mut obs).unwrap();
    let snap = env.snapshot().unwrap();
    env.step(&[1.0], &mut obs).unwrap();
    let a = obs[0];
    env.restore(&snap, &mut obs).unwrap();
    assert_eq!(env.steps(), 1);
    env.step(&[1.0], &mut obs).unwrap();
    assert_eq!(obs[0], a);
    env.free_snapshot(snap).unwrap();
    // Misuse: wrong lengths.
    assert!(env.step(&[1.0, 2.0], &mut obs).is_err());
    assert!(env.reset(&[1.0], &[], &mut obs).is_err());
}

#[test]
fn trace_files_have_header_rows_and_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let opts = SimOptions {
        t_end: 1.0,
        dt: 0.25,
        start_values: vec![("k".into(), 2.0)],
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    };
    let tr = simulate(&fmu, &opts, None).unwrap();
    let csv = dir.path().join("out.csv");
    tr.write(&csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "time,x,steps,u");
    assert_eq!(lines.len(), 6);
    assert!(lines[1].starts_with("0.0,1.0,0.0,0.0"));
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out.json")).unwrap())
            .unwrap();
    assert_eq!(side["guid"], fmu.model_description().guid.as_str());
    assert_eq!(side["parameters"]["k"], 2.0);
    assert_eq!(side["parameters"]["label"], "dahlquist");
    assert_eq!(side["parameters"]["enabled"], true);
    assert_eq!(side["units"]["time"], "s");
}

#[test]
fn extracted_files_are_removed_with_the_last_handle() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let extracted = fmu.extracted_dir().to_path_buf();
    assert!(extracted.join("modelDescription.xml").exists());
    assert!(fmu.resource_uri().starts_with("file:///"));
    let inst = Instance::new(&fmu, "keeps-it-alive").unwrap();
    drop(fmu);
    assert!(extracted.exists(), "an instance keeps the FMU alive");
    drop(inst);
    assert!(!extracted.exists());
}

#[test]
fn thread_safety_markers() {
    fn send<T: Send>() {}
    fn send_sync<T: Send + Sync>() {}
    send::<FmuEnv>();
    send::<Instance>();
    send::<rsddpg_harness::FmuState>();
    send_sync::<Fmu>();
}
