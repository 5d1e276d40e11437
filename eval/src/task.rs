//! The evaluation of any setpoint task on any [`Env`] (issue #18): Monte
//! Carlo over the task's initial states and setpoints, its nominal case,
//! and the task metrics of every run, summarised. (A plant's own named
//! scenarios live above this crate.)
//!
//! A [`TaskProtocol`] is what the evaluation needs to know of a task: the
//! range of every `x0` entry ([`Env::reset`]'s layout; for rsddpg-task's
//! `TaskEnv`: the initial-state parameters, then the drawn setpoints), the
//! nominal `x0`, the settling floor and success time, the episode length,
//! the steady-state window and FMU parameter overrides. The plant is any
//! [`Env`]: its true state ([`Env::state`]) starts with
//! [`Env::error_dim`] tracked errors e (the rest are rates), which every
//! metric scores; the controller sees only the observation and commands
//! a ∈ [−1, 1]^m.
//!
//! # The runs
//! [`TaskProtocol::plan`]: run 0 is the nominal case (label `nominal`),
//! runs 1..=N the Monte Carlo draws (labels `mc0` … `mc{N−1}`):
//! x0_j = mid_j + half_j·U(−1, 1) with mid = (lo + hi)/2 and half =
//! (hi − lo)/2 of entry j's range, drawn from ChaCha8 seeded with `seed`,
//! run by run, entry by entry (one draw per entry, also for a range of
//! width 0), so the first 100 of 1000 runs are the 100-run set. (The
//! studies' evaluation seed is 2027.)
//!
//! # The metrics of a run ([`TaskMetrics`])
//! The record has n + 1 states (t_k = k·dt, k = 0 … n, n =
//! `episode_steps`) and n commands (u_k held on [t_k, t_k+1)).
//! - `settling_time`: [`rsddpg_task::settling_time_dt`] on ‖e(t_k)‖ (the
//!   Euclidean norm of the tracked errors), band max(0.02·‖e(0)‖, `floor`):
//!   the first t_k after which ‖e‖ stays in the band to the end; `None`
//!   (+∞ in the statistics) when the last sample is outside, or only the
//!   last is inside, or when any state value became non-finite (as
//!   [`crate::metrics::RunMetrics`]).
//! - `success`: settled and t_s ≤ `success_time`.
//! - `tracking_error`: the mean of ‖e(t_k)‖ over the samples with t_k in
//!   the closed window [from, to] (the final state counts): the steady-state
//!   error, over the same window as the smoothness so that "settled", "how
//!   close" and "how quiet" describe one stretch of the episode. The last
//!   20 % of the episode would be a second, arbitrary window; the window
//!   is a parameter instead ([`TaskProtocol::window`], by default the last
//!   half, [`TaskProtocol::last_half`]: SPEC §4's 5–10 s for a 10 s
//!   episode).
//! - `final_error`: ‖e(t_n)‖.
//! - `u_mean_abs`, `u_tv`: the command's mean |u| over the window's
//!   commands and axes, and its total variation Σ‖u_k − u_(k−1)‖₁ per
//!   second, over the commands with t_k in [from, to): the definitions of
//!   [`rsddpg_task::smoothness`] with the window as a parameter
//!   ([`u_mean_abs_in`], [`u_tv_in`]; for [5, 10) and three axes they equal
//!   the task crate's bit for bit, a test checks it).
//!
//! # Reproducibility
//! A run's result depends only on the protocol, its [`TaskSpec`], the
//! plant and the controller, never on the worker that ran it or the number
//! of workers: each worker builds one plant and one controller, resets both
//! before every episode, and results come back in plan order.
//!
//! A worker runs its episodes one at a time with [`Controller::act`],
//! unlike a lockstep runner's batches: a stateful controller
//! whose `act_batch` shares its state across lanes (the default `act_batch`
//! of a controller with an integrator, e.g. `ServoPid`) stays correct here.

use std::io::Write;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rsddpg_controller::Controller;
use rsddpg_harness::Env;
use serde::{Deserialize, Serialize};

use crate::parallel::par_blocks;
use crate::stats::{finite, mean, median_sorted, percentile_sorted, settling_values, sorted};
use crate::write_file;
use crate::EvalError;

/// What the evaluation knows of a task (built from a task file by the
/// caller).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskProtocol {
    /// The range [lo, hi] of every `x0` entry (`Env::x0_dim()` of them, in
    /// `Env::reset`'s order), native units.
    pub x0_range: Vec<[f64; 2]>,
    /// The nominal `x0` (one value per entry).
    pub nominal: Vec<f64>,
    /// The entries' names for the per-run CSV header (empty: `x0_0`,
    /// `x0_1`, …).
    pub x0_names: Vec<String>,
    /// The settling floor on ‖e‖, the tracked errors' native units.
    pub floor: f64,
    /// A run succeeds when it settles within this, s.
    pub success_time: f64,
    /// Control steps per episode (the episode is `episode_steps · dt`).
    pub episode_steps: usize,
    /// The steady-state window [from, to], s: `tracking_error` over the
    /// states with t in [from, to], `u_mean_abs` and `u_tv` over the
    /// commands with t in [from, to). Usually [`TaskProtocol::last_half`].
    pub window: [f64; 2],
    /// FMU parameter overrides for every run (name, value).
    pub params: Vec<(String, f64)>,
}

impl TaskProtocol {
    /// The last half of an episode of `episode_time` s, [T/2, T]: the
    /// default steady-state window (for a 10 s episode SPEC §4's 5–10 s of
    /// [`rsddpg_task::smoothness`]; for a 3 s step, 1.5–3 s).
    pub fn last_half(episode_time: f64) -> [f64; 2] {
        [0.5 * episode_time, episode_time]
    }

    /// Checks the protocol on its own: one line per problem.
    pub fn validate(&self) -> Result<(), EvalError> {
        let mut errs = Vec::new();
        let d = self.x0_range.len();
        if self.nominal.len() != d {
            errs.push(format!(
                "the nominal x0 has {} values, the x0 ranges {d}",
                self.nominal.len()
            ));
        }
        if !self.x0_names.is_empty() && self.x0_names.len() != d {
            errs.push(format!(
                "{} x0 names for {d} x0 ranges",
                self.x0_names.len()
            ));
        }
        for (j, [lo, hi]) in self.x0_range.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                errs.push(format!(
                    "x0 range {} = [{lo}, {hi}]: not a finite range with lo ≤ hi",
                    self.x0_name(j)
                ));
            }
        }
        if let Some(j) = self.nominal.iter().position(|v| !v.is_finite()) {
            errs.push(format!("nominal {} is not finite", self.x0_name(j)));
        }
        if !(self.floor.is_finite() && self.floor >= 0.0) {
            errs.push(format!("settling floor {}: not finite and ≥ 0", self.floor));
        }
        if !(self.success_time.is_finite() && self.success_time >= 0.0) {
            errs.push(format!(
                "success time {}: not finite and ≥ 0",
                self.success_time
            ));
        }
        if self.episode_steps == 0 {
            errs.push("an episode of 0 steps".to_owned());
        }
        let [from, to] = self.window;
        if !(from.is_finite() && to.is_finite() && from >= 0.0 && from < to) {
            errs.push(format!(
                "window [{from}, {to}]: not a finite window with 0 ≤ from < to"
            ));
        }
        if errs.is_empty() {
            Ok(())
        } else {
            Err(EvalError::Invalid(errs.join("\n")))
        }
    }

    /// The name of `x0` entry `j` (its CSV column).
    pub fn x0_name(&self, j: usize) -> String {
        self.x0_names
            .get(j)
            .cloned()
            .unwrap_or_else(|| format!("x0_{j}"))
    }

    /// `runs` Monte Carlo initial states, x0_j = mid_j + half_j·U(−1, 1),
    /// from ChaCha8 seeded with `seed` (see the module doc).
    pub fn monte_carlo_x0(&self, seed: u64, runs: usize) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..runs)
            .map(|_| {
                self.x0_range
                    .iter()
                    .map(|&[lo, hi]| {
                        let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                        mid + half * rng.gen_range(-1.0..1.0)
                    })
                    .collect()
            })
            .collect()
    }

    /// The runs of an evaluation: the nominal case (run 0), then `runs`
    /// Monte Carlo draws of `seed`; every run with [`TaskProtocol::params`].
    pub fn plan(&self, seed: u64, runs: usize) -> Vec<TaskSpec> {
        let nominal = TaskSpec {
            label: NOMINAL.to_owned(),
            x0: self.nominal.clone(),
            params: self.params.clone(),
        };
        std::iter::once(nominal)
            .chain(
                self.monte_carlo_x0(seed, runs)
                    .into_iter()
                    .enumerate()
                    .map(|(i, x0)| TaskSpec {
                        label: format!("mc{i}"),
                        x0,
                        params: self.params.clone(),
                    }),
            )
            .collect()
    }
}

/// The label of the nominal run.
pub const NOMINAL: &str = "nominal";

/// One run: where it starts and which FMU parameters it overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSpec {
    /// `nominal`, `mc0`, `mc1`, …
    pub label: String,
    /// The initial state and setpoints ([`Env::reset`]'s `x0`).
    pub x0: Vec<f64>,
    /// FMU parameter overrides (name, value).
    pub params: Vec<(String, f64)>,
}

/// The metrics of one run (see the module doc for each definition); units
/// are the tracked errors' (native) units, s, and fractions of the
/// command range.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TaskMetrics {
    /// ‖e(0)‖: the band is max(0.02·e0, floor).
    pub e0: f64,
    /// Settling time of ‖e‖, s (`None`: never settles, or diverged).
    pub settling_time: Option<f64>,
    /// Settled within the protocol's success time.
    pub success: bool,
    /// Mean ‖e‖ over the window's states (`None`: no state in the window,
    /// or the run diverged).
    pub tracking_error: Option<f64>,
    /// ‖e‖ at the end of the episode (`None`: not finite).
    pub final_error: Option<f64>,
    /// Mean |u| over the window's commands and the axes.
    pub u_mean_abs: Option<f64>,
    /// Total variation of u over the window, per second.
    pub u_tv: Option<f64>,
    /// Every state value stayed finite.
    pub finite: bool,
    /// A termination bound of the task ended the run early
    /// ([`Env::terminated`]): it has not settled, and its window metrics
    /// cover only what it ran.
    #[serde(default, skip_serializing_if = "is_false")]
    pub terminated: bool,
    /// The control steps the run took (fewer than the episode's when a
    /// termination bound ended it); not serialised.
    #[serde(skip)]
    pub steps_run: usize,
}

/// Equal metrics: every serialised field (`steps_run`, which a summary
/// read back from JSON does not have, aside).
impl PartialEq for TaskMetrics {
    fn eq(&self, o: &Self) -> bool {
        let key = |m: &Self| {
            (
                m.e0,
                m.settling_time,
                m.success,
                m.tracking_error,
                m.final_error,
                m.u_mean_abs,
                m.u_tv,
                m.finite,
                m.terminated,
            )
        };
        key(self) == key(o)
    }
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl TaskMetrics {
    /// The metrics of a record: ‖e‖ at t_k = k·dt (n + 1 values), the
    /// commands `u` one after the other (n × `act_dim` values), and whether
    /// every state value was finite.
    pub fn compute(
        protocol: &TaskProtocol,
        dt: f64,
        e_norm: &[f64],
        u: &[f64],
        act_dim: usize,
        finite_state: bool,
    ) -> Self {
        let t: Vec<f64> = (0..e_norm.len()).map(|k| k as f64 * dt).collect();
        let ts = finite_state
            .then(|| finite(rsddpg_task::settling_time_dt(e_norm, dt, protocol.floor)))
            .flatten();
        let [from, to] = protocol.window;
        let inside: Vec<f64> = t
            .iter()
            .zip(e_norm)
            .filter(|(tk, _)| **tk >= from - 1e-9 && **tk <= to + 1e-9)
            .map(|(_, e)| *e)
            .collect();
        let tracking = (!inside.is_empty()).then(|| mean(&inside));
        Self {
            e0: e_norm.first().copied().unwrap_or(f64::NAN),
            settling_time: ts,
            success: ts.is_some_and(|ts| ts <= protocol.success_time),
            tracking_error: tracking.and_then(finite),
            final_error: e_norm.last().copied().and_then(finite),
            u_mean_abs: u_mean_abs_in(&t, u, act_dim, protocol.window),
            u_tv: u_tv_in(&t, u, act_dim, protocol.window),
            finite: finite_state,
            terminated: false,
            steps_run: u.len() / act_dim.max(1),
        }
    }
}

/// The commands k < n with t_k in [from, to) (the 1e-9 s tolerance of
/// [`rsddpg_task::smoothness::in_window`]), as a range.
fn command_window(t: &[f64], n: usize, [from, to]: [f64; 2]) -> std::ops::Range<usize> {
    let inside = |tk: f64| (from - 1e-9..to - 1e-9).contains(&tk);
    let first = (0..n).find(|&k| inside(t[k])).unwrap_or(n);
    let last = (first..n).find(|&k| !inside(t[k])).unwrap_or(n);
    first..last
}

/// [`rsddpg_task::u_mean_abs`] over the window [from, to) instead of
/// 5–10 s, for `act_dim` axes: `u` holds the commands one after the other,
/// `t` the sample times (at least one per command). `None` without a
/// command in the window.
pub fn u_mean_abs_in(t: &[f64], u: &[f64], act_dim: usize, window: [f64; 2]) -> Option<f64> {
    if act_dim == 0 {
        return None;
    }
    let w = command_window(t, (u.len() / act_dim).min(t.len()), window);
    if w.is_empty() {
        return None;
    }
    let n = (w.len() * act_dim) as f64;
    let cmds = &u[w.start * act_dim..w.end * act_dim];
    Some(cmds.iter().map(|v| v.abs()).sum::<f64>() / n)
}

/// [`rsddpg_task::u_tv`] over the window [from, to) instead of 5–10 s, for
/// `act_dim` axes: Σ_k ‖u_k − u_(k−1)‖₁ over the window's commands (the
/// first term reaches back to the command before the window) per second of
/// the window's steps. `None` without a command in the window.
pub fn u_tv_in(t: &[f64], u: &[f64], act_dim: usize, window: [f64; 2]) -> Option<f64> {
    if act_dim == 0 {
        return None;
    }
    let w = command_window(t, (u.len() / act_dim).min(t.len()), window);
    if w.is_empty() {
        return None;
    }
    let at = |k: usize| &u[k * act_dim..(k + 1) * act_dim];
    let mut tv = 0.0;
    let mut span = 0.0;
    for k in w {
        if k > 0 {
            tv += at(k)
                .iter()
                .zip(at(k - 1))
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>();
        }
        span += match (t.get(k + 1), k.checked_sub(1)) {
            (Some(next), _) => next - t[k],
            (None, Some(prev)) => t[k] - t[prev],
            (None, None) => 0.0,
        };
    }
    (span > 0.0).then(|| tv / span)
}

/// The full record of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TaskTrace {
    /// Sample times t_k = k·dt, s (n + 1 values).
    pub t: Vec<f64>,
    /// The true state at t_k (n + 1 rows of `state_dim()`): the metrics'.
    pub state: Vec<Vec<f64>>,
    /// The observation at t_k (n + 1 rows of `obs_dim()`): the
    /// controller's.
    pub obs: Vec<Vec<f64>>,
    /// The commands, u_k held over [t_k, t_k+1) (n rows of `act_dim()`).
    pub u: Vec<Vec<f64>>,
}

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskRun {
    /// Its position in the plan (0: the nominal case).
    pub index: usize,
    /// The run.
    pub spec: TaskSpec,
    /// Its metrics.
    pub metrics: TaskMetrics,
    /// Its record, when asked for.
    pub trace: Option<TaskTrace>,
}

/// Euclidean norm, summed in index order.
fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Checks that `env` fits the protocol: `x0_dim()` entries, at least one
/// tracked error and one command.
fn check_env<E: Env>(env: &E, protocol: &TaskProtocol) -> Result<(), EvalError> {
    let (d, sd, ed, ad) = (
        env.x0_dim(),
        env.state_dim(),
        env.error_dim(),
        env.act_dim(),
    );
    if d != protocol.x0_range.len() {
        return Err(EvalError::Invalid(format!(
            "the plant takes {d} x0 values, the task has {} x0 ranges",
            protocol.x0_range.len()
        )));
    }
    if ed == 0 || ed > sd || ad == 0 {
        return Err(EvalError::Invalid(format!(
            "the plant has {ed} tracked errors in a state of {sd} values and {ad} commands: a task needs 1 ≤ errors ≤ state values and a command"
        )));
    }
    Ok(())
}

/// Runs one episode of `ctrl` on `env` from `spec` for
/// `protocol.episode_steps` steps: resets the controller and the plant,
/// then at each step commands from the observation and scores the true
/// state. Returns the metrics and, when `record`, the trace.
pub fn run_task_episode<E: Env>(
    env: &mut E,
    ctrl: &mut dyn Controller,
    protocol: &TaskProtocol,
    spec: &TaskSpec,
    record: bool,
) -> Result<(TaskMetrics, Option<TaskTrace>), EvalError> {
    check_env(env, protocol)?;
    if spec.x0.len() != env.x0_dim() {
        return Err(EvalError::Invalid(format!(
            "run {}: x0 has {} values, the plant takes {}",
            spec.label,
            spec.x0.len(),
            env.x0_dim()
        )));
    }
    let (od, sd, ad, ed) = (
        env.obs_dim(),
        env.state_dim(),
        env.act_dim(),
        env.error_dim(),
    );
    let (dt, n) = (env.dt(), protocol.episode_steps);
    let mut obs = vec![0.0; od];
    let mut x = vec![0.0; sd];
    let mut u = vec![0.0; ad];
    let mut e_norm = Vec::with_capacity(n + 1);
    let mut u_all = Vec::with_capacity(n * ad);
    let mut finite_state = true;
    let mut terminated = false;
    let mut trace = record.then(|| TaskTrace {
        t: (0..=n).map(|k| k as f64 * dt).collect(),
        state: Vec::with_capacity(n + 1),
        obs: Vec::with_capacity(n + 1),
        u: Vec::with_capacity(n),
    });
    ctrl.reset();
    let params: Vec<(&str, f64)> = spec.params.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    env.reset(&spec.x0, &params, &mut obs)
        .map_err(EvalError::env)?;
    env.state(&mut x).map_err(EvalError::env)?;
    for k in 0..=n {
        finite_state &= x.iter().all(|v| v.is_finite());
        e_norm.push(norm(&x[..ed]));
        if let Some(tr) = trace.as_mut() {
            tr.state.push(x.clone());
            tr.obs.push(obs.clone());
        }
        // A terminal state is the run's last record.
        if k == n || terminated {
            break;
        }
        u.fill(0.0);
        ctrl.act(&obs, &mut u);
        u_all.extend_from_slice(&u);
        if let Some(tr) = trace.as_mut() {
            tr.u.push(u.clone());
        }
        env.step(&u, &mut obs).map_err(EvalError::env)?;
        env.state(&mut x).map_err(EvalError::env)?;
        terminated = env.terminated();
    }
    if let Some(tr) = trace.as_mut() {
        tr.t.truncate(tr.state.len());
    }
    let mut metrics = TaskMetrics::compute(protocol, dt, &e_norm, &u_all, ad, finite_state);
    if terminated {
        metrics.terminated = true;
        metrics.settling_time = None;
        metrics.success = false;
    }
    Ok((metrics, trace))
}

/// Runs every spec in parallel on up to `workers` threads of the current
/// rayon pool (0: as many as the pool has), recording the trace of the runs
/// for which `record(index)` is true. Each worker builds one plant with
/// `make_env` and one controller with `make_ctrl` and runs the episodes it
/// takes one after the other ([`run_task_episode`]); the results come back
/// in the order of `specs`, the same for any number of workers.
///
/// Every finished run also goes to `journal`, when there is one, as it
/// finishes (so what finished before a crash is on disk).
///
/// Stops at the first error and returns it.
pub fn run_task_all<E, FE, FC>(
    protocol: &TaskProtocol,
    specs: &[TaskSpec],
    workers: usize,
    record: &(dyn Fn(usize) -> bool + Sync),
    journal: Option<&RunsJournal>,
    make_env: FE,
    make_ctrl: FC,
) -> Result<Vec<TaskRun>, EvalError>
where
    E: Env,
    FE: Fn() -> Result<E, EvalError> + Sync,
    FC: Fn() -> Result<Box<dyn Controller + Send>, EvalError> + Sync,
{
    protocol.validate()?;
    par_blocks(
        specs.len(),
        workers,
        1,
        || Ok((make_env()?, make_ctrl()?)),
        |(env, ctrl), runs| {
            runs.map(|i| {
                let (metrics, trace) =
                    run_task_episode(env, ctrl.as_mut(), protocol, &specs[i], record(i))?;
                let run = TaskRun {
                    index: i,
                    spec: specs[i].clone(),
                    metrics,
                    trace,
                };
                if let Some(j) = journal {
                    j.record(&run)?;
                }
                Ok(run)
            })
            .collect()
        },
    )
}

/// The runs of a task evaluation: the nominal case first, then the Monte
/// Carlo draws ([`TaskProtocol::plan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskEvaluation {
    /// The seed of the Monte Carlo draws.
    pub seed: u64,
    /// Every run in plan order: `runs[0]` the nominal case.
    pub runs: Vec<TaskRun>,
}

impl TaskEvaluation {
    /// The nominal run.
    pub fn nominal(&self) -> &TaskRun {
        &self.runs[0]
    }

    /// The Monte Carlo runs.
    pub fn monte_carlo(&self) -> &[TaskRun] {
        &self.runs[1..]
    }
}

/// Evaluates a controller on a task: the nominal case and `runs` Monte
/// Carlo draws of `seed` ([`TaskProtocol::plan`]), through
/// [`run_task_all`].
pub fn evaluate_task<E, FE, FC>(
    protocol: &TaskProtocol,
    seed: u64,
    runs: usize,
    workers: usize,
    record: &(dyn Fn(usize) -> bool + Sync),
    make_env: FE,
    make_ctrl: FC,
) -> Result<TaskEvaluation, EvalError>
where
    E: Env,
    FE: Fn() -> Result<E, EvalError> + Sync,
    FC: Fn() -> Result<Box<dyn Controller + Send>, EvalError> + Sync,
{
    let specs = protocol.plan(seed, runs);
    evaluate_task_plan(protocol, seed, specs, workers, record, make_env, make_ctrl)
}

/// [`evaluate_task`] over a plan the caller has built (from
/// [`TaskProtocol::plan`], e.g. with per-run plant parameters drawn from
/// the task's uncertainty): `specs[0]` is the nominal case.
pub fn evaluate_task_plan<E, FE, FC>(
    protocol: &TaskProtocol,
    seed: u64,
    specs: Vec<TaskSpec>,
    workers: usize,
    record: &(dyn Fn(usize) -> bool + Sync),
    make_env: FE,
    make_ctrl: FC,
) -> Result<TaskEvaluation, EvalError>
where
    E: Env,
    FE: Fn() -> Result<E, EvalError> + Sync,
    FC: Fn() -> Result<Box<dyn Controller + Send>, EvalError> + Sync,
{
    let runs = run_task_all(protocol, &specs, workers, record, None, make_env, make_ctrl)?;
    Ok(TaskEvaluation { seed, runs })
}

/// The summary of a task evaluation for one controller (the JSON of
/// `rsddpg evaluate --task … --json`). The statistics are over the Monte
/// Carlo runs; the nominal run is reported on its own. Units: the tracked
/// errors' native units, s, fractions of the command range; a statistic
/// that is infinite or undefined is `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSummary {
    /// The task's name.
    pub task: String,
    /// The controller's name.
    pub controller: String,
    /// Number of Monte Carlo runs.
    pub runs: usize,
    /// Seed of the Monte Carlo draws.
    pub seed: u64,
    /// Settling floor on ‖e‖, native units.
    pub floor: f64,
    /// A run succeeds when it settles within this, s.
    pub success_time: f64,
    /// Control steps per episode.
    pub episode_steps: usize,
    /// The steady-state window [from, to], s.
    pub window: [f64; 2],
    /// Fraction of the Monte Carlo runs that succeeded (`null` without
    /// runs).
    pub success_rate: Option<f64>,
    /// Median settling time (never settled = +∞), s.
    pub settling_time_median: Option<f64>,
    /// 95th percentile of the settling time, s.
    pub settling_time_p95: Option<f64>,
    /// Largest settling time, s.
    pub settling_time_max: Option<f64>,
    /// Runs that never settled.
    pub never_settled: usize,
    /// Runs whose state became non-finite.
    pub diverged: usize,
    /// Runs a termination bound of the task ended (counted in
    /// `never_settled` too).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub terminated: usize,
    /// Median over runs of the tracking error (a run without one = +∞).
    pub tracking_error_median: Option<f64>,
    /// 95th percentile over runs of the tracking error.
    pub tracking_error_p95: Option<f64>,
    /// Median over runs of the mean |u| in the window.
    pub u_mean_abs_median: Option<f64>,
    /// Mean over runs of the mean |u| in the window.
    pub u_mean_abs_mean: Option<f64>,
    /// Median over runs of TV(u) in the window, 1/s.
    pub u_tv_median: Option<f64>,
    /// Mean over runs of TV(u) in the window, 1/s.
    pub u_tv_mean: Option<f64>,
    /// The FMU parameter overrides of every run.
    pub params: Vec<(String, f64)>,
    /// The FMU parameters drawn per Monte Carlo run from the task's
    /// `randomize` (empty: every run on the nominal plant).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub randomized: Vec<String>,
    /// The nominal run's metrics.
    pub nominal: TaskMetrics,
}

/// (median, mean) over runs of a per-run value, the runs without one left
/// out; `None` when none has one.
fn median_mean(values: impl Iterator<Item = Option<f64>>) -> (Option<f64>, Option<f64>) {
    let v = sorted(values.flatten());
    if v.is_empty() {
        return (None, None);
    }
    (finite(median_sorted(&v)), finite(mean(&v)))
}

impl TaskSummary {
    /// Summarises an evaluation of `controller` on the task `task`.
    pub fn new(
        task: &str,
        controller: &str,
        protocol: &TaskProtocol,
        evaluation: &TaskEvaluation,
    ) -> Self {
        let mc = evaluation.monte_carlo();
        let n = mc.len();
        let ts = settling_values(mc.iter().map(|r| r.metrics.settling_time));
        let err = sorted(
            mc.iter()
                .map(|r| r.metrics.tracking_error.unwrap_or(f64::INFINITY)),
        );
        let stat = |v: &[f64], p: f64| finite(percentile_sorted(v, p));
        let ok = mc.iter().filter(|r| r.metrics.success).count();
        let u_abs = median_mean(mc.iter().map(|r| r.metrics.u_mean_abs));
        let u_tv = median_mean(mc.iter().map(|r| r.metrics.u_tv));
        Self {
            task: task.to_owned(),
            controller: controller.to_owned(),
            runs: n,
            seed: evaluation.seed,
            floor: protocol.floor,
            success_time: protocol.success_time,
            episode_steps: protocol.episode_steps,
            window: protocol.window,
            success_rate: (n > 0).then(|| ok as f64 / n as f64),
            settling_time_median: stat(&ts, 50.0),
            settling_time_p95: stat(&ts, 95.0),
            settling_time_max: stat(&ts, 100.0),
            never_settled: ts.iter().filter(|t| t.is_infinite()).count(),
            diverged: mc.iter().filter(|r| !r.metrics.finite).count(),
            terminated: mc.iter().filter(|r| r.metrics.terminated).count(),
            tracking_error_median: stat(&err, 50.0),
            tracking_error_p95: stat(&err, 95.0),
            u_mean_abs_median: u_abs.0,
            u_mean_abs_mean: u_abs.1,
            u_tv_median: u_tv.0,
            u_tv_mean: u_tv.1,
            params: protocol.params.clone(),
            randomized: Vec::new(),
            nominal: evaluation.nominal().metrics.clone(),
        }
    }

    /// Reads a summary written by [`TaskSummary::write_json`].
    pub fn read_json(path: &Path) -> Result<Self, EvalError> {
        let text = std::fs::read_to_string(path).map_err(EvalError::io(path))?;
        serde_json::from_str(&text).map_err(EvalError::json(path))
    }

    /// Writes the summary as pretty JSON.
    pub fn write_json(&self, path: &Path) -> Result<(), EvalError> {
        let text = serde_json::to_string_pretty(self).map_err(EvalError::json(path))?;
        write_file(path, text.as_bytes())
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// The per-run table: one row per run
/// with its index, label, x0 (one column per entry, named by
/// [`TaskProtocol::x0_name`]), overrides (`name=value;…`), e0,
/// settling_time, success (0/1), tracking_error, final_error, u_mean_abs,
/// u_tv, finite (0/1); an empty field where a value is `None`. Numbers in
/// Rust's shortest round-trip form.
pub fn write_task_runs_csv(
    path: &Path,
    protocol: &TaskProtocol,
    runs: &[TaskRun],
) -> Result<(), EvalError> {
    let mut w = crate::csv_writer(path)?;
    w.write_record(runs_header(protocol))
        .map_err(EvalError::csv(path))?;
    for r in runs {
        w.write_record(run_row(r)).map_err(EvalError::csv(path))?;
    }
    w.flush().map_err(EvalError::io(path))
}

/// The header of a runs file ([`write_task_runs_csv`]).
fn runs_header(protocol: &TaskProtocol) -> Vec<String> {
    let mut header = vec!["run".to_owned(), "label".to_owned()];
    header.extend((0..protocol.x0_range.len()).map(|j| protocol.x0_name(j)));
    header.extend(
        [
            "params",
            "e0",
            "settling_time",
            "success",
            "tracking_error",
            "final_error",
            "u_mean_abs",
            "u_tv",
            "finite",
        ]
        .map(String::from),
    );
    header
}

/// One run's row of a runs file.
fn run_row(r: &TaskRun) -> Vec<String> {
    let m = &r.metrics;
    let params = r
        .spec
        .params
        .iter()
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join(";");
    let mut row = vec![r.index.to_string(), r.spec.label.clone()];
    row.extend(r.spec.x0.iter().map(|v| v.to_string()));
    row.push(params);
    row.push(m.e0.to_string());
    row.push(opt(m.settling_time));
    row.push(u8::from(m.success).to_string());
    row.push(opt(m.tracking_error));
    row.push(opt(m.final_error));
    row.push(opt(m.u_mean_abs));
    row.push(opt(m.u_tv));
    row.push(u8::from(m.finite).to_string());
    row
}

/// A runs file written while an evaluation runs: each run's row of
/// [`write_task_runs_csv`] is appended (and flushed) as the run finishes,
/// in the order the runs finish, so that what finished before a crash or
/// an error is on disk (its name should say it is incomplete, e.g.
/// `monte-carlo-runs.incomplete.csv`); [`RunsJournal::finish`] removes it
/// once the whole evaluation is written as it should be.
#[derive(Debug)]
pub struct RunsJournal {
    path: PathBuf,
    w: std::sync::Mutex<csv::Writer<std::fs::File>>,
}

impl RunsJournal {
    /// Creates (or truncates) the journal at `path`.
    pub fn create(path: &Path, protocol: &TaskProtocol) -> Result<Self, EvalError> {
        let mut w = crate::csv_writer(path)?;
        w.write_record(runs_header(protocol))
            .map_err(EvalError::csv(path))?;
        w.flush().map_err(EvalError::io(path))?;
        Ok(RunsJournal {
            path: path.to_owned(),
            w: std::sync::Mutex::new(w),
        })
    }

    /// The journal's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one finished run.
    pub fn record(&self, run: &TaskRun) -> Result<(), EvalError> {
        let mut w = self.w.lock().unwrap_or_else(|p| p.into_inner());
        w.write_record(run_row(run))
            .map_err(EvalError::csv(&self.path))?;
        w.flush().map_err(EvalError::io(&self.path))
    }

    /// Removes the journal: the evaluation finished and was written whole.
    pub fn finish(self) -> Result<(), EvalError> {
        drop(self.w);
        std::fs::remove_file(&self.path).map_err(EvalError::io(&self.path))
    }
}

/// The column names of [`write_task_traces_csv`]: one per value of a
/// trace's state, observation and command rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TraceColumns {
    /// The true state's values (the tracked errors, then the rates).
    pub state: Vec<String>,
    /// The controller's observation.
    pub obs: Vec<String>,
    /// The commands.
    pub u: Vec<String>,
}

/// The recorded runs' traces, one row per run and sample: `run`, `time`,
/// the state, the observation, then the command held from that sample on
/// (empty on a run's last sample, which has none). Runs without a trace
/// are left out. Numbers in Rust's shortest round-trip form.
pub fn write_task_traces_csv(
    path: &Path,
    columns: &TraceColumns,
    runs: &[TaskRun],
) -> Result<(), EvalError> {
    let mut w = crate::csv_writer(path)?;
    let mut header = vec!["run".to_owned(), "time".to_owned()];
    header.extend(columns.state.iter().cloned());
    header.extend(columns.obs.iter().cloned());
    header.extend(columns.u.iter().cloned());
    w.write_record(&header).map_err(EvalError::csv(path))?;
    for r in runs {
        let Some(tr) = &r.trace else { continue };
        let widths = |rows: &[Vec<f64>], n: usize| rows.iter().all(|v| v.len() == n);
        if !(widths(&tr.state, columns.state.len())
            && widths(&tr.obs, columns.obs.len())
            && widths(&tr.u, columns.u.len()))
        {
            return Err(EvalError::Invalid(format!(
                "run {}: its trace does not have {} state, {} observation and {} command values",
                r.index,
                columns.state.len(),
                columns.obs.len(),
                columns.u.len()
            )));
        }
        for (k, t) in tr.t.iter().enumerate() {
            let mut row = vec![r.index.to_string(), t.to_string()];
            let mut put = |values: Option<&Vec<f64>>, n: usize| match values {
                Some(v) => row.extend(v.iter().map(f64::to_string)),
                None => row.extend(std::iter::repeat_n(String::new(), n)),
            };
            put(tr.state.get(k), columns.state.len());
            put(tr.obs.get(k), columns.obs.len());
            put(tr.u.get(k), columns.u.len());
            w.write_record(&row).map_err(EvalError::csv(path))?;
        }
    }
    w.flush().map_err(EvalError::io(path))
}

/// Prints a short human-readable summary.
pub fn print_task_summary(out: &mut impl Write, s: &TaskSummary) -> std::io::Result<()> {
    let secs = |x: Option<f64>| x.map_or("never".to_owned(), |v| format!("{v:.3} s"));
    let num = |x: Option<f64>| x.map_or("—".to_owned(), |v| format!("{v:.4}"));
    writeln!(
        out,
        "{} on {} ({} Monte Carlo runs, seed {}; {}):",
        s.controller,
        s.task,
        s.runs,
        s.seed,
        if s.randomized.is_empty() {
            "nominal plant".to_owned()
        } else {
            format!("plant drawn per run: {}", s.randomized.join(", "))
        }
    )?;
    writeln!(
        out,
        "  success (t_s ≤ {} s, floor {}): {}",
        s.success_time,
        s.floor,
        s.success_rate
            .map_or("—".to_owned(), |r| format!("{:.1} %", 100.0 * r))
    )?;
    writeln!(
        out,
        "  settling time median {}  p95 {}  max {}  (never settled: {}, diverged: {}{})",
        secs(s.settling_time_median),
        secs(s.settling_time_p95),
        secs(s.settling_time_max),
        s.never_settled,
        s.diverged,
        if s.terminated > 0 {
            format!(", ended by a termination bound: {}", s.terminated)
        } else {
            String::new()
        }
    )?;
    writeln!(
        out,
        "  over {}–{} s: tracking error median {}  p95 {}   mean |u| {}   TV(u) {} /s",
        s.window[0],
        s.window[1],
        num(s.tracking_error_median),
        num(s.tracking_error_p95),
        num(s.u_mean_abs_mean),
        num(s.u_tv_mean)
    )?;
    let m = &s.nominal;
    writeln!(
        out,
        "  nominal: t_s {}  tracking error {}  final error {}  mean |u| {}  TV(u) {} /s",
        secs(m.settling_time),
        num(m.tracking_error),
        num(m.final_error),
        num(m.u_mean_abs),
        num(m.u_tv)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testenv::TrackPlant;

    /// The tracking plant's task: p0 ∈ [−1, 1], v0 = 0, r ∈ [−1, 1];
    /// nominal p0 = 0, r = 1 (a unit step); floor 0.005, success within
    /// 1 s; 3 s episodes of `dt`.
    fn servo_like(dt: f64) -> TaskProtocol {
        TaskProtocol {
            x0_range: vec![[-1.0, 1.0], [0.0, 0.0], [-1.0, 1.0]],
            nominal: vec![0.0, 0.0, 1.0],
            x0_names: vec!["p0".into(), "v0".into(), "r".into()],
            floor: 0.005,
            success_time: 1.0,
            episode_steps: (3.0 / dt).round() as usize,
            window: TaskProtocol::last_half(3.0),
            params: vec![],
        }
    }

    fn spec(x0: [f64; 3]) -> TaskSpec {
        TaskSpec {
            label: "case".into(),
            x0: x0.to_vec(),
            params: vec![],
        }
    }

    /// The deadbeat law of the sampled double integrator (dt, a_max): it
    /// brings (e, v) to zero in exactly two steps while |u| ≤ 1:
    /// a = −(e/dt² + 1.5·v/dt).
    struct Deadbeat {
        dt: f64,
        a_max: f64,
    }

    impl Controller for Deadbeat {
        fn name(&self) -> &str {
            "deadbeat"
        }
        fn act(&mut self, obs: &[f64], u: &mut [f64]) {
            let a = -(obs[0] / (self.dt * self.dt) + 1.5 * obs[1] / self.dt);
            u[0] = (a / self.a_max).clamp(-1.0, 1.0);
        }
    }

    /// A command script by step since the last reset: 1.0 for the first 15
    /// steps, then ±0.25, + on even steps.
    #[derive(Default)]
    struct Script {
        k: usize,
    }

    impl Controller for Script {
        fn name(&self) -> &str {
            "script"
        }
        fn act(&mut self, _obs: &[f64], u: &mut [f64]) {
            u[0] = match self.k {
                k if k < 15 => 1.0,
                k if k % 2 == 0 => 0.25,
                _ => -0.25,
            };
            self.k += 1;
        }
        fn reset(&mut self) {
            self.k = 0;
        }
    }

    /// A PID on the tracking plant's observation [p − r, v] with an error
    /// integral: state across steps, reset per episode.
    #[derive(Default)]
    struct Pid {
        integral: f64,
    }

    impl Controller for Pid {
        fn name(&self) -> &str {
            "pid"
        }
        fn act(&mut self, obs: &[f64], u: &mut [f64]) {
            // Integrating near the setpoint only (no windup).
            if obs[0].abs() < 0.1 {
                self.integral += obs[0] * 0.01;
            }
            u[0] = (-(6.0 * obs[0] + 2.0 * self.integral + 2.0 * obs[1])).clamp(-1.0, 1.0);
        }
        fn reset(&mut self) {
            self.integral = 0.0;
        }
    }

    fn zero_u() -> rsddpg_controller::Zero {
        rsddpg_controller::Zero
    }

    #[test]
    fn monte_carlo_draws_are_mid_plus_half_u() {
        let p = servo_like(0.01);
        let mc = p.monte_carlo_x0(2027, 200);
        assert_eq!(p.monte_carlo_x0(2027, 20)[..], mc[..20]);
        // Asymmetric ranges: inside [lo, hi), one draw per entry also for
        // a range of width 0 (the next entry's draw does not move).
        let p = servo_like(0.01);
        let wide = TaskProtocol {
            x0_range: vec![[-1.0, 1.0], [-3.0, 5.0], [-1.0, 1.0]],
            ..servo_like(0.01)
        };
        let (a, b) = (p.monte_carlo_x0(7, 500), wide.monte_carlo_x0(7, 500));
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x[1], 0.0);
            assert!((-3.0..5.0).contains(&y[1]), "{y:?}");
            assert_eq!((x[0], x[2]), (y[0], y[2]));
        }
        assert!(b.iter().any(|y| y[1] > 1.0) && b.iter().any(|y| y[1] < -1.0));
        assert_ne!(p.monte_carlo_x0(8, 1), p.monte_carlo_x0(7, 1));
    }

    #[test]
    fn the_plan_is_the_nominal_case_then_the_draws() {
        let p = TaskProtocol {
            params: vec![("a_max".into(), 2.0)],
            ..servo_like(0.01)
        };
        let plan = p.plan(2027, 3);
        assert_eq!(plan.len(), 4);
        assert_eq!(plan[0].label, NOMINAL);
        assert_eq!(plan[0].x0, vec![0.0, 0.0, 1.0]);
        let mc = p.monte_carlo_x0(2027, 3);
        for (i, s) in plan[1..].iter().enumerate() {
            assert_eq!(s.label, format!("mc{i}"));
            assert_eq!(s.x0, mc[i]);
        }
        assert!(plan.iter().all(|s| s.params == p.params));
    }

    #[test]
    fn deadbeat_settles_in_two_steps_and_the_zero_command_never() {
        let (dt, a_max) = (0.1, 1000.0);
        let p = servo_like(dt);
        let mut env = TrackPlant::new(dt, a_max);
        let mut db = Deadbeat { dt, a_max };
        // e0 = 0.5 − (−0.5) = 1: e1 = 1/2 (outside the band 0.02), e2 = 0.
        let (m, tr) =
            run_task_episode(&mut env, &mut db, &p, &spec([0.5, 0.0, -0.5]), true).unwrap();
        let tr = tr.unwrap();
        assert_eq!((tr.t.len(), tr.state.len(), tr.u.len()), (31, 31, 30));
        assert_eq!(tr.state[0], vec![1.0, 0.0]);
        assert!((tr.state[1][0] - 0.5).abs() < 1e-12, "{:?}", tr.state[1]);
        assert_eq!(m.e0, 1.0);
        assert_eq!(m.settling_time, Some(0.2));
        assert!(m.success && m.finite);
        assert!(m.final_error.unwrap() < 1e-12 && m.tracking_error.unwrap() < 1e-12);
        // The command is 0 after the two steps: no effort, no variation.
        assert!(m.u_mean_abs.unwrap() < 1e-12 && m.u_tv.unwrap() < 1e-9);
        // A start inside the floor is settled at t = 0.
        let (m, _) =
            run_task_episode(&mut env, &mut db, &p, &spec([0.004, 0.0, 0.0]), false).unwrap();
        assert_eq!(m.settling_time, Some(0.0));

        // No command: e stays 1, never settles; with v0 = 0.1 the error
        // grows by 0.01 a step and its mean over the states of 1.5–3 s
        // (k = 15 … 30) is 1 + 0.01·22.5.
        let mut z = zero_u();
        let (m, _) = run_task_episode(&mut env, &mut z, &p, &spec([1.0, 0.0, 0.0]), false).unwrap();
        assert_eq!(m.settling_time, None);
        assert!(!m.success);
        assert_eq!(m.tracking_error, Some(1.0));
        assert_eq!(m.final_error, Some(1.0));
        assert_eq!((m.u_mean_abs, m.u_tv), (Some(0.0), Some(0.0)));
        let (m, _) = run_task_episode(&mut env, &mut z, &p, &spec([1.0, 0.1, 0.0]), false).unwrap();
        assert!((m.tracking_error.unwrap() - 1.225).abs() < 1e-12, "{m:?}");
        assert!((m.final_error.unwrap() - 1.3).abs() < 1e-12);
    }

    #[test]
    fn success_needs_settling_within_the_success_time() {
        // Deadbeat with a small a_max saturates: it settles later than
        // 0.2 s; success flips at the protocol's success time.
        let (dt, a_max) = (0.1, 20.0);
        let mut env = TrackPlant::new(dt, a_max);
        let mut db = Deadbeat { dt, a_max };
        let p = servo_like(dt);
        let (m, _) =
            run_task_episode(&mut env, &mut db, &p, &spec([1.0, 0.0, 0.0]), false).unwrap();
        let ts = m.settling_time.unwrap();
        assert!(ts > 0.2 && ts < 3.0, "{ts}");
        for (limit, ok) in [(ts, true), (ts - 0.05, false)] {
            let q = TaskProtocol {
                success_time: limit,
                ..p.clone()
            };
            let (m, _) =
                run_task_episode(&mut env, &mut db, &q, &spec([1.0, 0.0, 0.0]), false).unwrap();
            assert_eq!(m.success, ok, "success time {limit}");
        }
    }

    #[test]
    fn smoothness_over_the_last_half_of_a_short_episode_by_hand() {
        // 3 s of 0.1 s: the window 1.5–3 s holds the commands k = 15 … 29:
        // |u| = 0.25 throughout; TV = |−0.25 − 1| + 14 switches of 0.5 =
        // 8.25 over 1.5 s = 5.5 /s. The task crate's 5–10 s window would
        // hold none.
        let p = servo_like(0.1);
        let mut env = TrackPlant::new(0.1, 1e-6);
        let (m, tr) =
            run_task_episode(&mut env, &mut Script::default(), &p, &spec([0.0; 3]), true).unwrap();
        assert!((m.u_mean_abs.unwrap() - 0.25).abs() < 1e-15);
        assert!((m.u_tv.unwrap() - 5.5).abs() < 1e-12, "{m:?}");
        let tr = tr.unwrap();
        let flat: Vec<[f64; 1]> = tr.u.iter().map(|u| [u[0]]).collect();
        assert_eq!(rsddpg_task::u_mean_abs(&tr.t, &flat), None);
    }

    #[test]
    fn the_smoothness_window_forms_equal_the_task_crates_on_5_to_10_s() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
        let mut s = 11u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for case in 0..20 {
            let len = [1000, 999, 600, 501, 500, 300][case % 6];
            let u: Vec<[f64; 3]> = (0..len).map(|_| [next(), next(), next()]).collect();
            let flat: Vec<f64> = u.iter().flatten().copied().collect();
            let w = [5.0, 10.0];
            let a = (u_mean_abs_in(&t, &flat, 3, w), u_tv_in(&t, &flat, 3, w));
            let b = (rsddpg_task::u_mean_abs(&t, &u), rsddpg_task::u_tv(&t, &u));
            let bits =
                |x: (Option<f64>, Option<f64>)| (x.0.map(f64::to_bits), x.1.map(f64::to_bits));
            assert_eq!(bits(a), bits(b), "case {case} ({len} commands)");
        }
    }

    #[test]
    fn the_metrics_score_the_true_state_not_the_observation() {
        // A sensor bias of 0.3 on the observed error, a plant at rest on
        // its setpoint: settled from t = 0, zero error.
        let p = servo_like(0.01);
        let s = TaskSpec {
            params: vec![("obs_offset".into(), 0.3)],
            ..spec([0.2, 0.0, 0.2])
        };
        let mut env = TrackPlant::default();
        let (m, tr) = run_task_episode(&mut env, &mut zero_u(), &p, &s, true).unwrap();
        let tr = tr.unwrap();
        assert!((tr.obs[0][0] - 0.3).abs() < 1e-15 && tr.state[0][0] == 0.0);
        assert_eq!(m.settling_time, Some(0.0));
        assert_eq!(m.tracking_error, Some(0.0));
    }

    #[test]
    fn a_diverged_run_never_settles() {
        let p = servo_like(0.01);
        let mut env = TrackPlant::default();
        let (m, _) = run_task_episode(
            &mut env,
            &mut zero_u(),
            &p,
            &spec([f64::NAN, 0.0, 0.0]),
            false,
        )
        .unwrap();
        assert!(!m.finite && !m.success);
        assert_eq!(
            (m.settling_time, m.tracking_error, m.final_error),
            (None, None, None)
        );
    }

    fn pid() -> Result<Box<dyn Controller + Send>, EvalError> {
        Ok(Box::new(Pid::default()))
    }

    fn go(threads: usize, workers: usize, p: &TaskProtocol) -> TaskEvaluation {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            evaluate_task(
                p,
                2027,
                40,
                workers,
                &|i| i % 7 == 3,
                || Ok(TrackPlant::new(0.01, 4.0)),
                pid,
            )
            .unwrap()
        })
    }

    #[test]
    fn same_seed_same_bytes_for_any_number_of_threads() {
        let p = servo_like(0.01);
        let dir = tempfile::tempdir().unwrap();
        let bytes = |ev: &TaskEvaluation, name: &str| {
            let csv = dir.path().join(format!("{name}.csv"));
            write_task_runs_csv(&csv, &p, &ev.runs).unwrap();
            let json = dir.path().join(format!("{name}.json"));
            TaskSummary::new("servo-like", "pid", &p, ev)
                .write_json(&json)
                .unwrap();
            (std::fs::read(csv).unwrap(), std::fs::read(json).unwrap())
        };
        let one = go(1, 0, &p);
        let reference = bytes(&one, "one");
        for (threads, workers) in [(2, 0), (4, 0), (4, 3), (3, 1)] {
            let ev = go(threads, workers, &p);
            assert_eq!(ev, one, "{threads} threads, {workers} workers");
            assert_eq!(bytes(&ev, "other"), reference, "{threads} threads");
        }
        // The runs are varied (the check is not trivially of equal runs),
        // the stateful controller was reset per episode (run i equals run
        // i alone on a fresh worker), and only the asked-for traces exist.
        let s = TaskSummary::new("servo-like", "pid", &p, &one);
        let rate = s.success_rate.unwrap();
        assert!(rate > 0.0 && rate < 1.0, "{s:?}");
        assert!(s.settling_time_median < s.settling_time_max, "{s:?}");
        for r in [&one.runs[5], &one.runs[40]] {
            let (m, _) = run_task_episode(
                &mut TrackPlant::new(0.01, 4.0),
                &mut Pid::default(),
                &p,
                &r.spec,
                false,
            )
            .unwrap();
            assert_eq!(m, r.metrics, "run {}", r.index);
        }
        assert!(one
            .runs
            .iter()
            .all(|r| r.trace.is_some() == (r.index % 7 == 3)));
        // Another seed, other runs.
        let other = evaluate_task(
            &p,
            2028,
            2,
            0,
            &|_| false,
            || Ok(TrackPlant::default()),
            pid,
        )
        .unwrap();
        assert_ne!(other.runs[1].spec.x0, one.runs[1].spec.x0);
    }

    fn run_with(ts: Option<f64>, err: Option<f64>, u: f64, index: usize) -> TaskRun {
        TaskRun {
            index,
            spec: TaskSpec {
                label: if index == 0 {
                    NOMINAL.into()
                } else {
                    format!("mc{}", index - 1)
                },
                x0: vec![0.1 * index as f64, 0.0, -0.5],
                params: vec![("a_max".into(), 2.0)],
            },
            metrics: TaskMetrics {
                e0: 1.0,
                settling_time: ts,
                success: ts.is_some_and(|t| t <= 1.0),
                tracking_error: err,
                final_error: err,
                u_mean_abs: Some(u),
                u_tv: Some(2.0 * u),
                finite: true,
                terminated: false,
                steps_run: 300,
            },
            trace: None,
        }
    }

    #[test]
    fn the_summary_by_hand_and_without_the_nominal_case() {
        let p = servo_like(0.01);
        // The nominal run never settles; it is reported, not counted.
        let ev = TaskEvaluation {
            seed: 5,
            runs: vec![
                run_with(None, None, 9.0, 0),
                run_with(Some(0.4), Some(0.001), 0.1, 1),
                run_with(Some(0.2), Some(0.003), 0.2, 2),
                run_with(None, None, 0.3, 3),
                run_with(Some(1.5), Some(0.002), 0.6, 4),
            ],
        };
        let s = TaskSummary::new("servo-like", "pid", &p, &ev);
        assert_eq!((s.runs, s.seed, s.never_settled, s.diverged), (4, 5, 1, 0));
        // Settled within 1 s: 0.4 and 0.2.
        assert_eq!(s.success_rate, Some(0.5));
        // t_s sorted 0.2, 0.4, 1.5, ∞: median (0.4 + 1.5)/2, p95 and max ∞.
        assert!((s.settling_time_median.unwrap() - 0.95).abs() < 1e-15);
        assert_eq!((s.settling_time_p95, s.settling_time_max), (None, None));
        // Tracking errors 0.001, 0.002, 0.003, ∞ (none): median 0.0025.
        assert!((s.tracking_error_median.unwrap() - 0.0025).abs() < 1e-15);
        assert_eq!(s.tracking_error_p95, None);
        assert_eq!(s.u_mean_abs_median, Some(0.25));
        assert!((s.u_mean_abs_mean.unwrap() - 0.3).abs() < 1e-15);
        assert!((s.u_tv_mean.unwrap() - 0.6).abs() < 1e-15);
        assert_eq!(s.nominal, ev.nominal().metrics);
        assert_eq!(s.window, [1.5, 3.0]);

        // JSON: null for the infinite statistics, and it reads back exactly.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s/summary.json");
        s.write_json(&path).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert!(v["settling_time_p95"].is_null() && v["nominal"]["settling_time"].is_null());
        assert_eq!(v["runs"], 4);
        assert_eq!(TaskSummary::read_json(&path).unwrap(), s);
        let mut out = Vec::new();
        print_task_summary(&mut out, &s).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("50.0 %") && text.contains("never"), "{text}");

        // No Monte Carlo runs: no rate.
        let lone = TaskEvaluation {
            seed: 5,
            runs: ev.runs[..1].to_vec(),
        };
        assert_eq!(TaskSummary::new("t", "c", &p, &lone).success_rate, None);
    }

    #[test]
    fn the_runs_csv_names_the_x0_entries_and_leaves_none_empty() {
        let p = servo_like(0.01);
        let runs = vec![
            run_with(None, None, 0.5, 0),
            run_with(Some(0.25), Some(0.001), 0.1, 1),
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.csv");
        write_task_runs_csv(&path, &p, &runs).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            [
                "run,label,p0,v0,r,params,e0,settling_time,success,tracking_error,final_error,u_mean_abs,u_tv,finite",
                "0,nominal,0,0,-0.5,a_max=2,1,,0,,,0.5,1,1",
                "1,mc0,0.1,0,-0.5,a_max=2,1,0.25,1,0.001,0.001,0.1,0.2,1",
            ]
        );
        let unnamed = TaskProtocol {
            x0_names: vec![],
            ..p
        };
        write_task_runs_csv(&path, &unnamed, &runs).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("run,label,x0_0,x0_1,x0_2,params,"),
            "{text}"
        );
    }

    #[test]
    fn a_plant_that_does_not_fit_and_a_plant_error_are_returned() {
        let p = TaskProtocol {
            x0_range: vec![[-1.0, 1.0]; 2],
            nominal: vec![0.0; 2],
            x0_names: vec![],
            ..servo_like(0.01)
        };
        let e = evaluate_task(&p, 0, 2, 1, &|_| false, || Ok(TrackPlant::default()), pid)
            .unwrap_err()
            .to_string();
        assert!(e.contains("takes 3 x0 values, the task has 2"), "{e}");
        let p = TaskProtocol {
            params: vec![("no_such_parameter".into(), 1.0)],
            ..servo_like(0.01)
        };
        let e = evaluate_task(&p, 0, 3, 2, &|_| false, || Ok(TrackPlant::default()), pid)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no_such_parameter"), "{e}");
    }

    #[test]
    fn an_invalid_protocol_says_every_problem_on_its_own_line() {
        let p = TaskProtocol {
            x0_range: vec![[1.0, -1.0], [0.0, f64::NAN], [-1.0, 1.0]],
            nominal: vec![0.0; 2],
            floor: -1.0,
            episode_steps: 0,
            window: [3.0, 1.5],
            ..servo_like(0.01)
        };
        let e = p.validate().unwrap_err().to_string();
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(lines.len(), 6, "{e}");
        assert!(lines[0].contains("nominal x0 has 2 values"), "{e}");
        assert!(lines[1].starts_with("x0 range p0 = [1, -1]"), "{e}");
        assert!(lines[2].starts_with("x0 range v0"), "{e}");
        assert!(servo_like(0.01).validate().is_ok());
    }
}
