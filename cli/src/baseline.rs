//! `rsddpg baseline`: a classical baseline for any task, tuned
//! automatically (issue #26). The law is [`PidLaw`]: per command a gain on
//! every observation (errors: P, rates: D) and on the integral of every
//! tracked error (I, with its band and conditional-integration
//! anti-windup), saturated. The gains are found by the cross-entropy
//! method on the task's own distribution: `--episodes` starts drawn like
//! the Monte Carlo evaluation's (initial states and setpoints) on plants
//! drawn from the task's `randomize`, the same draws for every candidate
//! (common random numbers), from `--seed` alone (never the evaluation's
//! draws). A candidate's cost is the mean over its episodes of
//!
//! ```text
//! settled at t_s:            t_s / T
//! never settled:             1 + min(tracking error / (100·floor), 1)
//! ended by a bound at step k: 2 + (1 − k / steps)
//! plus 0.01 · TV(u) [1/s] over the steady-state window
//! ```
//!
//! (T the episode), so it rewards settling fast, then settling at all, then
//! surviving, and a still command once settled. The best candidate seen is
//! written as a baseline file every command takes as `--controller`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rsddpg_controller::io::IoIntegral;
use rsddpg_controller::pid::{PidFile, PidLaw, PID_FORMAT};
use rsddpg_eval::parallel::par_blocks;
use rsddpg_eval::task::{run_task_episode, TaskMetrics};
use rsddpg_eval::EvalError;
use rsddpg_task::taskfile::Integral;

use crate::task;

/// The search's default budget: episodes per candidate, candidates per
/// iteration, iterations.
pub const EPISODES: usize = 16;
/// See [`EPISODES`].
pub const POPULATION: usize = 24;
/// See [`EPISODES`].
pub const ITERATIONS: usize = 12;

/// Arguments of `rsddpg baseline`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub task: task::TaskArg,
    /// The FMU (default: the task's).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    /// Seed of the tuning draws and of the search.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episodes each candidate is scored on.
    #[arg(long, default_value_t = EPISODES)]
    pub episodes: usize,
    /// Candidates per iteration.
    #[arg(long, default_value_t = POPULATION)]
    pub population: usize,
    /// Iterations of the search.
    #[arg(long, default_value_t = ITERATIONS)]
    pub iterations: usize,
    /// Parallel plants (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// The baseline file to write [default: results/baselines/<task>.json].
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// The seed offset of the tuning draws (apart from training's and the
/// evaluation's).
const TUNE_DRAW_SEED: u64 = 1 << 41;

/// The cost of one run (module docs).
pub fn run_cost(m: &TaskMetrics, episode_time: f64, steps: usize, floor: f64) -> f64 {
    let base = if m.terminated {
        2.0 + (1.0 - m.steps_run as f64 / steps as f64)
    } else {
        match m.settling_time {
            Some(ts) => ts / episode_time,
            None => {
                1.0 + m
                    .tracking_error
                    .map_or(1.0, |e| (e / (100.0 * floor)).min(1.0))
            }
        }
    };
    base + 0.01 * m.u_tv.unwrap_or(0.0)
}

impl Args {
    /// `rsddpg baseline --task TASK [--fmu FMU] --out OUT` with the
    /// default search.
    pub fn defaults(task: task::TaskArg, fmu: Option<PathBuf>, out: PathBuf) -> Args {
        Args {
            task,
            fmu,
            seed: 0,
            episodes: EPISODES,
            population: POPULATION,
            iterations: ITERATIONS,
            jobs: 0,
            out: Some(out),
        }
    }
}

/// The most gains the search tunes well.
pub const MAX_GAINS: usize = 24;

/// The law's integrals: the task observation's when it has them (the
/// law is then stateless, a residual policy's base), else its own with
/// the task's defaults (None here).
fn own_integral(t: &rsddpg_task::Task) -> Option<IoIntegral> {
    if t.io().integral.is_some() {
        return None;
    }
    rsddpg_task::Task {
        integral: Integral::Switch(true),
        ..t.clone()
    }
    .io()
    .integral
}

/// The law's shape: (commands, observations, integrals).
fn gain_shape(t: &rsddpg_task::Task) -> (usize, usize, usize) {
    let n_int = own_integral(t)
        .or(t.io().integral)
        .map_or(0, |i| i.inputs.len());
    (t.actions.len(), t.observations.len(), n_int)
}

/// Why the search cannot tune a baseline for the task (more than
/// [`MAX_GAINS`] gains: one per command and observation or integral),
/// None when it can.
pub fn untunable(t: &rsddpg_task::Task) -> Option<String> {
    let (k, n, n_int) = gain_shape(t);
    let n_gains = k * (n + n_int);
    (n_gains > MAX_GAINS).then(|| {
        format!(
            "task {}: {n_gains} gains ({k} commands × ({n} observations + {n_int} integrals)) is more than the search tunes well ({MAX_GAINS})",
            t.name
        )
    })
}

/// Runs `rsddpg baseline`.
pub fn run(args: Args) -> Result<()> {
    if args.episodes == 0 || args.population < 4 || args.iterations == 0 {
        bail!("--episodes ≥ 1, --population ≥ 4 and --iterations ≥ 1");
    }
    let loaded = task::load(args.task.task.as_deref(), args.fmu.as_deref())?;
    let t = &loaded.task;
    if let Some(why) = untunable(t) {
        bail!("{why}");
    }
    let (io, integral) = (t.io(), own_integral(t));
    let (k, n, n_int) = gain_shape(t);
    let n_gains = k * (n + n_int);
    let template = PidFile {
        format: PID_FORMAT.into(),
        io,
        obs_scale: t.observations.iter().map(|o| o.scale).collect(),
        gain: vec![vec![0.0; n]; k],
        integral,
        integral_gain: if n_int > 0 {
            vec![vec![0.0; n_int]; k]
        } else {
            Vec::new()
        },
        meta: Default::default(),
    };
    let protocol = loaded.protocol(Vec::new());
    // The Monte Carlo runs of the plan (not its nominal case).
    let (mut plan, randomized) = crate::evaluate::task_plan(
        &loaded,
        &protocol,
        TUNE_DRAW_SEED + args.seed,
        args.episodes,
        !t.randomize.is_empty(),
    )?;
    let specs = plan.split_off(1);
    let steps = protocol.episode_steps;
    let cost_of = |m: &TaskMetrics| run_cost(m, t.episode_time, steps, protocol.floor);

    eprintln!(
        "tuning a PID baseline for {} ({n_gains} gains; {} episodes per candidate{}; {} × {} candidates)",
        t.name,
        args.episodes,
        if randomized.is_empty() {
            String::new()
        } else {
            format!(", plants drawn: {}", randomized.join(", "))
        },
        args.iterations,
        args.population
    );
    let start = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let unit = Normal::new(0.0, 1.0).expect("σ 1");
    let mut mean = vec![0.0; n_gains];
    let mut std = vec![3.0; n_gains];
    let mut best: (f64, Vec<f64>) = (f64::INFINITY, mean.clone());
    let n_elite = (args.population / 5).max(2);
    for it in 0..args.iterations {
        // The current mean is always a candidate (and the best so far).
        let mut cands = vec![mean.clone(), best.1.clone()];
        while cands.len() < args.population {
            cands.push(
                mean.iter()
                    .zip(&std)
                    .map(|(m, s)| m + s * unit.sample(&mut rng))
                    .collect(),
            );
        }
        let e = args.episodes;
        let costs: Vec<f64> = par_blocks(
            cands.len() * e,
            loaded.workers(args.jobs),
            e,
            || {
                let env = loaded
                    .env()
                    .map_err(|err| EvalError::Invalid(format!("{err:#}")))?;
                let law = PidLaw::new(template.clone())
                    .map_err(|err| EvalError::Invalid(err.to_string()))?;
                Ok((env, law))
            },
            |(env, law), range| {
                range
                    .map(|i| {
                        law.set_gains(&cands[i / e]);
                        let (m, _) = run_task_episode(env, law, &protocol, &specs[i % e], false)?;
                        Ok(cost_of(&m))
                    })
                    .collect()
            },
        )
        .with_context(|| format!("tuning on task {}", t.name))?;
        let mut scored: Vec<(f64, usize)> = costs
            .chunks(e)
            .map(|c| c.iter().sum::<f64>() / e as f64)
            .zip(0..)
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        if scored[0].0 < best.0 {
            best = (scored[0].0, cands[scored[0].1].clone());
        }
        let elite: Vec<&Vec<f64>> = scored[..n_elite].iter().map(|(_, i)| &cands[*i]).collect();
        for g in 0..n_gains {
            let m = elite.iter().map(|c| c[g]).sum::<f64>() / n_elite as f64;
            let v = elite.iter().map(|c| (c[g] - m).powi(2)).sum::<f64>() / n_elite as f64;
            mean[g] = 0.3 * mean[g] + 0.7 * m;
            std[g] = (0.3 * std[g] + 0.7 * v.sqrt()).max(0.02 * m.abs() + 0.01);
        }
        eprintln!(
            "  iteration {}/{}: best cost {:.4} (this iteration {:.4}, median {:.4}) {:.0} s",
            it + 1,
            args.iterations,
            best.0,
            scored[0].0,
            scored[scored.len() / 2].0,
            start.elapsed().as_secs_f64()
        );
    }
    let mut law = PidLaw::new(template)?;
    law.set_gains(&best.1);
    let mut file = law.file().clone();
    let meta = &mut file.meta;
    meta.insert("name".into(), "pid".into());
    meta.insert("task".into(), t.name.clone().into());
    meta.insert("seed".into(), args.seed.into());
    meta.insert("episodes".into(), args.episodes.into());
    meta.insert("population".into(), args.population.into());
    meta.insert("iterations".into(), args.iterations.into());
    meta.insert("cost".into(), best.0.into());
    meta.insert("randomized".into(), randomized.clone().into());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| rsddpg_task::taskfile::default_baseline_file(&t.name));
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let text = serde_json::to_string_pretty(&file)? + "\n";
    std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "wrote {} (cost {:.4}, {:.0} s); evaluate it with: rsddpg evaluate --task {} --controller {}",
        out.display(),
        best.0,
        start.elapsed().as_secs_f64(),
        loaded
            .file
            .as_ref()
            .map_or("…".into(), |f| f.display().to_string()),
        out.display()
    );
    Ok(())
}
