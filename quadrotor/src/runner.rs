//! Running controllers on the plant: one episode, and many in parallel.
//!
//! An episode starts at a [`RunSpec`]'s initial state with its FMU parameter
//! overrides, then for each of `steps` control steps asks the controller for
//! a command from the observation (what the plant's sensors report, through
//! the master's exchange delay [`EpisodeOptions::controller_delay`]) and
//! holds it for one `dt`. Every metric is computed on the plant's true state
//! ([`Env::state`]), never on the observation. The record has n + 1 states
//! (t = 0 … T) and n commands.
//!
//! [`run_all`] spreads a list of runs over worker threads of the rayon pool:
//! each worker builds one plant and one controller and takes the next run
//! from a shared counter until none is left; results come back in the order
//! of the list, so they do not depend on the number of workers.

use rsddpg_eval::parallel::par_blocks;

use rsddpg_controller::quadrotor::{Cascade, Pd};
use rsddpg_controller::{Controller, Policy, PolicyFile, Zero};
use rsddpg_harness::{DelayFill, DelayLine, Env, Exchange};

use crate::EvalError;
use rsddpg_eval::metrics::RunMetrics;

/// A controller to build once per worker: a classical one or a loaded
/// policy (read and validated once, cloned per worker).
// A few hundred bytes, built once per evaluation and cloned once per
// worker: boxing the policy would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ControllerSource {
    /// The zero command.
    Zero,
    /// The PD baseline.
    Pd(Pd),
    /// The cascade baseline.
    Cascade(Cascade),
    /// A learned policy, with the name it is reported under.
    Policy(Policy, String),
}

impl ControllerSource {
    /// `zero`, `pd`, `cascade` or the path of a policy file (its report
    /// name is the path).
    pub fn from_spec(spec: &str) -> Result<Self, EvalError> {
        use rsddpg_controller::ControllerSpec as S;
        Ok(match rsddpg_controller::parse_spec(spec)? {
            S::Zero => ControllerSource::Zero,
            S::Law(rsddpg_controller::NamedLaw::Pd) => ControllerSource::Pd(Pd::default()),
            S::Law(rsddpg_controller::NamedLaw::Cascade) => {
                ControllerSource::Cascade(Cascade::default())
            }
            S::PolicyFile(path) => ControllerSource::Policy(Policy::load(path)?, path.to_owned()),
        })
    }

    /// A policy from its file contents.
    pub fn from_policy_file(file: PolicyFile, name: impl Into<String>) -> Result<Self, EvalError> {
        Ok(ControllerSource::Policy(Policy::new(file)?, name.into()))
    }

    /// The name in tables and summaries.
    pub fn name(&self) -> String {
        match self {
            ControllerSource::Zero => "zero".into(),
            ControllerSource::Pd(_) => "pd".into(),
            ControllerSource::Cascade(_) => "cascade".into(),
            ControllerSource::Policy(_, n) => n.clone(),
        }
    }

    /// A fresh controller.
    pub fn build(&self) -> Box<dyn Controller + Send> {
        match self {
            ControllerSource::Zero => Box::new(Zero),
            ControllerSource::Pd(c) => Box::new(*c),
            ControllerSource::Cascade(c) => Box::new(*c),
            ControllerSource::Policy(p, _) => Box::new(p.clone()),
        }
    }
}

/// The quadrotor's observation width (φ, θ, ψ, p, q, r).
pub const OBS_DIM: usize = 6;
/// The quadrotor's command width (u_x, u_y, u_z).
pub const ACT_DIM: usize = 3;

/// A plant the evaluation can run: an [`Env`] of the quadrotor that can
/// also report the torque it applies.
pub trait Plant: Env {
    /// Writes the torque τ (N·m) applied at the end of the last step (from
    /// the command held over it and the built-in disturbance), or NaN where
    /// the plant cannot tell.
    fn torque(&mut self, tau: &mut [f64; 3]) -> Result<(), Self::Error>;
}

/// One run: where it starts and which FMU parameters it overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// A short label for tables and plot legends ("nominal", "x2", "mc 17").
    pub label: String,
    /// Initial state (φ, θ, ψ in rad; p, q, r in rad/s).
    pub x0: [f64; OBS_DIM],
    /// FMU parameter overrides by name (Integer parameters as whole numbers).
    pub params: Vec<(String, f64)>,
}

/// How long an episode lasts and where its metrics look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeOptions {
    /// Episode length, s (SPEC §2: 10 s).
    pub duration: f64,
    /// Settling times are measured on t ≤ this (∞: the whole record; the
    /// periodic scenario stops at its disturbance onset).
    pub settle_until: f64,
    /// Start of the "after" window for the RMS and peak of ‖η‖, s.
    pub window_from: f64,
    /// Floor of the per-axis settling times, rad (the scenario's floor).
    pub axis_floor: f64,
    /// The controller's exchange delay, communication steps: u_k =
    /// law(y_(k−n)), as `rsddpg simulate --controller-delay` (one
    /// definition: [`rsddpg_harness::DelayLine`]); 1 is a Jacobi master's.
    /// Part of the loop delay, with the plant's `actuator_dead_time`.
    pub controller_delay: usize,
    /// What the delayed controller sends before n samples exist (default
    /// law(y_0), as `simulate`).
    pub controller_delay_fill: DelayFill,
}

impl Default for EpisodeOptions {
    fn default() -> Self {
        Self {
            duration: 10.0,
            settle_until: f64::INFINITY,
            window_from: 5.0,
            axis_floor: rsddpg_eval::metrics::FLOOR_NOMINAL,
            controller_delay: 0,
            controller_delay_fill: DelayFill::Initial,
        }
    }
}

/// The full record of one episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Sample times, s (n + 1 values).
    pub t: Vec<f64>,
    /// The plant's true state (φ, θ, ψ, p, q, r) at `t` (n + 1 values):
    /// what the metrics and figures use.
    pub state: Vec<[f64; OBS_DIM]>,
    /// The observation the plant reported at `t` (n + 1 values; the
    /// measured outputs, noisy under sensor noise) — what the controller
    /// saw, `controller_delay` steps later.
    pub measured: Vec<[f64; OBS_DIM]>,
    /// Commands, `u[k]` held over `[t[k], t[k+1])` (n values).
    pub u: Vec<[f64; ACT_DIM]>,
    /// Torque at the end of each step, N·m (n values; `tau[k]` read at
    /// `t[k+1]` from `u[k]`).
    pub tau: Vec<[f64; ACT_DIM]>,
}

impl Trace {
    /// The true attitude error η = (φ, θ, ψ) at every sample.
    pub fn eta(&self) -> Vec<[f64; 3]> {
        self.state.iter().map(|o| [o[0], o[1], o[2]]).collect()
    }
}

/// The outcome of one run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Position in the run list.
    pub index: usize,
    /// The run.
    pub spec: RunSpec,
    /// Its metrics.
    pub metrics: RunMetrics,
    /// Its record, when asked for.
    pub trace: Option<Trace>,
}

/// Runs one episode of `ctrl` on `env` and returns its metrics and, when
/// `record`, its full trace.
pub fn run_episode<E: Plant>(
    env: &mut E,
    ctrl: &mut dyn Controller,
    spec: &RunSpec,
    opts: &EpisodeOptions,
    record: bool,
) -> Result<(RunMetrics, Option<Trace>), EvalError> {
    let mut out = run_lockstep(std::slice::from_mut(env), ctrl, &[spec], opts, &[record])?;
    Ok(out.pop().expect("one lane, one result"))
}

/// Plants a worker of [`run_all`] steps in lockstep: one batched
/// controller call per step for all of them.
pub const LANES: usize = 32;

/// Runs `specs.len()` episodes side by side, episode i on `envs[i]`: at
/// every step one [`Controller::act_batch`] call commands all of them, so a
/// learned policy runs one batched forward pass per step instead of one per
/// plant. Each episode's record is exactly the one [`run_episode`] gives
/// for it alone (the batched commands equal the single ones bit for bit).
pub fn run_lockstep<E: Plant>(
    envs: &mut [E],
    ctrl: &mut dyn Controller,
    specs: &[&RunSpec],
    opts: &EpisodeOptions,
    record: &[bool],
) -> Result<Vec<(RunMetrics, Option<Trace>)>, EvalError> {
    let n = specs.len();
    assert!(
        envs.len() >= n && record.len() == n,
        "run_lockstep: a plant and a record flag per run"
    );
    let envs = &mut envs[..n];
    let Some(first) = envs.first() else {
        return Ok(Vec::new());
    };
    if first.obs_dim() != OBS_DIM || first.act_dim() != ACT_DIM || first.state_dim() != OBS_DIM {
        return Err(EvalError::Invalid(format!(
            "the plant has {} observations, {} state values and {} actions; the quadrotor evaluation needs {OBS_DIM}, {OBS_DIM} and {ACT_DIM}",
            first.obs_dim(),
            first.state_dim(),
            first.act_dim()
        )));
    }
    let dt = first.dt();
    let steps = (opts.duration / dt).round() as usize;
    let mut obs = vec![0.0; n * OBS_DIM];
    let mut state = vec![0.0; n * OBS_DIM];
    let mut u = vec![0.0; n * ACT_DIM];
    let mut line = DelayLine::new(opts.controller_delay, opts.controller_delay_fill);
    ctrl.reset();
    for (((env, spec), o), x) in envs
        .iter_mut()
        .zip(specs)
        .zip(obs.chunks_exact_mut(OBS_DIM))
        .zip(state.chunks_exact_mut(OBS_DIM))
    {
        let params: Vec<(&str, f64)> = spec.params.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        env.reset(&spec.x0, &params, o).map_err(EvalError::env)?;
        env.state(x).map_err(EvalError::env)?;
    }

    let t: Vec<f64> = (0..=steps).map(|k| k as f64 * dt).collect();
    let mut eta: Vec<Vec<[f64; 3]>> = (0..n).map(|_| Vec::with_capacity(steps + 1)).collect();
    let mut u_all: Vec<Vec<[f64; ACT_DIM]>> = (0..n).map(|_| Vec::with_capacity(steps)).collect();
    let mut traces: Vec<Option<Trace>> = record
        .iter()
        .map(|&r| {
            r.then(|| Trace {
                t: t.clone(),
                state: Vec::with_capacity(steps + 1),
                measured: Vec::with_capacity(steps + 1),
                u: Vec::with_capacity(steps),
                tau: Vec::with_capacity(steps),
            })
        })
        .collect();
    let mut tau = [0.0; ACT_DIM];
    for k in 0..=steps {
        for (i, (o, x)) in obs
            .chunks_exact(OBS_DIM)
            .zip(state.chunks_exact(OBS_DIM))
            .enumerate()
        {
            eta[i].push([x[0], x[1], x[2]]);
            if let Some(tr) = traces[i].as_mut() {
                tr.state.push(x.try_into().expect("OBS_DIM values"));
                tr.measured.push(o.try_into().expect("OBS_DIM values"));
            }
        }
        if k == steps {
            break;
        }
        match line.exchange(&obs) {
            Exchange::Zero => u.fill(0.0),
            // The initial fill reads the law without advancing its state
            // (one lane at a time: a peek equals the batched command).
            Exchange::Peek(y) => {
                for (yi, ui) in y.chunks_exact(OBS_DIM).zip(u.chunks_exact_mut(ACT_DIM)) {
                    ctrl.peek(yi, ui);
                }
            }
            Exchange::Act(y) => ctrl.act_batch(n, y, &mut u),
        }
        for (i, (((env, o), x), ui)) in envs
            .iter_mut()
            .zip(obs.chunks_exact_mut(OBS_DIM))
            .zip(state.chunks_exact_mut(OBS_DIM))
            .zip(u.chunks_exact(ACT_DIM))
            .enumerate()
        {
            env.step(ui, o).map_err(EvalError::env)?;
            env.state(x).map_err(EvalError::env)?;
            let ui: [f64; ACT_DIM] = ui.try_into().expect("ACT_DIM values");
            u_all[i].push(ui);
            if let Some(tr) = traces[i].as_mut() {
                env.torque(&mut tau).map_err(EvalError::env)?;
                tr.u.push(ui);
                tr.tau.push(tau);
            }
        }
    }
    Ok(eta
        .iter()
        .zip(&u_all)
        .zip(traces)
        .map(|((eta, u), trace)| {
            let metrics = RunMetrics::compute(
                &t,
                eta,
                u,
                opts.settle_until,
                opts.window_from,
                opts.axis_floor,
            );
            (metrics, trace)
        })
        .collect())
}

/// Runs every spec in parallel on up to `workers` threads of the current
/// rayon pool (0: as many as the pool has), recording the trace of the runs
/// for which `record(index)` is true. Each worker builds up to [`LANES`]
/// plants with `make_env` and one controller with `make_ctrl`, takes the
/// next block of runs from a shared counter and runs it in lockstep
/// ([`run_lockstep`]) until none is left.
///
/// Stops at the first error (other workers finish their current block) and
/// returns it.
pub fn run_all<E, FE, FC>(
    specs: &[RunSpec],
    opts: &EpisodeOptions,
    workers: usize,
    record: &(dyn Fn(usize) -> bool + Sync),
    make_env: FE,
    make_ctrl: FC,
) -> Result<Vec<RunResult>, EvalError>
where
    E: Plant,
    FE: Fn() -> Result<E, EvalError> + Sync,
    FC: Fn() -> Result<Box<dyn Controller + Send>, EvalError> + Sync,
{
    run_all_lanes(specs, opts, workers, LANES, record, make_env, make_ctrl)
}

/// [`run_all`] with at most `lanes` plants per worker.
pub fn run_all_lanes<E, FE, FC>(
    specs: &[RunSpec],
    opts: &EpisodeOptions,
    workers: usize,
    lanes: usize,
    record: &(dyn Fn(usize) -> bool + Sync),
    make_env: FE,
    make_ctrl: FC,
) -> Result<Vec<RunResult>, EvalError>
where
    E: Plant,
    FE: Fn() -> Result<E, EvalError> + Sync,
    FC: Fn() -> Result<Box<dyn Controller + Send>, EvalError> + Sync,
{
    par_blocks(
        specs.len(),
        workers,
        lanes,
        || Ok((Vec::<E>::new(), make_ctrl()?)),
        |(envs, ctrl), runs| {
            while envs.len() < runs.len() {
                envs.push(make_env()?);
            }
            let these: Vec<&RunSpec> = specs[runs.clone()].iter().collect();
            let flags: Vec<bool> = runs.clone().map(record).collect();
            let results = run_lockstep(envs, ctrl.as_mut(), &these, opts, &flags)?;
            Ok(runs
                .zip(results)
                .map(|(i, (metrics, trace))| RunResult {
                    index: i,
                    spec: specs[i].clone(),
                    metrics,
                    trace,
                })
                .collect())
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testenv::ToyPlant;
    use rsddpg_controller::quadrotor::Pd;

    fn spec(i: usize) -> RunSpec {
        RunSpec {
            label: format!("r{i}"),
            x0: [0.1 * i as f64, -0.2, 0.3, 0.0, 0.5, 0.0],
            params: vec![],
        }
    }

    #[test]
    fn an_episode_has_n_plus_one_states_and_n_commands() {
        let mut env = ToyPlant::default();
        let mut pd = Pd::default();
        let (m, tr) = run_episode(
            &mut env,
            &mut pd,
            &spec(3),
            &EpisodeOptions::default(),
            true,
        )
        .unwrap();
        let tr = tr.unwrap();
        assert_eq!(tr.t.len(), 1001);
        assert_eq!(tr.u.len(), 1000);
        assert_eq!(tr.tau.len(), 1000);
        assert!((tr.t[1000] - 10.0).abs() < 1e-9);
        assert_eq!(tr.state[0], spec(3).x0);
        assert_eq!(tr.measured[0], spec(3).x0);
        assert!(m.success(), "{m:?}");
    }

    #[test]
    fn results_do_not_depend_on_the_number_of_workers() {
        let specs: Vec<RunSpec> = (0..9).map(spec).collect();
        let opts = EpisodeOptions::default();
        let go = |w| {
            run_all(
                &specs,
                &opts,
                w,
                &|i| i == 4,
                || Ok(ToyPlant::default()),
                || Ok(Box::new(Pd::default()) as Box<dyn Controller + Send>),
            )
            .unwrap()
        };
        let one = go(1);
        let two = go(2);
        assert_eq!(one.len(), 9);
        for (a, b) in one.iter().zip(&two) {
            assert_eq!(a.index, b.index);
            assert_eq!(a.metrics, b.metrics);
        }
        assert!(two[4].trace.is_some() && two[3].trace.is_none());
    }

    /// PD on the toy plant, one plant per worker and then `lanes` plants
    /// in lockstep: every run's index, metrics and trace are equal. Returns
    /// the one-at-a-time results.
    fn assert_lockstep_equals_one_at_a_time(
        specs: &[RunSpec],
        opts: &EpisodeOptions,
        record: &(dyn Fn(usize) -> bool + Sync),
        lanes: &[usize],
    ) -> Vec<RunResult> {
        let go = |lanes| {
            run_all_lanes(
                specs,
                opts,
                1,
                lanes,
                record,
                || Ok(ToyPlant::default()),
                || Ok(Box::new(Pd::default()) as Box<dyn Controller + Send>),
            )
            .unwrap()
        };
        let one = go(1);
        for &lanes in lanes {
            for (a, b) in one.iter().zip(&go(lanes)) {
                assert_eq!(a.index, b.index);
                assert_eq!(a.metrics, b.metrics, "lanes {lanes}, run {}", a.index);
                assert_eq!(a.trace, b.trace, "lanes {lanes}, run {}", a.index);
            }
        }
        one
    }

    #[test]
    fn lockstep_runs_equal_runs_one_at_a_time() {
        let specs: Vec<RunSpec> = (0..11).map(spec).collect();
        let one = assert_lockstep_equals_one_at_a_time(
            &specs,
            &EpisodeOptions::default(),
            &|i| i % 4 == 1,
            &[3, 32],
        );
        assert!(one[5].trace.is_some() && one[6].trace.is_none());
    }

    fn noisy(i: usize) -> RunSpec {
        let mut s = spec(i);
        s.params = vec![
            ("sensor_noise_angle".into(), 0.01),
            ("sensor_noise_rate".into(), 0.05),
            ("sensor_noise_seed".into(), i as f64),
            ("actuator_dead_time".into(), 0.01),
            ("actuator_time_constant".into(), 0.03),
        ];
        s
    }

    #[test]
    fn the_controller_sees_the_delayed_observation_and_the_metrics_the_true_state() {
        let opts = EpisodeOptions {
            controller_delay: 2,
            ..EpisodeOptions::default()
        };
        let mut env = ToyPlant::default();
        let mut pd = Pd::default();
        let (m, tr) = run_episode(&mut env, &mut pd, &noisy(3), &opts, true).unwrap();
        let tr = tr.unwrap();
        assert_ne!(tr.measured[10], tr.state[10]);
        // u_k = pd(y_(k-2)), u_0 = u_1 = pd(y_0) (the default fill).
        let law = |y: &[f64; 6]| {
            let mut u = [0.0; 3];
            Pd::default().act(y, &mut u);
            u
        };
        assert_eq!(tr.u[0], law(&tr.measured[0]));
        assert_eq!(tr.u[1], law(&tr.measured[0]));
        for k in 2..tr.u.len() {
            assert_eq!(tr.u[k], law(&tr.measured[k - 2]), "step {k}");
        }
        // The metrics are the true state's.
        let eta = tr.eta();
        let exact = RunMetrics::compute(
            &tr.t,
            &eta,
            &tr.u,
            opts.settle_until,
            opts.window_from,
            opts.axis_floor,
        );
        assert_eq!(m, exact);
        assert!(m.u_tv.unwrap() > 0.0 && m.u_mean_abs.unwrap() > 0.0);

        // The zero fill: u_0 = u_1 = 0, u_2 = pd(0) = 0, then pd(y_(k-2)).
        let zero = EpisodeOptions {
            controller_delay_fill: DelayFill::Zero,
            ..opts
        };
        let (_, tz) = run_episode(&mut env, &mut pd, &noisy(3), &zero, true).unwrap();
        let tz = tz.unwrap();
        assert_eq!(tz.u[..3], [[0.0; 3]; 3]);
        assert_eq!(tz.u[3], law(&tz.measured[1]));
    }

    #[test]
    fn lockstep_under_delay_lag_and_noise_equals_one_plant_at_a_time() {
        let specs: Vec<RunSpec> = (0..11).map(noisy).collect();
        for fill in [DelayFill::Initial, DelayFill::Zero] {
            let opts = EpisodeOptions {
                controller_delay: 2,
                controller_delay_fill: fill,
                ..EpisodeOptions::default()
            };
            assert_lockstep_equals_one_at_a_time(&specs, &opts, &|i| i % 3 == 1, &[4, 32]);
        }
    }

    /// A 12 → 24 → 3 policy with an action history of 2 and fixed
    /// pseudo-random weights (wide enough for the batched blocks).
    fn history_policy() -> Policy {
        use rsddpg_controller::{Activation, Layer};
        let w =
            |n: usize, k: f32| -> Vec<f32> { (0..n).map(|i| (i as f32 * k).sin() * 0.6).collect() };
        let file = PolicyFile {
            format: rsddpg_controller::policy::FORMAT.into(),
            obs_scale: crate::plant::STATE_SCALE.to_vec(),
            layers: vec![
                Layer {
                    inputs: 12,
                    outputs: 24,
                    activation: Activation::Relu,
                    weights: w(12 * 24, 0.71),
                    bias: w(24, 1.3),
                },
                Layer {
                    inputs: 24,
                    outputs: 3,
                    activation: Activation::Tanh,
                    weights: w(24 * 3, 0.37),
                    bias: w(3, 2.1),
                },
            ],
            actor_zero: None,
            base: None,
            residual_bound: 1.0,
            residual_gate: None,
            history: 2,
            io: None,
            meta: serde_json::json!({"preset": "history-test"}),
        };
        Policy::new(file).unwrap()
    }

    #[test]
    fn a_history_policy_behind_an_exchange_delay_acts_as_in_simulate_in_every_lane() {
        let specs: Vec<RunSpec> = (0..40).map(noisy).collect();
        let policy = history_policy();
        for fill in [DelayFill::Initial, DelayFill::Zero] {
            let opts = EpisodeOptions {
                duration: 2.0,
                controller_delay: 2,
                controller_delay_fill: fill,
                ..EpisodeOptions::default()
            };
            let go = |lanes| {
                run_all_lanes(
                    &specs,
                    &opts,
                    1,
                    lanes,
                    &|_| true,
                    || Ok(ToyPlant::default()),
                    || Ok(Box::new(policy.clone()) as Box<dyn Controller + Send>),
                )
                .unwrap()
            };
            let one = go(1);
            for (a, b) in one.iter().zip(&go(LANES)) {
                assert_eq!(a.trace, b.trace, "{fill:?}, run {}", a.index);
            }
            // simulate's loop: the fill peeks, then one act per step.
            for r in &one[..3] {
                let tr = r.trace.as_ref().unwrap();
                let mut c = policy.clone();
                c.reset();
                let mut line = DelayLine::new(2, fill);
                for (k, y) in tr.measured[..tr.u.len()].iter().enumerate() {
                    let mut u = [0.0; 3];
                    match line.exchange(y) {
                        Exchange::Zero => {}
                        Exchange::Peek(y) => c.peek(y, &mut u),
                        Exchange::Act(y) => c.act(y, &mut u),
                    }
                    assert_eq!(u, tr.u[k], "{fill:?}, run {}, step {k}", r.index);
                }
            }
        }
    }

    #[test]
    fn a_plant_error_is_returned() {
        let mut s = spec(1);
        s.params.push(("no_such_parameter".into(), 1.0));
        let r = run_all(
            &[spec(0), s],
            &EpisodeOptions::default(),
            2,
            &|_| false,
            || Ok(ToyPlant::default()),
            || Ok(Box::new(Pd::default()) as Box<dyn Controller + Send>),
        );
        let e = r.unwrap_err().to_string();
        assert!(e.contains("no_such_parameter"), "{e}");
    }
}
