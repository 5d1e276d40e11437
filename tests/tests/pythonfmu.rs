//! An FMU exported by another tool: `MassSpringDamper.fmu`, built by
//! pythonfmu (PyPI) from tools/pythonfmu/MassSpringDamper.py, loaded and
//! stepped by our importer.
//!
//! pythonfmu's Linux binary calls the CPython C API without linking
//! libpython (a Python host such as fmpy provides it), so a Rust host must
//! load the libpython3.X.so of the Python that built the FMU into the global
//! symbol scope first ([`rsddpg_harness::fmu::preload_global`]). Inside
//! the FMU, `Py_Initialize` then starts that interpreter, which finds its
//! standard library from its compiled-in prefix; the model imports only the
//! standard library and the copy of pythonfmu the FMU carries in resources/.
//!
//! Everything runs in one `#[test]`, in order: the embedded interpreter is
//! process-wide (the first pythonfmu binary loaded starts it and finalises
//! it when unloaded), and the first check is the load *before* libpython is
//! global. Needs `cargo xtask test` (it builds the FMU into .venv-pythonfmu's
//! pythonfmu and sets `RSDDPG_PYTHONFMU_FMU`, `RSDDPG_PYTHONFMU_PYTHON` and
//! `RSDDPG_PYTHON`, fmpy's python), or tools/pythonfmu/build.sh and the
//! default paths.

mod support;
use support::msd::{
    command, real_params, steps_like_the_reference, Params, Reference, DT, P, STEPS,
};

use std::path::PathBuf;
use std::process::Command;

use rsddpg_harness::fmu::preload_global;
use rsddpg_harness::model_description::{Causality, VarType, Variability};
use rsddpg_harness::{
    simulate, Env, EnvSpec, Error, Fmu, FmuEnv, InputTable, Instance, InstanceOptions, SimOptions,
    Status,
};

/// `RSDDPG_PYTHONFMU_FMU`, else `<root>/target/fmu/MassSpringDamper.fmu`.
fn fmu_path() -> PathBuf {
    std::env::var_os("RSDDPG_PYTHONFMU_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| support::root().join("target/fmu/MassSpringDamper.fmu"))
}

/// The python that built the FMU: `RSDDPG_PYTHONFMU_PYTHON`, else
/// `<root>/.venv-pythonfmu/bin/python`.
fn pythonfmu_python() -> PathBuf {
    std::env::var_os("RSDDPG_PYTHONFMU_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| support::root().join(".venv-pythonfmu/bin/python"))
}

/// That interpreter's shared libpython.
fn libpython() -> PathBuf {
    support::msd::libpython_of(&pythonfmu_python())
}

/// 1: without libpython in the global scope the binary does not load, and
/// the error says why and what to do.
fn refuses_to_load_without_libpython(path: &std::path::Path) {
    let e = Fmu::open(path).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::LoadLibrary { .. }), "{msg}");
    assert!(msg.contains("undefined symbol: "), "{msg}");
    assert!(msg.contains("libpython3.X.so"), "{msg}");
}

/// 2: the model description pythonfmu writes, as parsed.
fn model_description_as_written(fmu: &Fmu) {
    let md = fmu.model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "MassSpringDamper");
    assert!(md
        .generation_tool
        .as_deref()
        .unwrap()
        .starts_with("PythonFMU "));
    let cs = &md.co_simulation;
    assert_eq!(cs.model_identifier, "MassSpringDamper");
    assert!(cs.needs_execution_tool);
    assert!(cs.can_handle_variable_communication_step_size);
    assert!(cs.can_get_and_set_fmu_state);
    assert!(cs.can_serialize_fmu_state);
    assert!(cs.can_not_use_memory_management_functions);
    assert_eq!(md.log_categories.len(), 5);
    let de = md.default_experiment.unwrap();
    assert_eq!((de.stop_time, de.step_size), (Some(10.0), Some(0.01)));
    let by = |n: &str| md.variables.iter().find(|v| v.name == n).unwrap();
    assert_eq!(by("F").causality, Causality::Input);
    for n in ["m", "k", "c", "F_c", "v_eps", "F_max", "x0", "v0"] {
        let v = by(n);
        assert_eq!(
            (v.causality, v.variability, v.ty),
            (Causality::Parameter, Variability::Fixed, VarType::Real),
            "{n}"
        );
    }
    assert_eq!(by("n_substeps").ty, VarType::Integer);
    for n in ["x", "v", "F_applied"] {
        assert_eq!(by(n).causality, Causality::Output, "{n}");
        assert!(by(n).start.is_none(), "{n}");
    }
    // 3 outputs, listed in ModelStructure/Outputs; pythonfmu writes no
    // InitialUnknowns (see fmpy validate below)
    assert_eq!(md.model_structure.outputs.len(), 3);
}

fn env_spec() -> EnvSpec {
    EnvSpec {
        obs: vec!["x".into(), "v".into()],
        state: Vec::new(),
        act: vec!["F".into()],
        x0_params: vec!["x0".into(), "v0".into()],
        dt: DT,
    }
}

/// The parameters other than the initial state, as reset overrides (the
/// Integer n_substeps through the same path).
fn overrides(p: &Params) -> Vec<(&'static str, f64)> {
    let mut v: Vec<_> = real_params(p)
        .into_iter()
        .filter(|(n, _)| *n != "x0" && *n != "v0")
        .collect();
    v.push(("n_substeps", f64::from(p.n_substeps)));
    v
}

/// Runs `steps` steps of `env` from its current point, checking each
/// observation against `r` bit for bit; returns the observations' bits.
fn run_env(env: &mut FmuEnv, r: &mut Reference, from: usize, steps: usize) -> Vec<[u64; 2]> {
    let mut obs = [0.0; 2];
    let mut out = Vec::with_capacity(steps);
    for k in from..from + steps {
        let u = command(k);
        env.step(&[u], &mut obs).unwrap();
        let h = (k + 1) as f64 * DT - k as f64 * DT;
        r.step(u, h);
        assert_eq!(
            [obs[0].to_bits(), obs[1].to_bits()],
            [r.x.to_bits(), r.v.to_bits()],
            "env step {k}: {obs:?} vs {:?}",
            [r.x, r.v]
        );
        out.push([obs[0].to_bits(), obs[1].to_bits()]);
    }
    out
}

/// 4: through FmuEnv, as training runs: two resets (fmi2Reset in between:
/// pythonfmu builds a fresh Python object) from different initial states,
/// each episode bit for bit the reference; FMU-state snapshot / restore and
/// serialisation round trips give the same continuation.
fn runs_as_an_env(fmu: &Fmu) {
    let mut env = FmuEnv::new(fmu, env_spec()).unwrap();
    assert_eq!((env.obs_dim(), env.act_dim()), (2, 1));
    let info = env.param_info("F_max").unwrap();
    assert!(info.real);
    assert_eq!(info.start, Some(5.0));
    assert_eq!((info.min, info.max), (None, None)); // pythonfmu writes no min/max
    assert!(!env.param_info("n_substeps").unwrap().real);
    assert!(env.param_info("x").unwrap_err().contains("an output"));
    let ov = overrides(&P);
    let mut obs = [0.0; 2];
    let mut first = Vec::new();
    for (episode, x0) in [[P.x0, P.v0], [-1.2, 0.25], [P.x0, P.v0]]
        .into_iter()
        .enumerate()
    {
        env.reset(&x0, &ov, &mut obs).unwrap();
        assert_eq!(obs, x0, "episode {episode}");
        let mut r = Reference::new(Params {
            x0: x0[0],
            v0: x0[1],
            ..P
        });
        let bits = run_env(&mut env, &mut r, 0, STEPS);
        if episode == 0 {
            first = bits;
        } else if episode == 2 {
            assert_eq!(bits, first, "the third episode replays the first");
        }
    }

    // snapshot at step 500 of a fresh episode, run on, restore, run again
    env.reset(&[P.x0, P.v0], &ov, &mut obs).unwrap();
    let mut r = Reference::new(P);
    run_env(&mut env, &mut r, 0, 500);
    let snap = env.snapshot().unwrap();
    let r_at = r.clone();
    let on = run_env(&mut env, &mut r, 500, 500);
    env.restore(&snap, &mut obs).unwrap();
    assert_eq!(env.steps(), 500);
    assert_eq!(obs, [r_at.x, r_at.v]);
    let again = run_env(&mut env, &mut r_at.clone(), 500, 500);
    assert_eq!(again, on, "restored: the same continuation");

    // serialise the snapshot (pythonfmu: the variables as JSON), restore
    // from the bytes in the same instance
    let inst = env.instance_mut();
    let state = inst.get_fmu_state().unwrap(); // at step 1000
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    let text = String::from_utf8(bytes.clone()).expect("pythonfmu serialises JSON");
    assert!(
        text.contains("\"x\"") && text.contains("\"n_substeps\": 7"),
        "{text}"
    );
    inst.free_fmu_state(state).unwrap();
    env.restore(&snap, &mut obs).unwrap();
    let inst = env.instance_mut();
    let back = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&back).unwrap();
    let mut y = [0.0; 2];
    let vr = [
        inst.value_reference("x").unwrap(),
        inst.value_reference("v").unwrap(),
    ];
    inst.get_real(&vr, &mut y).unwrap();
    assert_eq!([y[0].to_bits(), y[1].to_bits()], *on.last().unwrap());
    inst.free_fmu_state(back).unwrap();
    env.free_snapshot(snap).unwrap();
    eprintln!("pythonfmu: FmuEnv 3 episodes, snapshot/restore and serialisation agree bit for bit");
}

/// 5: a parameter the model refuses (Python raises in
/// exit_initialization_mode): pythonfmu turns the exception into fmi2Fatal;
/// our importer reports the failed call, and frees the instance cleanly.
/// pythonfmu logs nothing, not even the exception, unless loggingOn is on:
/// with it off the error says so, with it on it carries Python's message.
fn reports_a_python_exception(fmu: &Fmu) {
    let mut ov = overrides(&P);
    ov[0] = ("m", -1.0);
    for logging_on in [false, true] {
        let fmu = fmu.clone().with_instance_options(InstanceOptions {
            logging_on,
            ..InstanceOptions::default()
        });
        let mut env = FmuEnv::new(&fmu, env_spec()).unwrap();
        let mut obs = [0.0; 2];
        let e = env.reset(&[0.0, 0.0], &ov, &mut obs).unwrap_err();
        let msg = e.to_string();
        match &e {
            Error::Call {
                function, status, ..
            } => {
                assert_eq!(*function, "fmi2ExitInitializationMode", "{msg}");
                assert_eq!(*status, Status::Fatal, "{msg}");
            }
            other => panic!("expected a failed call, got {other}"),
        }
        if logging_on {
            assert!(msg.contains("out of range: m"), "{msg}");
        } else {
            assert!(msg.contains("loggingOn was off"), "{msg}");
        }
        assert!(
            env.step(&[0.0], &mut obs).is_err(),
            "no step after a failed reset"
        );
        drop(env); // fmi2FreeInstance after fmi2Fatal: allowed, must not crash
    }
}

/// 6: fmpy (a Python host) simulates the same FMU: the harness's
/// `simulate` and fmpy's simulate_fmu agree bit for bit
/// (tests/fmpy/harness_compare.py with tolerance 0).
fn agrees_with_fmpy(fmu: &Fmu, fmu_path: &std::path::Path) {
    let python = support::python();
    let dir = tempfile::tempdir().unwrap();
    let names = vec!["F".to_string()];
    let times = vec![0.0, 0.5123, 1.98765, 3.00031, 4.4444, 6.54321, 8.0017];
    let rows = vec![
        vec![0.0],
        vec![3.0],
        vec![-7.0],
        vec![1.25],
        vec![0.0],
        vec![4.5],
        vec![-2.0],
    ];
    let table = InputTable::new(names, times, rows).unwrap();
    let mut start_values: Vec<(String, f64)> = real_params(&P)
        .iter()
        .map(|(n, v)| (n.to_string(), *v))
        .collect();
    start_values.push(("n_substeps".into(), f64::from(P.n_substeps)));
    let opts = SimOptions {
        t_end: 10.0,
        dt: DT,
        start_values: start_values.clone(),
        start_strings: Vec::new(),
        input: Some(table.clone()),
        tolerance: None,
    };
    let trace = simulate(fmu, &opts, None).unwrap();
    assert_eq!(trace.n_rows(), STEPS + 1);
    let csv = dir.path().join("harness.csv");
    trace.write_csv(&csv).unwrap();
    let input = dir.path().join("input.csv");
    let mut s = "time,F\n".to_string();
    for &t in table.times() {
        s += &format!("{t:?},{:?}\n", table.values_at(t)[0]);
    }
    std::fs::write(&input, s).unwrap();
    let cases = serde_json::json!([{
        "name": "pythonfmu-msd",
        "fmu": fmu_path.display().to_string(),
        "start_values": start_values.iter().map(|(n, v)| (n.clone(), serde_json::json!(*v))).collect::<serde_json::Map<_, _>>(),
        "input": input.display().to_string(),
        "dt": DT,
        "t_end": 10.0,
        "harness": csv.display().to_string(),
    }]);
    let cases_path = dir.path().join("cases.json");
    std::fs::write(&cases_path, cases.to_string()).unwrap();
    let out = Command::new(&python)
        .arg(support::root().join("tests/fmpy/harness_compare.py"))
        .arg(&cases_path)
        .arg("0")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "harness and fmpy disagree on the pythonfmu FMU:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("pythonfmu: harness vs fmpy simulate_fmu: {}", stdout.trim());
}

/// 7: `fmpy validate`: pythonfmu 0.7.0 writes no
/// ModelStructure/InitialUnknowns, so the three outputs (initial
/// "calculated", the FMI default) are reported missing from it; that is the
/// only problem. (Declaring them initial="exact" would silence it but be
/// false: their initial value is x0, v0, clip(F).)
fn fmpy_validate_finds_only_the_missing_initial_unknowns(fmu_path: &std::path::Path) {
    let fmpy = support::python().with_file_name("fmpy");
    let out = Command::new(&fmpy)
        .arg("validate")
        .arg(fmu_path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", fmpy.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("1 problems were found"), "{stdout}");
    assert!(
        stdout.contains("ModelStructure/InitialUnknowns does not contain the expected set of variables. Expected {F_applied, v, x} but was {}."),
        "{stdout}"
    );
}

/// 8: each Fmu::open loads its own copy of the binary (its own extraction);
/// the first copy started the interpreter and finalises it when unloaded
/// (pythonfmu's library destructor). Unloading it while another copy has a
/// live instance, then loading a fresh copy after all are gone (a second
/// Py_Initialize), both keep working.
fn survives_unloading_another_copy(path: &std::path::Path) {
    let init = |fmu: &Fmu, name: &str| {
        let mut inst = Instance::new(fmu, name).unwrap();
        inst.setup_experiment(None, 0.0, None).unwrap();
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        inst
    };
    let a = Fmu::open(path).unwrap();
    let b = Fmu::open(path).unwrap();
    init(&a, "a").do_step(0.0, DT, true).unwrap();
    let mut ib = init(&b, "b");
    drop(a);
    ib.set_real_by_name("F", 1.0).unwrap();
    ib.do_step(0.0, DT, true).unwrap();
    assert!(ib.get_real_by_name("v").unwrap() > 0.0);
    drop(ib);
    drop(b);
    let c = Fmu::open(path).unwrap();
    init(&c, "c").do_step(0.0, DT, true).unwrap();
}

/// 7: a tiny task on it trains and evaluates through its task file
/// (tasks/mass-spring-damper.json) with no code written for it: the
/// evaluation's return and success rise over 16 short episodes, and the
/// generic task evaluation runs the selected policy.
fn trains_through_its_task_file(fmu: &Fmu) {
    use rsddpg_task::{Task, TaskEnv};
    let task = Task::load(&support::root().join("tasks/mass-spring-damper.json")).unwrap();
    task.check(fmu.model_description())
        .expect("the task fits the FMU");
    let sets: Vec<String> = [
        "episodes=16",
        "eval_every=4",
        "eval_states=5",
        "warmup_steps=250",
        "curriculum_episodes=12",
    ]
    .map(String::from)
    .to_vec();
    let cfg =
        rsddpg_trainer::Config::resolve_task(None, Some(&task.config_defaults()), None, &sets)
            .unwrap();
    let mut env = TaskEnv::new(&task, FmuEnv::new(fmu, task.env_spec()).unwrap());
    let dir = tempfile::tempdir().unwrap();
    let s = rsddpg_trainer::train(&cfg, &mut env, dir.path(), Default::default()).unwrap();
    let curve = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    let evals: Vec<(f64, f64)> = curve
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((f[5].parse().ok()?, f[6].parse().ok()?))
        })
        .collect();
    eprintln!("mass-spring-damper evaluations (return, success): {evals:?}");
    let best = s.best_eval.unwrap();
    assert!(
        best.mean_return > evals[0].0 && best.success > evals[0].1,
        "best {best:?}, first {:?}",
        evals[0]
    );
    // The selected policy on 10 Monte Carlo starts of the task.
    let policy = dir.path().join("policy.json");
    let p = rsddpg_eval::TaskProtocol {
        x0_range: task.x0_range(),
        nominal: task.nominal_x0(),
        x0_names: vec![],
        floor: task.success.floor,
        success_time: task.success.time,
        episode_steps: task.episode_steps(),
        window: rsddpg_eval::TaskProtocol::last_half(task.episode_time),
        params: vec![],
    };
    let ev = rsddpg_eval::evaluate_task(
        &p,
        0,
        10,
        1,
        &|_| false,
        || {
            Ok(TaskEnv::new(
                &task,
                FmuEnv::new(fmu, task.env_spec()).unwrap(),
            ))
        },
        || Ok(Box::new(rsddpg_controller::Policy::load(&policy)?)),
    )
    .unwrap();
    assert_eq!(ev.runs.len(), 11);
    assert!(ev.runs.iter().all(|r| r.metrics.finite));
}

#[test]
#[ignore = "needs the pythonfmu FMU, its Python and fmpy: run by cargo xtask test"]
fn pythonfmu_fmu_through_our_importer() {
    let path = fmu_path();
    assert!(
        path.is_file(),
        "{} missing: run tools/pythonfmu/build.sh (or cargo xtask test)",
        path.display()
    );
    refuses_to_load_without_libpython(&path);
    preload_global(libpython()).unwrap();
    let fmu = Fmu::open(&path).unwrap();
    model_description_as_written(&fmu);
    steps_like_the_reference(&fmu, "pythonfmu");
    runs_as_an_env(&fmu);
    reports_a_python_exception(&fmu);
    agrees_with_fmpy(&fmu, &path);
    fmpy_validate_finds_only_the_missing_initial_unknowns(&path);
    trains_through_its_task_file(&fmu);
    drop(fmu);
    survives_unloading_another_copy(&path);
}
