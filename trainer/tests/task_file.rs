//! Training through a task file (`rsddpg_task::taskfile`, `TaskEnv`).
//!
//! - The quadrotor through `tasks/quadrotor.json` is the quadrotor without
//!   it: the same curve.csv and policy weights byte for byte (a short run
//!   here, with the task's real-loop training layers as a plain config;
//!   the committed seed-0 curve retrains byte for byte through it, docs/tasks.md).
//! - A short run on the servo task (a plant nobody wrote the trainer for,
//!   with a setpoint drawn per episode) raises the evaluation's success
//!   and return above the first evaluation's.

use rsddpg_harness::{Fmu, FmuEnv};
use rsddpg_task::{Task, TaskEnv};
use rsddpg_trainer::{train, Config, Confirm, TrainOptions};

fn short() -> Vec<String> {
    [
        "episodes=3",
        "episode_steps=200",
        "warmup_steps=150",
        "eval_every=1",
        "eval_states=3",
    ]
    .map(String::from)
    .to_vec()
}

fn policy_without_io(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("policy.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let m = v.as_object_mut().unwrap();
    m.remove("io");
    m.remove("meta");
    v
}

#[test]
fn the_quadrotor_through_its_task_file_trains_the_same_bytes() {
    let root = rsddpg_fixtures::workspace_root();
    let fmu = Fmu::open(rsddpg_fixtures::plant_fmu()).expect("open the FMU");
    let task = Task::load(&root.join("tasks/quadrotor.json")).expect("the task file");
    task.check(fmu.model_description()).expect("fits the FMU");

    // The task's training layers (its reward keys, randomisation and
    // config: the real loop of issue 17) as a plain config file, so that
    // the two runs differ only in the environment: FmuEnv alone, or the
    // task's TaskEnv over it.
    let mut layers = serde_json::Map::new();
    layers.extend(task.reward.clone());
    layers.insert("randomize".into(), task.randomize.clone().into());
    layers.extend(task.config.clone());
    // The plant's interface, which the bare FMU environment does not carry.
    let defaults = task.config_defaults();
    for key in ["obs_scale", "eval_nominal"] {
        layers.insert(key.into(), defaults[key].clone());
    }
    assert!(
        layers.contains_key("action_history") && !task.randomize.is_empty(),
        "the quadrotor task trains for the real loop"
    );
    let plain_cfg = Config::resolve(None, Some(&layers.into()), &short()).unwrap();
    let mut plain_env = FmuEnv::new(&fmu, rsddpg_quadrotor::plant::env_spec()).unwrap();
    let plain = tempfile::tempdir().unwrap();
    train(
        &plain_cfg,
        &mut plain_env,
        plain.path(),
        TrainOptions::default(),
    )
    .unwrap();

    let task_cfg =
        Config::resolve_task(None, Some(&task.config_defaults()), None, &short()).unwrap();
    assert!(task_cfg.x0_range.is_some() && task_cfg.io.is_some());
    let mut task_env = TaskEnv::new(&task, FmuEnv::new(&fmu, task.env_spec()).unwrap());
    let through = tempfile::tempdir().unwrap();
    train(
        &task_cfg,
        &mut task_env,
        through.path(),
        TrainOptions::default(),
    )
    .unwrap();

    let curve = |d: &tempfile::TempDir| std::fs::read(d.path().join("curve.csv")).unwrap();
    assert_eq!(curve(&plain), curve(&through), "curve.csv byte for byte");
    assert_eq!(
        policy_without_io(plain.path()),
        policy_without_io(through.path()),
        "the same weights"
    );
    // The task's policy file carries its io; the plain one has none.
    let with_io = rsddpg_controller::PolicyFile::read(through.path().join("policy.json")).unwrap();
    assert_eq!(with_io.io, Some(task.io()));
}

#[test]
fn a_short_run_on_the_servo_task_learns_to_track_the_setpoint() {
    let root = rsddpg_fixtures::workspace_root();
    let fmu = Fmu::open(rsddpg_fixtures::servo_fmu()).expect("open the servo FMU");
    let task = Task::load(&root.join("tasks/servo.json")).expect("the task file");
    task.check(fmu.model_description()).expect("fits the FMU");
    let sets: Vec<String> = ["episodes=16", "eval_every=4", "eval_states=10"]
        .map(String::from)
        .to_vec();
    let cfg = Config::resolve_task(None, Some(&task.config_defaults()), None, &sets).unwrap();
    assert_eq!(cfg.episode_steps, 300, "3 s at 0.01 s: the task's episode");
    let mut env = TaskEnv::new(&task, FmuEnv::new(&fmu, task.env_spec()).unwrap());
    let dir = tempfile::tempdir().unwrap();
    let s = train(&cfg, &mut env, dir.path(), TrainOptions::default()).unwrap();
    let curve = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    // The evaluations: (return, success) at episodes 4, 8, 12, 16.
    let evals: Vec<(f64, f64)> = curve
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((f[5].parse().ok()?, f[6].parse().ok()?))
        })
        .collect();
    eprintln!("servo evaluations (return, success): {evals:?}");
    assert_eq!(evals.len(), 4);
    let best = s.best_eval.unwrap();
    assert!(
        best.mean_return > evals[0].0 + 20.0 && best.success > evals[0].1,
        "best {best:?} vs first {:?}",
        evals[0]
    );
}

/// The servo task with a bound |ω| ≤ `w_max` rad/s ending the episode.
fn servo_with_speed_bound(w_max: f64) -> Task {
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["termination"] = serde_json::json!([{"variable": "omega", "range": [-w_max, w_max]}]);
    Task::parse(&v.to_string(), root.join("tasks")).unwrap()
}

#[test]
fn a_termination_bound_ends_episodes_in_training() {
    use rsddpg_harness::Env;
    let fmu = Fmu::open(rsddpg_fixtures::servo_fmu()).expect("open the servo FMU");
    let task = servo_with_speed_bound(2.0);
    task.check(fmu.model_description()).expect("fits the FMU");
    let mut env = TaskEnv::new(&task, FmuEnv::new(&fmu, task.env_spec()).unwrap());

    // Full command from rest: terminal at the first step whose true ω
    // leaves [−2, 2], not before; a reset clears it.
    let mut obs = vec![0.0; env.obs_dim()];
    let mut state = vec![0.0; env.state_dim()];
    env.reset(&task.nominal_x0(), &[], &mut obs).unwrap();
    let mut k = 0;
    loop {
        env.step(&[1.0], &mut obs).unwrap();
        env.state(&mut state).unwrap();
        k += 1;
        if env.terminated() {
            break;
        }
        assert!(
            state[1].abs() <= 2.0,
            "step {k}: ω {} not terminal",
            state[1]
        );
        assert!(k < 100, "never terminated");
    }
    assert!(state[1] > 2.0, "terminal at ω = {}", state[1]);
    env.reset(&task.nominal_x0(), &[], &mut obs).unwrap();
    assert!(!env.terminated());

    // Training: the random warm-up leaves the bound, so the episodes end
    // early (fewer steps than episodes × 300) and the run completes.
    let sets: Vec<String> = [
        "episodes=3",
        "eval_every=3",
        "eval_states=3",
        "warmup_steps=400",
    ]
    .map(String::from)
    .to_vec();
    let cfg = Config::resolve_task(None, Some(&task.config_defaults()), None, &sets).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let s = train(&cfg, &mut env, dir.path(), TrainOptions::default()).unwrap();
    eprintln!("3 episodes with |ω| ≤ 2 rad/s: {} steps", s.total_steps);
    assert!(s.total_steps < 3 * 300, "{} steps", s.total_steps);
    assert!(s.total_steps >= 3);
    // Without the bound the same run takes every step.
    let plain = Task::load(&rsddpg_fixtures::workspace_root().join("tasks/servo.json")).unwrap();
    let mut plain_env = TaskEnv::new(&plain, FmuEnv::new(&fmu, plain.env_spec()).unwrap());
    let dir2 = tempfile::tempdir().unwrap();
    let s2 = train(&cfg, &mut plain_env, dir2.path(), TrainOptions::default()).unwrap();
    assert_eq!(s2.total_steps, 3 * 300);
}

#[test]
fn the_ideal_loop_task_trains_with_the_defaults_of_before_the_real_loop() {
    // tasks/quadrotor-ideal.json: the quadrotor without the real-loop
    // training layer, i.e. the plain trainer defaults (what every run
    // before issue 17 trained with; results/ideal-loop/rs-ddpg/seed0
    // retrains byte for byte from it).
    let root = rsddpg_fixtures::workspace_root();
    let ideal = Task::load(&root.join("tasks/quadrotor-ideal.json")).expect("the task file");
    let mut cfg = Config::resolve_task(None, Some(&ideal.config_defaults()), None, &[]).unwrap();
    let plain = Config::resolve(None, None, &[]).unwrap();
    assert!(cfg.io.is_some() && cfg.x0_range.is_some());
    // The task layer's own keys (the task's interface: the plain defaults
    // know no plant).
    assert_eq!(cfg.obs_scale.len(), 6);
    assert!(plain.obs_scale.is_empty() && plain.eval_nominal.is_none());
    (cfg.io, cfg.x0_range, cfg.settle_floor) = (None, None, None);
    (cfg.obs_scale, cfg.eval_nominal) = (Vec::new(), None);
    // It pins the defaults that changed after it was trained (issue 26:
    // the target rate of results/studies/tau, the confirmation of
    // results/studies/quad-confirm, the action-rate penalty of du-cp).
    assert_eq!((cfg.tau, cfg.confirm, cfg.w_du), (0.005, None, 0.0));
    assert_eq!((plain.tau, plain.w_du), (0.02, 0.3));
    assert_eq!(
        plain.confirm,
        Some(Confirm {
            top: 5,
            states: 100
        })
    );
    (cfg.tau, cfg.confirm, cfg.w_du) = (plain.tau, plain.confirm, plain.w_du);
    assert_eq!(cfg, plain);
    let real = Task::load(&root.join("tasks/quadrotor.json")).unwrap();
    let real = Config::resolve_task(None, Some(&real.config_defaults()), None, &[]).unwrap();
    assert_eq!((real.action_history, real.episodes), (4, 600));
    assert_eq!((plain.action_history, plain.episodes), (0, 300));
    // The quadrotor trains with the trainer's target rate and confirmation.
    assert_eq!((real.tau, real.confirm), (plain.tau, plain.confirm));
}
