//! End-to-end training on the toy double integrator through the `Env`
//! trait: learning, reproducibility, resume, and policy-file parity with the
//! controller crate.

use rand::{Rng, SeedableRng};
use rsddpg_controller::{Controller, Policy};
use rsddpg_trainer::toy::DoubleIntegrator;
use rsddpg_trainer::train::files;
use rsddpg_trainer::{resume, train, Config, Progress, TrainOptions};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// A small, fast rs-ddpg configuration for the double integrator.
fn toy_config(episodes: usize) -> Config {
    Config::resolve(
        Some("rs-ddpg"),
        None,
        &[
            format!("episodes={episodes}"),
            "episode_steps=100".into(),
            "obs_scale=[1.0,1.0]".into(),
            "eval_nominal=[0.8,0.0]".into(),
            "eval_states=8".into(),
            "eval_every=5".into(),
            "actor_hidden=[64,64]".into(),
            "critic_hidden=[64,64]".into(),
            "batch_size=64".into(),
            "warmup_steps=500".into(),
            "gamma=0.95".into(),
            "tau=0.01".into(),
            "actor_lr=0.001".into(),
            "curriculum_episodes=10".into(),
            "settle_floor_deg=3.0".into(),
        ],
    )
    .expect("toy config")
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn toy_double_integrator_learns() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = toy_config(60);
    let mut env = DoubleIntegrator::default();
    let mut first = None;
    let mut hook = |p: &Progress<'_>| {
        if let (Some(e), None) = (p.eval, first) {
            first = Some(e.mean_return);
        }
    };
    let s = train(
        &cfg,
        &mut env,
        dir.path(),
        TrainOptions {
            stop: None,
            progress: Some(&mut hook),
        },
    )
    .unwrap();
    let first = first.unwrap();
    let best = s.best_eval.as_ref().unwrap();
    // Untrained (≈ zero action) returns are well below the maximum of
    // 2 per step; a learned policy drives x and v to zero.
    let untrained = untrained_return(&cfg);
    eprintln!(
        "untrained {untrained:.1}, first eval {first:.1}, best {:.1} at {:?}, success {}",
        best.mean_return, s.best_episode, best.success
    );
    assert!(
        best.mean_return > untrained + 20.0,
        "best {} vs untrained {untrained}",
        best.mean_return
    );
    assert!(
        best.mean_return > first + 20.0,
        "best {} vs first evaluation {first}",
        best.mean_return
    );
    for f in [
        files::CONFIG,
        files::CURVE,
        files::POLICY,
        files::FINAL_POLICY,
        files::CHECKPOINT,
        files::SUMMARY,
    ] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    let curve = String::from_utf8(read(&dir.path().join(files::CURVE))).unwrap();
    assert_eq!(curve.lines().count(), 61);
    assert!(curve.starts_with("episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time\n"));
}

/// Mean evaluation return of the zero-action policy on the same states.
fn untrained_return(cfg: &Config) -> f64 {
    use rsddpg_harness::Env;
    let mut env = DoubleIntegrator::default();
    let states = rsddpg_trainer::evaluate::eval_states(cfg);
    let mut total = 0.0;
    let mut obs = [0.0; 2];
    for x0 in &states {
        env.reset(x0, &[], &mut obs).unwrap();
        for _ in 0..cfg.episode_steps {
            env.step(&[0.0], &mut obs).unwrap();
            total += rsddpg_trainer::task::reward(cfg, &obs);
        }
    }
    total / states.len() as f64
}

#[test]
fn same_seed_gives_byte_identical_runs() {
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let cfg = toy_config(12);
    for d in [&d1, &d2] {
        train(
            &cfg,
            &mut DoubleIntegrator::default(),
            d.path(),
            TrainOptions::default(),
        )
        .unwrap();
    }
    for f in [
        files::CURVE,
        files::POLICY,
        files::FINAL_POLICY,
        files::CONFIG,
        files::SUMMARY,
    ] {
        let (a, b) = (read(&d1.path().join(f)), read(&d2.path().join(f)));
        if f == files::SUMMARY {
            // The summary names its own folder; compare everything else.
            let strip = |v: &[u8]| {
                let mut j: serde_json::Value = serde_json::from_slice(v).unwrap();
                j["out_dir"] = serde_json::Value::Null;
                j
            };
            assert_eq!(strip(&a), strip(&b));
        } else {
            assert_eq!(a, b, "{f} differs");
        }
    }
    // A different seed gives a different run.
    let d3 = tempfile::tempdir().unwrap();
    let cfg3 = Config { seed: 1, ..cfg };
    train(
        &cfg3,
        &mut DoubleIntegrator::default(),
        d3.path(),
        TrainOptions::default(),
    )
    .unwrap();
    assert_ne!(
        read(&d1.path().join(files::CURVE)),
        read(&d3.path().join(files::CURVE))
    );
}

#[test]
fn resumed_run_equals_uninterrupted_run() {
    let cfg = toy_config(15);
    let full = tempfile::tempdir().unwrap();
    train(
        &cfg,
        &mut DoubleIntegrator::default(),
        full.path(),
        TrainOptions::default(),
    )
    .unwrap();

    // (a) Stopped on request right after the evaluation at episode 10.
    let part = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let mut hook = |p: &Progress<'_>| {
        if p.episode == 10 {
            stop.store(true, Ordering::SeqCst);
        }
    };
    let s = train(
        &cfg,
        &mut DoubleIntegrator::default(),
        part.path(),
        TrainOptions {
            stop: Some(&stop),
            progress: Some(&mut hook),
        },
    )
    .unwrap();
    assert!(s.stopped && s.episodes == 10);
    assert!(!part.path().join(files::FINAL_POLICY).exists());
    let s = resume(
        part.path(),
        &mut DoubleIntegrator::default(),
        TrainOptions::default(),
    )
    .unwrap();
    assert!(!s.stopped && s.episodes == 15);
    for f in [files::CURVE, files::POLICY, files::FINAL_POLICY] {
        assert_eq!(
            read(&full.path().join(f)),
            read(&part.path().join(f)),
            "{f} differs after a stop at 10"
        );
    }

    // (b) Killed at episode 13: only the checkpoint of the evaluation at 5
    // is kept (copied aside when it was written), curve.csv has rows past it.
    let killed = tempfile::tempdir().unwrap();
    let kdir = killed.path().to_owned();
    let saved = kdir.join("ck-at-5");
    let stop = AtomicBool::new(false);
    let mut hook = |p: &Progress<'_>| {
        if p.episode == 5 {
            std::fs::copy(kdir.join(files::CHECKPOINT), &saved).unwrap();
        }
        if p.episode == 13 {
            stop.store(true, Ordering::SeqCst);
        }
    };
    train(
        &cfg,
        &mut DoubleIntegrator::default(),
        &kdir,
        TrainOptions {
            stop: Some(&stop),
            progress: Some(&mut hook),
        },
    )
    .unwrap();
    std::fs::rename(&saved, kdir.join(files::CHECKPOINT)).unwrap();
    resume(
        &kdir,
        &mut DoubleIntegrator::default(),
        TrainOptions::default(),
    )
    .unwrap();
    for f in [files::CURVE, files::POLICY, files::FINAL_POLICY] {
        assert_eq!(
            read(&full.path().join(f)),
            read(&kdir.join(f)),
            "{f} differs after a kill at 13"
        );
    }
}

#[test]
fn saved_policy_acts_exactly_like_the_trainer_actor() {
    use rsddpg_controller::policy::{ZeroForm, FORMAT};
    use rsddpg_trainer::actor::{ActBuffers, ActorHead};
    for form in ["none", "subtract", "odd"] {
        let dir = tempfile::tempdir().unwrap();
        let mut cfg = toy_config(5);
        cfg.actor_zero = serde_json::from_value(serde_json::json!(form)).unwrap();
        train(
            &cfg,
            &mut DoubleIntegrator::default(),
            dir.path(),
            TrainOptions::default(),
        )
        .unwrap();
        let mut policy = Policy::load(dir.path().join(files::FINAL_POLICY)).unwrap();
        assert_eq!(policy.file().format, FORMAT);
        assert_eq!(
            policy.zero_form(),
            cfg.actor_zero,
            "{form}: the file says its form"
        );
        // Rebuild the trainer-side actor from the checkpoint's actor weights.
        let mut ck =
            rsddpg_trainer::checkpoint::Checkpoint::read(&dir.path().join(files::CHECKPOINT))
                .unwrap();
        let params = ck.take("actor").unwrap();
        let head = ActorHead {
            form: cfg.actor_zero,
            x_ref: rsddpg_trainer::task::setpoint_input(&cfg, 2, 1),
        };
        let mut actor = rsddpg_trainer::nn::Mlp::<f32>::zeros(rsddpg_trainer::nn::mlp_shapes(
            2,
            &cfg.actor_hidden,
            1,
            head.out_activation(),
        ));
        actor.params = params;
        assert_eq!(
            policy.file().layers,
            actor.to_layers(),
            "weights round-trip exactly through JSON"
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut buf = ActBuffers::new(&actor);
        let mut y = [0.0f32];
        for k in 0..200 {
            let obs = if k == 0 {
                [0.0, 0.0]
            } else {
                [rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0)]
            };
            let mut u = [0.0f64];
            policy.act(&obs, &mut u);
            let mut x = [0.0f32; 2];
            rsddpg_trainer::task::scale_obs(&obs, &cfg.obs_scale, &mut x);
            head.act_one(&actor, &x, &mut buf, None, &mut y);
            assert_eq!(
                u[0].to_bits(),
                rsddpg_trainer::task::clip_unit(f64::from(y[0])).to_bits(),
                "{form} at {obs:?}"
            );
            if k == 0 && cfg.actor_zero != ZeroForm::None {
                assert_eq!(u[0], 0.0, "{form}: π(setpoint) = 0 exactly");
            }
        }
    }
}

#[test]
fn a_diverging_run_stops_with_a_clear_error_and_keeps_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    // Learning starts at step 500 (episode 6); evaluations (and checkpoints)
    // at 2 and 4; the absurd critic learning rate then blows the loss up.
    let mut cfg = toy_config(20);
    cfg.eval_every = 2;
    cfg.critic_lr = 1e30;
    cfg.grad_clip = None;
    let err = train(
        &cfg,
        &mut DoubleIntegrator::default(),
        dir.path(),
        TrainOptions::default(),
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, rsddpg_trainer::TrainError::Diverged { .. }),
        "{msg}"
    );
    assert!(
        msg.contains("training diverged") && msg.contains("last good checkpoint"),
        "{msg}"
    );
    let ck =
        rsddpg_trainer::checkpoint::Checkpoint::read(&dir.path().join(files::CHECKPOINT)).unwrap();
    let ep = ck.header["episode"].as_u64().unwrap();
    assert!(
        (4..=20).contains(&ep) && ep.is_multiple_of(2),
        "checkpoint at episode {ep}"
    );
    assert!(!dir.path().join(files::FINAL_POLICY).exists());
}

#[test]
fn update_every_k_steps_makes_one_update_in_k_and_is_not_written_at_1() {
    // 10 episodes of 100 steps: 500 of them after the warm-up.
    let base = toy_config(10);
    assert_eq!(base.update_every, 1);
    let text = serde_json::to_string(&base).unwrap();
    assert!(
        !text.contains("update_every"),
        "the default keeps config bytes"
    );
    let every2 = Config {
        update_every: 2,
        ..base.clone()
    };
    assert!(serde_json::to_string(&every2)
        .unwrap()
        .contains("\"update_every\":2"));
    let run = |cfg: &Config| {
        let d = tempfile::tempdir().unwrap();
        train(
            cfg,
            &mut DoubleIntegrator::default(),
            d.path(),
            TrainOptions::default(),
        )
        .unwrap()
    };
    let (a, b) = (run(&base), run(&every2));
    assert_eq!(a.total_steps, b.total_steps);
    // Updates start once warm-up is over and the batch is full; from then
    // on one every step, or one every second step.
    let steps_learning = a.critic_updates;
    assert!(steps_learning > 0);
    assert!(
        b.critic_updates.abs_diff(steps_learning / 2) <= 1,
        "{} updates against {steps_learning}",
        b.critic_updates
    );
    let bad = Config {
        update_every: 0,
        ..base
    };
    assert!(bad.validate().is_err());
}

#[test]
fn truncate_settled_ends_an_episode_once_it_has_held_the_band() {
    let base = toy_config(10);
    assert!(base.truncate_settled.is_none());
    assert!(
        !serde_json::to_string(&base)
            .unwrap()
            .contains("truncate_settled"),
        "off keeps config bytes"
    );
    let dt = DoubleIntegrator::default().dt;
    let run = |cfg: &Config| {
        let d = tempfile::tempdir().unwrap();
        let s = train(
            cfg,
            &mut DoubleIntegrator::default(),
            d.path(),
            TrainOptions::default(),
        )
        .unwrap();
        let curve = String::from_utf8(read(&d.path().join(files::CURVE))).unwrap();
        (s, curve)
    };
    // A band nothing leaves: every episode ends after exactly the hold.
    let hold = 0.25;
    let always = Config {
        truncate_settled: Some(hold),
        settle_floor_deg: 1e9,
        ..base.clone()
    };
    let hold_steps = (hold / dt).round() as u64;
    assert!(hold_steps > 1 && hold_steps < base.episode_steps as u64);
    let (s, curve) = run(&always);
    assert_eq!(s.total_steps, 10 * hold_steps);
    // The curve counts the steps, episode by episode.
    let mut lines = curve.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "total_steps").unwrap();
    for (k, line) in lines.enumerate() {
        let cell: u64 = line.split(',').nth(col).unwrap().parse().unwrap();
        assert_eq!(cell, (k as u64 + 1) * hold_steps);
    }
    // A band nothing enters: the run is the one without the key, but for
    // the column.
    let off = Config {
        settle_floor_deg: 0.0,
        ..base.clone()
    };
    let never = Config {
        truncate_settled: Some(hold),
        ..off.clone()
    };
    let ((s_never, c_never), (s_off, c_off)) = (run(&never), run(&off));
    assert_eq!(s_never.total_steps, s_off.total_steps);
    assert_eq!(s_off.total_steps, 10 * base.episode_steps as u64);
    let strip = |c: &str| -> Vec<String> {
        c.lines()
            .map(|l| {
                let mut v: Vec<&str> = l.split(',').collect();
                v.remove(col);
                v.join(",")
            })
            .collect()
    };
    assert_eq!(
        strip(&c_never),
        c_off.lines().map(str::to_owned).collect::<Vec<_>>()
    );
    for bad in [0.0, -1.0, f64::NAN] {
        let c = Config {
            truncate_settled: Some(bad),
            ..base.clone()
        };
        assert!(c.validate().is_err(), "{bad}");
    }
}
