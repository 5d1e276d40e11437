//! Training on a variant of the plant (`fmu_set`, `randomize`,
//! `eval_fmu_set`) through the real QuadrotorAttitude FMU: the FMU sees
//! exactly the asked values at every reset, draws follow the seed, and every
//! bad input is refused before the first episode.

use rsddpg_harness::{Env, Fmu, FmuEnv, ParamInfo};
use rsddpg_trainer::train::files;
use rsddpg_trainer::{train, Config, TrainError, TrainOptions};

/// An [`FmuEnv`] that records, after every reset from a state other than
/// the setpoint (the plant-variant probes start there; every training and
/// evaluation episode elsewhere), the FMU's Ixx / Iyy / Izz read back
/// through the harness.
struct Recording {
    env: FmuEnv,
    seen: Vec<[f64; 3]>,
    /// disturbance_seed (an Integer) at the same resets.
    seeds: Vec<f64>,
    /// More parameters to read back at the same resets, and their values.
    extra: Vec<&'static str>,
    extra_seen: Vec<Vec<f64>>,
    resets: usize,
}

impl Env for Recording {
    type Error = rsddpg_harness::Error;
    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }
    fn act_dim(&self) -> usize {
        self.env.act_dim()
    }
    fn dt(&self) -> f64 {
        self.env.dt()
    }
    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), Self::Error> {
        self.env.reset(x0, params, obs)?;
        if x0.iter().all(|v| *v == 0.0) {
            return Ok(());
        }
        self.resets += 1;
        let inst = self.env.instance_mut();
        let read = |i: &mut rsddpg_harness::Instance, n: &str| i.get_number(n);
        self.seen
            .push([read(inst, "Ixx")?, read(inst, "Iyy")?, read(inst, "Izz")?]);
        self.seeds.push(read(inst, "disturbance_seed")?);
        let mut v = Vec::with_capacity(self.extra.len());
        for n in &self.extra {
            v.push(read(inst, n)?);
        }
        self.extra_seen.push(v);
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), Self::Error> {
        self.env.step(action, obs)
    }
    fn state_dim(&self) -> usize {
        self.env.state_dim()
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Self::Error> {
        self.env.state(out)
    }
    fn param_info(&self, name: &str) -> Result<ParamInfo, String> {
        self.env.param_info(name)
    }
}

fn env() -> Recording {
    let fmu = Fmu::open(rsddpg_fixtures::plant_fmu()).expect("open the FMU");
    Recording {
        env: FmuEnv::new(&fmu, rsddpg_quadrotor::plant::env_spec()).expect("instantiate"),
        seen: Vec::new(),
        seeds: Vec::new(),
        extra: Vec::new(),
        extra_seen: Vec::new(),
        resets: 0,
    }
}

/// A tiny run: 4 episodes of 30 steps, evaluations at 2 and 4 on 2 states.
fn tiny(sets: &[&str]) -> Result<Config, TrainError> {
    let mut s: Vec<String> = rsddpg_quadrotor::plant::config_sets();
    s.extend(
        [
            "episodes=4",
            "episode_steps=30",
            "eval_every=2",
            "eval_states=2",
            "eval_nominal=null",
            "warmup_steps=40",
            "batch_size=16",
            "actor_hidden=[16,16]",
            "critic_hidden=[16,16]",
            // The resets below are the training's and the evaluations'
            // (the confirmation's own are tested in cli/tests/baseline.rs).
            "confirm=null",
        ]
        .iter()
        .map(|x| x.to_string()),
    );
    s.extend(sets.iter().map(|x| x.to_string()));
    Config::resolve(Some("rs-ddpg"), None, &s)
}

/// Trains `cfg`; returns the recording env and the run's curve.csv.
fn run(cfg: &Config) -> (Recording, String) {
    let mut e = env();
    let dir = tempfile::tempdir().unwrap();
    train(cfg, &mut e, dir.path(), TrainOptions::default()).unwrap();
    let curve = std::fs::read_to_string(dir.path().join(files::CURVE)).unwrap();
    (e, curve)
}

/// The resets of training episodes (the evaluations' 2 come after episodes
/// 2 and 4): episode indices 0, 1, 4, 5 of the reset sequence.
fn training_resets(seen: &[[f64; 3]]) -> Vec<[f64; 3]> {
    assert_eq!(seen.len(), 4 + 2 * 2);
    vec![seen[0], seen[1], seen[4], seen[5]]
}

#[test]
fn fmu_set_trains_on_that_plant_and_evaluation_stays_nominal() {
    let cfg = tiny(&["fmu_set.Ixx=0.015"]).unwrap();
    assert_eq!(cfg.fmu_set["Ixx"], 0.015);
    let (e, _) = run(&cfg);
    for v in training_resets(&e.seen) {
        assert_eq!(v, [0.015, 7.5e-3, 1.3e-2], "training episodes");
    }
    // Evaluation resets (after episodes 2 and 4) use the nominal plant.
    for v in [e.seen[2], e.seen[3], e.seen[6], e.seen[7]] {
        assert_eq!(v, [7.5e-3, 7.5e-3, 1.3e-2], "evaluation episodes");
    }
    // eval_fmu_set moves the evaluation too.
    let cfg = tiny(&["fmu_set.Ixx=0.015", "eval_fmu_set.Izz=0.02"]).unwrap();
    let (e, _) = run(&cfg);
    assert_eq!(e.seen[2], [7.5e-3, 7.5e-3, 0.02]);
}

#[test]
fn randomized_draws_lie_in_range_follow_the_seed_and_link() {
    let sets = [
        r#"randomize.Ixx={"scale":[0.5,1.5]}"#,
        r#"randomize.Iyy={"same_as":"Ixx"}"#,
        r#"randomize.Izz={"uniform":[0.01,0.02]}"#,
    ];
    let cfg = tiny(&sets).unwrap();
    let (e, curve) = run(&cfg);
    let train = training_resets(&e.seen);
    for v in &train {
        assert!((0.00375..=0.01125).contains(&v[0]), "Ixx {v:?}");
        assert_eq!(v[0], v[1], "Iyy = Ixx (linked)");
        assert!((0.01..=0.02).contains(&v[2]), "Izz {v:?}");
    }
    assert!(
        train.windows(2).all(|w| w[0] != w[1]),
        "fresh draws per episode"
    );
    // curve.csv records each episode's draws, exactly as the FMU got them.
    let mut lines = curve.lines();
    assert!(lines
        .next()
        .unwrap()
        .ends_with(",param:Ixx,param:Iyy,param:Izz"));
    for (line, v) in lines.zip(&train) {
        let cells: Vec<f64> = line
            .rsplit(',')
            .take(3)
            .map(|c| c.parse().unwrap())
            .collect();
        assert_eq!([cells[2], cells[1], cells[0]], *v);
    }
    // Same config and seed → byte-identical curve; another seed → other draws.
    let (_, again) = run(&cfg);
    assert_eq!(curve, again);
    let other = Config { seed: 1, ..cfg };
    let (e1, _) = run(&other);
    assert_ne!(training_resets(&e1.seen), train);
}

#[test]
fn eval_randomize_evaluates_on_drawn_plants_the_same_at_every_evaluation() {
    let sets = [
        r#"randomize.Ixx={"scale":[0.5,1.5]}"#,
        r#"randomize.Izz={"uniform":[0.01,0.02]}"#,
        "eval_randomize=true",
        "eval_fmu_set.Iyy=0.009",
    ];
    let cfg = tiny(&sets).unwrap();
    assert!(cfg.eval_randomize);
    let (e, _) = run(&cfg);
    // The evaluation resets: after episode 2 (indices 2, 3) and 4 (6, 7).
    let (first, second) = ([e.seen[2], e.seen[3]], [e.seen[6], e.seen[7]]);
    assert_eq!(first, second, "the same plants at every evaluation");
    assert_ne!(first[0], first[1], "each evaluation state its own plant");
    for v in first {
        assert!(
            (0.00375..=0.01125).contains(&v[0]) && v[0] != 7.5e-3,
            "Ixx {v:?}"
        );
        assert_eq!(v[1], 0.009, "eval_fmu_set on top");
        assert!((0.01..=0.02).contains(&v[2]), "Izz {v:?}");
    }
    // Not a training episode's draws.
    assert!(training_resets(&e.seen).iter().all(|t| !first.contains(t)));
    // Off by default, and refused without anything to draw.
    assert!(!tiny(&[]).unwrap().eval_randomize);
    let err = tiny(&["eval_randomize=true"]).unwrap_err().to_string();
    assert!(err.contains("eval_randomize needs randomize"), "{err}");
    // A config.json written without the key keeps its bytes.
    let v = serde_json::to_value(tiny(&[]).unwrap()).unwrap();
    assert!(v.get("eval_randomize").is_none());
}

#[test]
fn integer_draws_and_evaluation_seeds_reach_the_fmu() {
    let cfg = tiny(&[
        "fmu_set.disturbance_mode=1",
        r#"randomize.disturbance_seed={"integer":[3,5]}"#,
        r#"eval_seed_params=["disturbance_seed"]"#,
    ])
    .unwrap();
    let (e, curve) = run(&cfg);
    assert_eq!(e.seeds.len(), 4 + 2 * 2);
    let train = [e.seeds[0], e.seeds[1], e.seeds[4], e.seeds[5]];
    for v in train {
        assert!([3.0, 4.0, 5.0].contains(&v), "{v}");
    }
    // curve.csv records the draws as the FMU got them.
    let drawn: Vec<f64> = curve
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(drawn, train);
    // Evaluation state i runs with disturbance_seed = i.
    assert_eq!(
        [e.seeds[2], e.seeds[3], e.seeds[6], e.seeds[7]],
        [0.0, 1.0, 0.0, 1.0]
    );
}

/// The real loop's plant parameters (the `plant` work package): skipped,
/// with a note, on a plant that does not have them yet.
fn has_real_loop_params(e: &Recording) -> bool {
    let ok = e.env.param_info("actuator_dead_time").is_ok();
    if !ok {
        eprintln!("skipped: this QuadrotorAttitude.fmu has no actuator_dead_time");
    }
    ok
}

#[test]
fn the_real_loop_parameters_are_drawn_and_evaluated_on() {
    if !has_real_loop_params(&env()) {
        return;
    }
    let names = [
        "actuator_dead_time",
        "actuator_time_constant",
        "sensor_noise_angle",
        "sensor_noise_rate",
        "sensor_noise_seed",
    ];
    let cfg = tiny(&[
        r#"randomize.actuator_dead_time={"uniform":[0,0.03]}"#,
        r#"randomize.actuator_time_constant={"uniform":[0,0.05]}"#,
        r#"randomize.sensor_noise_angle={"uniform":[0,0.0035]}"#,
        r#"randomize.sensor_noise_rate={"uniform":[0,0.01]}"#,
        r#"randomize.sensor_noise_seed={"integer":[0,1000000]}"#,
        "eval_fmu_set.actuator_dead_time=0.02",
        "eval_fmu_set.actuator_time_constant=0.03",
        "eval_fmu_set.sensor_noise_angle=0.0035",
        "eval_fmu_set.sensor_noise_rate=0.01",
        r#"eval_seed_params=["sensor_noise_seed"]"#,
        "eval_both=true",
    ])
    .unwrap();
    let mut e = env();
    e.extra = names.to_vec();
    let dir = tempfile::tempdir().unwrap();
    train(&cfg, &mut e, dir.path(), TrainOptions::default()).unwrap();
    let curve = std::fs::read_to_string(dir.path().join(files::CURVE)).unwrap();
    // Resets: 2 training episodes, the real-loop and the ideal evaluation
    // (2 states each), 2 episodes, both evaluations.
    assert_eq!(e.extra_seen.len(), 4 + 2 * 4);
    let drawn: Vec<Vec<f64>> = curve
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.rsplit(',').take(5).map(|c| c.parse().unwrap()).collect();
            c.into_iter().rev().collect()
        })
        .collect();
    for (k, i) in [0, 1, 6, 7].into_iter().enumerate() {
        let v = &e.extra_seen[i];
        assert_eq!(*v, drawn[k], "training episode {k}: the FMU has the draws");
        assert!(
            (0.0..=0.03).contains(&v[0]) && (0.0..=0.05).contains(&v[1]),
            "{v:?}"
        );
        assert_eq!(v[4].fract(), 0.0);
    }
    for (s, i) in [(0.0, 2), (1.0, 3), (0.0, 8), (1.0, 9)] {
        assert_eq!(
            e.extra_seen[i],
            [0.02, 0.03, 0.0035, 0.01, s],
            "real-loop evaluation"
        );
    }
    for i in [4, 5, 10, 11] {
        assert_eq!(
            e.extra_seen[i],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            "ideal evaluation"
        );
    }
    assert!(curve.lines().next().unwrap().contains("eval_real_success"));
    // A range beyond the declared one is refused before anything runs.
    let cfg = tiny(&[r#"randomize.actuator_dead_time={"uniform":[0,0.6]}"#]).unwrap();
    let mut e = env();
    let err = train(
        &cfg,
        &mut e,
        tempfile::tempdir().unwrap().path(),
        TrainOptions::default(),
    )
    .expect_err("out of range")
    .to_string();
    assert!(err.contains("outside its declared range"), "{err}");
    assert_eq!(e.resets, 0);
}

#[test]
fn bad_plant_variants_are_refused_before_the_first_episode() {
    let cases: &[(&str, &str)] = &[
        ("fmu_set.Ixy=1", "Ixy"),
        ("fmu_set.phi=0.1", "is an output"),
        ("fmu_set.u_x=0.1", "is an input"),
        ("fmu_set.phi0=0.1", "initial state"),
        ("fmu_set.disturbance_mode=1.5", "whole number"),
        ("fmu_set.disturbance_mode=7", "outside its declared range"),
        ("fmu_set.internal_step=1", "outside its declared range"),
        (
            r#"randomize.disturbance_mode={"uniform":[0,2]}"#,
            "not a Real",
        ),
        (r#"randomize.Ixx={"uniform":[-1,1]}"#, "the FMU refuses"),
        (r#"randomize.Ixx={"uniform":[2,1]}"#, "empty"),
        (r#"randomize.Iyy={"same_as":"Ixx"}"#, "not randomised"),
        ("eval_fmu_set.nope=1", "nope"),
        (r#"randomize.Ixx={"integer":[1,2]}"#, "is a Real parameter"),
        (
            r#"randomize.disturbance_seed={"integer":[0,3000000000]}"#,
            "32-bit",
        ),
        (r#"eval_seed_params=["Ixx"]"#, "is a Real parameter"),
    ];
    for (set, want) in cases {
        let cfg = tiny(&[set]).unwrap();
        let mut e = env();
        let dir = tempfile::tempdir().unwrap();
        let err = train(&cfg, &mut e, dir.path(), TrainOptions::default())
            .expect_err(set)
            .to_string();
        assert!(err.contains(want), "{set}: {err}");
        assert_eq!(e.resets, 0, "{set}: nothing ran");
        assert!(
            !dir.path().join(files::CONFIG).exists(),
            "{set}: nothing written"
        );
    }
    // A malformed draw or a non-map dotted key fails at config resolution.
    assert!(tiny(&[r#"randomize.Ixx={"scale":[1]}"#]).is_err());
    assert!(tiny(&["episodes.x=1"]).is_err());
}
