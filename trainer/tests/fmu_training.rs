//! A short rs-ddpg run on the real QuadrotorAttitude FMU raises the
//! evaluation return above the random policy's.
//!
//! The FMU is [`rsddpg_fixtures::plant_fmu`] (`$RSDDPG_FMU`, else the
//! workspace's `target/fmu/QuadrotorAttitude.fmu`, built when missing).

use rand::{Rng, SeedableRng};
use rsddpg_harness::{Env, Fmu, FmuEnv};
use rsddpg_trainer::evaluate::eval_states;
use rsddpg_trainer::task::reward;
use rsddpg_trainer::{train, Config, TrainOptions};

fn open_env() -> FmuEnv {
    let fmu = Fmu::open(rsddpg_fixtures::plant_fmu()).expect("open the FMU");
    FmuEnv::new(&fmu, rsddpg_quadrotor::plant::env_spec()).expect("instantiate the FMU")
}

/// Mean return of uniformly random actions from the evaluation states.
fn random_policy_return(cfg: &Config, env: &mut FmuEnv) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let states = eval_states(cfg);
    let mut obs = [0.0; 6];
    let mut total = 0.0;
    for x0 in &states {
        env.reset(x0, &[], &mut obs).unwrap();
        for _ in 0..cfg.episode_steps {
            let u: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            env.step(&u, &mut obs).unwrap();
            total += reward(cfg, &obs);
        }
    }
    total / states.len() as f64
}

#[test]
fn short_rs_ddpg_run_beats_the_random_policy() {
    let mut env = open_env();
    let sets = [
        rsddpg_quadrotor::plant::config_sets(),
        vec![
            "episodes=20".into(),
            "episode_steps=300".into(),
            "eval_every=5".into(),
        ],
    ]
    .concat();
    let cfg = Config::resolve(Some("rs-ddpg"), None, &sets).unwrap();
    let random = random_policy_return(&cfg, &mut env);
    let dir = tempfile::tempdir().unwrap();
    let s = train(&cfg, &mut env, dir.path(), TrainOptions::default()).unwrap();
    let best = s.best_eval.unwrap();
    eprintln!(
        "random policy {random:.1}, best evaluation {:.1} at episode {:?}",
        best.mean_return, s.best_episode
    );
    assert!(
        best.mean_return > random + 50.0,
        "best {} vs random {random}",
        best.mean_return
    );
    // The selected policy loads in the controller crate.
    rsddpg_controller::Policy::load(dir.path().join("policy.json")).unwrap();
}

#[test]
fn residual_preset_starts_at_the_cascade_and_saves_its_base_law() {
    use rsddpg_controller::quadrotor::Cascade;
    use rsddpg_controller::{BaseLaw, Controller, NamedLaw, Policy};
    let mut env = open_env();
    // One episode of warm-up only: the actor is still its initialisation.
    let sets = [
        rsddpg_quadrotor::plant::config_sets(),
        vec!["episodes=1".into(), "episode_steps=200".into()],
    ]
    .concat();
    let cfg = Config::resolve(Some("rs-ddpg-residual"), None, &sets).unwrap();
    assert_eq!(cfg.base_law, Some(BaseLaw::Named(NamedLaw::Cascade)));
    let dir = tempfile::tempdir().unwrap();
    train(&cfg, &mut env, dir.path(), TrainOptions::default()).unwrap();
    let mut policy = Policy::load(dir.path().join("policy.json")).unwrap();
    assert_eq!(policy.file().base, Some(BaseLaw::Named(NamedLaw::Cascade)));
    let mut cascade = Cascade::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut u, mut uc) = ([0.0; 3], [0.0; 3]);
    policy.act(&[0.0; 6], &mut u);
    assert_eq!(u, [0.0; 3], "exactly zero at the setpoint");
    for _ in 0..200 {
        let obs: [f64; 6] = std::array::from_fn(|i| cfg.obs_scale[i] * rng.gen_range(-1.0..1.0));
        policy.act(&obs, &mut u);
        cascade.act(&obs, &mut uc);
        for i in 0..3 {
            // The residual's output layer starts at U(±3e-3).
            assert!((u[i] - uc[i]).abs() < 0.02, "{obs:?}: {u:?} vs {uc:?}");
        }
    }
    // The toy double integrator has no cascade: the config is refused.
    let mut toy = rsddpg_trainer::toy::DoubleIntegrator::default();
    let toy_cfg = Config {
        obs_scale: vec![1.0, 1.0],
        eval_nominal: None,
        ..cfg
    };
    let err = train(&toy_cfg, &mut toy, dir.path(), TrainOptions::default()).unwrap_err();
    assert!(err.to_string().contains("base_law"), "{err}");
}
