//! The real-loop mechanisms end to end on a toy plant behind a sensor:
//! rewards and metrics on the true state (not the observation), the action
//! history as the network input and in the replay, the evaluation's
//! per-state seeds (`eval_seed_params`) and the worse-of-two selection
//! (`eval_both`).

use rsddpg_controller::policy::PolicyFile;
use rsddpg_harness::{Env, ParamInfo};
use rsddpg_trainer::checkpoint::Checkpoint;
use rsddpg_trainer::evaluate::EvalResult;
use rsddpg_trainer::toy::{DoubleIntegrator, ToyError};
use rsddpg_trainer::train::files;
use rsddpg_trainer::{train, Config, TrainOptions};

/// The double integrator seen through a biased sensor: obs = state + bias
/// (Real parameter `bias`, default 0); an Integer parameter `seed` that does
/// nothing but is recorded; with `frozen` the true state it reports is
/// always zero (whatever the plant does), a test of what is scored.
struct Sensor {
    plant: DoubleIntegrator,
    bias: f64,
    frozen: bool,
    /// The overrides of every reset (probes included).
    resets: Vec<Vec<(String, f64)>>,
}

impl Sensor {
    fn new(frozen: bool) -> Self {
        Sensor {
            plant: DoubleIntegrator::default(),
            bias: 0.0,
            frozen,
            resets: Vec::new(),
        }
    }
}

impl Env for Sensor {
    type Error = ToyError;
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        self.plant.dt
    }
    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), ToyError> {
        self.bias = 0.0;
        for &(n, v) in params {
            match n {
                "bias" => self.bias = v,
                "seed" => {}
                _ => panic!("no parameter {n}"),
            }
        }
        self.resets
            .push(params.iter().map(|(n, v)| (n.to_string(), *v)).collect());
        self.plant.reset(x0, &[], obs)?;
        obs.iter_mut().for_each(|o| *o += self.bias);
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), ToyError> {
        self.plant.step(action, obs)?;
        obs.iter_mut().for_each(|o| *o += self.bias);
        Ok(())
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), ToyError> {
        if self.frozen {
            out.fill(0.0);
            Ok(())
        } else {
            self.plant.state(out)
        }
    }
    fn param_info(&self, name: &str) -> Result<ParamInfo, String> {
        match name {
            "bias" => Ok(ParamInfo {
                real: true,
                start: Some(0.0),
                min: Some(-10.0),
                max: Some(10.0),
            }),
            "seed" => Ok(ParamInfo {
                real: false,
                start: Some(0.0),
                min: Some(0.0),
                max: Some(1000.0),
            }),
            _ => Err(format!("no parameter {name:?}")),
        }
    }
}

fn config(sets: &[&str]) -> Config {
    let mut s: Vec<String> = [
        "episodes=6",
        "episode_steps=100",
        "obs_scale=[1.0,1.0]",
        "eval_nominal=[0.8,0.0]",
        "eval_states=3",
        "eval_every=3",
        "actor_hidden=[16,16]",
        "critic_hidden=[16,16]",
        "batch_size=32",
        "warmup_steps=150",
        "settle_floor_deg=3.0",
        // The rewards below are the state's alone (the command penalties
        // are tested on their own).
        "w_du=0",
    ]
    .iter()
    .map(|x| x.to_string())
    .collect();
    s.extend(sets.iter().map(|x| x.to_string()));
    Config::resolve(Some("rs-ddpg"), None, &s).expect("config")
}

/// Trains `cfg` on `env`; returns curve.csv and the run folder.
fn run(cfg: &Config, env: &mut Sensor) -> (String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    train(cfg, env, dir.path(), TrainOptions::default()).unwrap();
    let curve = std::fs::read_to_string(dir.path().join(files::CURVE)).unwrap();
    (curve, dir)
}

fn cells(line: &str) -> Vec<Option<f64>> {
    line.split(',').map(|c| c.parse().ok()).collect()
}

#[test]
fn rewards_and_metrics_are_on_the_true_state() {
    // The sensor is biased and the plant moves, but the true state is
    // always zero: every step pays r(0) = 3 (w_η + w_ω + w_prec), every
    // evaluation state settles at once.
    let cfg = config(&[]);
    let (curve, _d) = run(&cfg, &mut Sensor::new(true));
    let mut evals = 0;
    for line in curve.lines().skip(1) {
        let c = cells(line);
        assert_eq!(c[1], Some(300.0), "train_return of {line}");
        if c[5].is_some() {
            evals += 1;
            assert_eq!((c[5], c[6], c[7]), (Some(300.0), Some(1.0), Some(0.0)));
        }
    }
    assert_eq!(evals, 2);
    // The command penalties come off the same true-state reward.
    let cfg = config(&["w_du=0.5", "w_u=0.25"]);
    let (curve, _d) = run(&cfg, &mut Sensor::new(true));
    for line in curve.lines().skip(1) {
        let r = cells(line)[1].unwrap();
        assert!(
            r < 300.0 && r > 300.0 - 100.0 * (0.5 * 4.0 + 0.25),
            "{line}"
        );
    }
}

#[test]
fn the_action_history_is_the_input_and_the_replay_stores_it() {
    let k = 2;
    let cfg = config(&["action_history=2", "n_step=1"]);
    let mut env = Sensor::new(false);
    let (_, dir) = run(&cfg, &mut env);
    let mut ck = Checkpoint::read(&dir.path().join(files::CHECKPOINT)).unwrap();
    let (obs, act, next) = (
        ck.take("replay_obs").unwrap(),
        ck.take("replay_act").unwrap(),
        ck.take("replay_next_obs").unwrap(),
    );
    let w = 2 + k;
    let n = act.len();
    assert_eq!((obs.len(), next.len(), n), (w * 600, w * 600, 600));
    for i in 0..n {
        let (o, o2) = (&obs[i * w..(i + 1) * w], &next[i * w..(i + 1) * w]);
        // x′ = [obs′ / c, u_t, u_{t−1}]: the command just sent (a, no base
        // law), then the previous newest.
        assert_eq!(o2[2], act[i], "transition {i}");
        assert_eq!(o2[3], o[2], "transition {i}");
        if i % 100 == 0 {
            assert_eq!(&o[2..], &[0.0, 0.0], "zeros at an episode's start");
        } else {
            assert_eq!(o, &next[(i - 1) * w..i * w], "consecutive inputs");
        }
    }
    // The policy file says k; its input is obs + k·act wide and the setpoint
    // correction's reference is the all-zero input.
    let text = std::fs::read_to_string(dir.path().join(files::FINAL_POLICY)).unwrap();
    let pf: PolicyFile = serde_json::from_str(&text).unwrap();
    assert_eq!(pf.history, k);
    assert_eq!(pf.layers[0].inputs, w);
    assert_eq!(pf.obs_scale.len(), 2);
    assert_eq!(pf.actor_zero.unwrap().x_ref, vec![0.0f32; w]);
    // Without the key the file keeps its bytes (no "history").
    let (_, dir0) = run(&config(&[]), &mut Sensor::new(false));
    let text0 = std::fs::read_to_string(dir0.path().join(files::FINAL_POLICY)).unwrap();
    assert!(!text0.contains("\"history\""));
}

#[test]
fn evaluation_seeds_and_the_worse_of_two_evaluations() {
    let cfg = config(&[
        "eval_fmu_set.bias=0.5",
        "eval_seed_params=[\"seed\"]",
        "eval_both=true",
    ]);
    let mut env = Sensor::new(false);
    let (curve, _d) = run(&cfg, &mut env);
    // Resets: the probe (eval overrides at the last index), then 3 training
    // episodes, the real-loop evaluation (4 states), the ideal one, …
    let eval = |i: usize| vec![("bias".to_string(), 0.5), ("seed".to_string(), i as f64)];
    assert_eq!(env.resets[0], eval(3), "the probe");
    let after = &env.resets[1 + 3..1 + 3 + 8];
    for i in 0..4 {
        assert_eq!(after[i], eval(i), "real-loop evaluation state {i}");
        assert!(after[4 + i].is_empty(), "ideal evaluation state {i}");
    }
    let mut lines = curve.lines();
    let header = lines.next().unwrap();
    assert!(header.ends_with(
        "eval_settling_time,eval_ideal_return,eval_ideal_success,eval_ideal_settling_time,\
         eval_real_return,eval_real_success,eval_real_settling_time"
    ));
    let ev = |c: &[Option<f64>]| EvalResult {
        mean_return: c[0].unwrap(),
        success: c[1].unwrap(),
        median_settling_time: c[2].unwrap_or(f64::INFINITY),
        returns: vec![],
        settling_times: vec![],
        steady_u: vec![],
    };
    let mut evals = 0;
    for line in lines {
        let c = cells(line);
        assert_eq!(c.len(), 14, "{line}");
        if c[5].is_none() {
            assert!(c[8..].iter().all(Option::is_none), "{line}");
            continue;
        }
        evals += 1;
        let (ideal, real) = (ev(&c[8..11]), ev(&c[11..14]));
        assert_ne!(ideal.mean_return, real.mean_return, "the bias matters");
        let w = cfg.worse(ideal, real);
        assert_eq!(
            (Some(w.mean_return), Some(w.success)),
            (c[5], c[6]),
            "{line}"
        );
    }
    assert_eq!(evals, 2);
    // eval_both without evaluation overrides is refused.
    assert!(Config::resolve(None, None, &["eval_both=true".into()]).is_err());
}

#[test]
fn integer_draws_and_bad_seed_parameters() {
    let cfg = config(&[r#"randomize.seed={"integer":[3,5]}"#, "episodes=30"]);
    let mut env = Sensor::new(false);
    let (curve, _d) = run(&cfg, &mut env);
    let mut seen = std::collections::BTreeSet::new();
    for line in curve.lines().skip(1) {
        let v: f64 = line.rsplit(',').next().unwrap().parse().unwrap();
        assert!([3.0, 4.0, 5.0].contains(&v), "{line}");
        seen.insert(v as i64);
    }
    assert_eq!(seen.len(), 3, "both ends are drawn (inclusive)");
    // The probe tried both ends.
    assert_eq!(env.resets[0], vec![("seed".to_string(), 3.0)]);
    assert_eq!(env.resets[1], vec![("seed".to_string(), 5.0)]);
    for (set, want) in [
        (r#"randomize.bias={"integer":[0,1]}"#, "is a Real parameter"),
        (r#"randomize.seed={"uniform":[0,1]}"#, "not a Real"),
        (
            r#"randomize.seed={"integer":[0,2000]}"#,
            "outside its declared range",
        ),
        (r#"randomize.seed={"integer":[4,3]}"#, "empty"),
        (r#"eval_seed_params=["bias"]"#, "is a Real parameter"),
        (r#"eval_seed_params=["seed","seed"]"#, "set twice"),
        (r#"eval_seed_params=["nope"]"#, "nope"),
    ] {
        let cfg = config(&[set]);
        let mut env = Sensor::new(false);
        let dir = tempfile::tempdir().unwrap();
        let err = train(&cfg, &mut env, dir.path(), TrainOptions::default())
            .expect_err(set)
            .to_string();
        assert!(err.contains(want), "{set}: {err}");
        assert!(env.resets.is_empty(), "{set}: nothing ran");
    }
}

/// A policy with action history acts in the controller crate bit for bit as
/// the trainer's actor did: the same input layout, the same pushes.
/// Needs the controller's history support (branch `ctrl`): until it is
/// merged, `Policy::load` refuses a first layer wider than obs_scale.
#[test]
fn a_history_policy_acts_in_the_controller_exactly_as_in_training() {
    use rsddpg_controller::{Controller, Policy};
    use rsddpg_trainer::actor::{ActBuffers, ActorHead};
    use rsddpg_trainer::nn::{mlp_shapes, Mlp};
    use rsddpg_trainer::task::{network_input, push_command, setpoint_input};
    for form in ["subtract", "odd", "none"] {
        let cfg = config(&["action_history=3", &format!("actor_zero={form}")]);
        let mut env = Sensor::new(false);
        let (_, dir) = run(&cfg, &mut env);
        let mut policy = Policy::load(dir.path().join(files::FINAL_POLICY)).unwrap();
        let mut ck = Checkpoint::read(&dir.path().join(files::CHECKPOINT)).unwrap();
        let head = ActorHead {
            form: cfg.actor_zero,
            x_ref: setpoint_input(&cfg, 2, 1),
        };
        let mut actor = Mlp::<f32>::zeros(mlp_shapes(
            cfg.input_dim(2, 1),
            &cfg.actor_hidden,
            1,
            head.out_activation(),
        ));
        actor.params = ck.take("actor").unwrap();
        let mut buf = ActBuffers::new(&actor);
        let (mut x, mut y) = (vec![0.0f32; cfg.input_dim(2, 1)], [0.0f32]);
        let mut hist = vec![0.0; 3];
        let (mut obs, mut u, mut u_ctrl) = ([0.0; 2], [0.0], [0.0]);
        let mut plant = DoubleIntegrator::default();
        for x0 in [[0.8, -0.3], [-0.5, 0.6]] {
            plant.reset(&x0, &[], &mut obs).unwrap();
            hist.fill(0.0);
            policy.reset();
            for t in 0..200 {
                network_input(&obs, &cfg.obs_scale, &hist, &mut x);
                head.act_one(&actor, &x, &mut buf, None, &mut y);
                cfg.command(&obs, &y, &mut u);
                policy.act(&obs, &mut u_ctrl);
                assert_eq!(u[0].to_bits(), u_ctrl[0].to_bits(), "{form} step {t}");
                push_command(&mut hist, &u);
                plant.step(&u, &mut obs).unwrap();
            }
        }
    }
}

/// `eval_u_max`: a state counts as a success during training only when it
/// settled and its steady-state mean |u| (5–10 s) is at most the bound; the
/// bound leaves the settling times alone, and without it settling decides.
#[test]
fn eval_u_max_makes_a_quiet_steady_state_part_of_success() {
    use rsddpg_trainer::actor::ActorHead;
    use rsddpg_trainer::evaluate::{eval_states, evaluate};
    use rsddpg_trainer::nn::{mlp_shapes, Mlp};
    use rsddpg_trainer::task::setpoint_input;
    // The toy's dt is 0.05 s: 240 steps reach past the 5–10 s window's start.
    let base = ["episode_steps=240", "actor_zero=none"];
    let eval_with = |extra: &[&str]| {
        let mut sets = base.to_vec();
        sets.extend_from_slice(extra);
        let cfg = config(&sets);
        let head = ActorHead {
            form: cfg.actor_zero,
            x_ref: setpoint_input(&cfg, 2, 1),
        };
        let mut actor = Mlp::<f32>::zeros(mlp_shapes(
            cfg.input_dim(2, 1),
            &cfg.actor_hidden,
            1,
            head.out_activation(),
        ));
        // A constant command of tanh(0.5) ≈ 0.46: the last layer's bias.
        let n = actor.params.len();
        actor.params[n - 1] = 0.5;
        // The true state is pinned at zero: every state settles at t = 0.
        let mut env = Sensor::new(true);
        evaluate(
            &cfg,
            &actor,
            &head,
            &mut env,
            &eval_states(&cfg),
            Default::default(),
        )
        .unwrap()
    };
    let plain = eval_with(&[]);
    assert_eq!(plain.success, 1.0);
    assert!(plain.steady_u.is_empty(), "recorded only with the bound");
    let loose = eval_with(&["eval_u_max=0.5"]);
    assert_eq!(loose.success, 1.0);
    let strict = eval_with(&["eval_u_max=0.4"]);
    assert_eq!(strict.success, 0.0, "|u| ≈ 0.46 > 0.4 in the window");
    assert_eq!(strict.settling_times, plain.settling_times);
    for u in &strict.steady_u {
        assert!((u - 0.5f64.tanh()).abs() < 1e-6, "{u}");
    }
    let bad = Config::resolve(Some("rs-ddpg"), None, &["eval_u_max=-1".to_string()]);
    assert!(bad.is_err_and(|e| e.to_string().contains("eval_u_max")));
}

#[test]
fn a_privileged_critic_sees_the_true_state_and_the_draws_the_policy_does_not() {
    let cfg = config(&[
        "action_history=2",
        "n_step=1",
        "privileged_critic=true",
        r#"randomize.bias={"uniform":[-0.2,0.2]}"#,
        r#"randomize.seed={"integer":[0,9]}"#,
    ]);
    let (_, dir) = run(&cfg, &mut Sensor::new(false));
    let mut ck = Checkpoint::read(&dir.path().join(files::CHECKPOINT)).unwrap();
    let (obs, next) = (
        ck.take("replay_obs").unwrap(),
        ck.take("replay_next_obs").unwrap(),
    );
    // The replay's observation: the actor's input (2 observations, 2
    // commands), then the true state (2) and the drawn bias on [−1, 1]
    // (the whole-number seed is left out).
    let w = 2 + 2 + 2 + 1;
    assert_eq!((obs.len(), next.len()), (w * 600, w * 600));
    let mut biases = Vec::new();
    for (i, o) in obs.chunks(w).enumerate() {
        // obs = state + bias, and the last value is bias / 0.2.
        let bias = 0.2 * f64::from(o[6]);
        for j in 0..2 {
            let seen = f64::from(o[j]) - f64::from(o[4 + j]);
            assert!((seen - bias).abs() < 1e-5, "transition {i}: {o:?}");
        }
        assert!(o[6].abs() <= 1.0);
        if i % 100 == 0 {
            biases.push(o[6]);
        }
    }
    assert!(
        biases.windows(2).any(|b| b[0] != b[1]),
        "the draws change per episode: {biases:?}"
    );
    // The actor, and so the policy file, reads the observation and its
    // history only.
    for p in [files::FINAL_POLICY, files::POLICY] {
        let text = std::fs::read_to_string(dir.path().join(p)).unwrap();
        let pf: PolicyFile = serde_json::from_str(&text).unwrap();
        assert_eq!(pf.layers[0].inputs, 4, "{p}");
        assert_eq!(pf.obs_scale.len(), 2, "{p}");
    }
    // A run stopped after its evaluation at episode 3 resumes into the
    // same widths and ends as the uninterrupted run.
    let part = tempfile::tempdir().unwrap();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mut hook = |p: &rsddpg_trainer::Progress<'_>| {
        if p.episode == 3 {
            stop.store(true, std::sync::atomic::Ordering::SeqCst);
        }
    };
    let opts = TrainOptions {
        stop: Some(&stop),
        progress: Some(&mut hook),
    };
    assert!(
        train(&cfg, &mut Sensor::new(false), part.path(), opts)
            .unwrap()
            .stopped
    );
    rsddpg_trainer::resume(
        part.path(),
        &mut Sensor::new(false),
        TrainOptions::default(),
    )
    .unwrap();
    for f in [files::CURVE, files::POLICY] {
        let read = |d: &std::path::Path| std::fs::read(d.join(f)).unwrap();
        assert_eq!(read(dir.path()), read(part.path()), "{f}");
    }
}
