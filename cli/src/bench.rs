//! `rsddpg bench train`: gradient updates per second on a filled replay
//! buffer (no environment), the counted FLOPs per update and the achieved
//! GFLOP/s, plus full training steps per second (act, FMU step, store,
//! update) through the FMU. One JSON line per kernel backend.
//!
//! `rsddpg bench eval`: the Monte Carlo evaluation of a controller through
//! the FMU, in lockstep (one batched controller call per step for
//! [`rsddpg_quadrotor::LANES`] plants) and one plant at a time; median wall
//! times over repeats, their ratio, and whether the two gave the same
//! metrics bit for bit. One JSON line.
//!
//! `rsddpg bench quality`: time to quality. Trains like `rsddpg train` (the
//! same arguments) and reports the wall time until the training evaluation
//! first reaches a success rate (default 100 % of the evaluation states),
//! until it first does so with a median settling time at most a target
//! (e.g. the tuned baseline's), and until the evaluation that was finally
//! selected; one JSON line.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Subcommand;
use rsddpg_trainer::bench::{bench_env_steps, bench_updates};
use rsddpg_trainer::{Backend, Config};

/// Arguments of `rsddpg bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// What to benchmark.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Training throughput (updates/s, FLOPs, GFLOP/s, env steps/s)
    Train(TrainArgs),
    /// Monte Carlo evaluation time, lockstep vs one plant at a time
    Eval(EvalArgs),
    /// Time to quality: wall time until the training evaluation meets a
    /// success rate and a median settling time (trains like `train`)
    Quality(QualityArgs),
}

/// Arguments of `rsddpg bench quality`.
#[derive(clap::Args, Debug)]
pub struct QualityArgs {
    /// The success rate of the training evaluation that counts as quality
    #[arg(long, value_name = "FRACTION", default_value_t = 1.0)]
    pub success: f64,
    /// A median settling time (s) the evaluation must also reach, e.g. the
    /// tuned baseline's (`rsddpg evaluate --controller PID.json`)
    #[arg(long, value_name = "SECONDS")]
    pub target_median: Option<f64>,
    /// The training run (as `rsddpg train`)
    #[command(flatten)]
    pub train: crate::train::Args,
}

/// Arguments of `rsddpg bench eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// pd, cascade, zero, or a policy JSON file
    #[arg(long, value_name = "POLICY.json|pd|cascade")]
    pub controller: String,
    /// Monte Carlo runs
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub runs: usize,
    /// Seed of the Monte Carlo draws
    #[arg(long, value_name = "SEED", default_value_t = 2027)]
    pub seed: u64,
    /// Timed repeats of each mode (the median is reported)
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub repeats: usize,
    /// Parallel workers (0: one per core)
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// The .fmu [default: target/fmu/QuadrotorAttitude.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
}

/// Arguments of `rsddpg bench train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Preset whose networks and update are timed
    #[arg(long, value_name = "NAME", default_value = "rs-ddpg")]
    pub preset: String,
    /// Gradient updates to time
    #[arg(long, value_name = "N", default_value_t = 3000)]
    pub updates: usize,
    /// Kernel backend: hand, portable, matrixmultiply, gemm, nalgebra, or
    /// all (one line each; the last three need `--features bench-backends`)
    #[arg(long, value_name = "NAME", default_value = "hand")]
    pub backend: String,
    /// Transitions in the replay buffer
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub fill: usize,
    /// Full training steps through the FMU to time (0: skip)
    #[arg(long, value_name = "N", default_value_t = 3000)]
    pub env_steps: usize,
    /// Override a config key (repeatable)
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The .fmu [default: the task's; target/fmu/QuadrotorAttitude.fmu,
    /// built if missing, for the built-in task]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    /// The task whose training config (its layer over the preset) and
    /// environment are timed
    #[command(flatten)]
    pub task: crate::task::TaskArg,
}

/// Runs `rsddpg bench`.
pub fn run(args: Args) -> Result<()> {
    match args.what {
        What::Train(a) => train(a),
        What::Eval(a) => eval(a),
        What::Quality(a) => quality(a),
    }
}

fn eval(a: EvalArgs) -> Result<()> {
    use rsddpg_quadrotor::{run_all_lanes, ControllerSource, FmuPlant, Scenario, ScenarioOptions};
    if a.runs == 0 || a.repeats == 0 {
        bail!("--runs and --repeats must be at least 1");
    }
    let fmu = crate::fmu_path::open(&crate::fmu_path::resolve(a.fmu.as_deref())?)?;
    let ctrl = ControllerSource::from_spec(&a.controller)?;
    let plan = Scenario::MonteCarlo.plan(&ScenarioOptions {
        runs: Some(a.runs),
        seed: a.seed,
        ..ScenarioOptions::default()
    })?;
    let timed = |lanes: usize| -> Result<(f64, Vec<rsddpg_eval::RunMetrics>)> {
        let t0 = std::time::Instant::now();
        let results = run_all_lanes(
            &plan.specs,
            &plan.episode,
            a.jobs,
            lanes,
            &|_| false,
            || FmuPlant::new(&fmu),
            || Ok(ctrl.build()),
        )?;
        Ok((
            t0.elapsed().as_secs_f64(),
            results.into_iter().map(|r| r.metrics).collect(),
        ))
    };
    let (mut lockstep, mut single) = (Vec::new(), Vec::new());
    let mut identical = true;
    // Interleaved, so a change in the machine's load hits both modes.
    for _ in 0..a.repeats {
        let (tl, ml) = timed(rsddpg_quadrotor::LANES)?;
        let (ts, ms) = timed(1)?;
        identical &= ml == ms;
        lockstep.push(tl);
        single.push(ts);
    }
    let median = |v: &[f64]| rsddpg_task::stats::median(v);
    let (l, s1) = (median(&lockstep), median(&single));
    let line = serde_json::json!({
        "bench": "eval",
        "controller": ctrl.name(),
        "runs": a.runs,
        "jobs": a.jobs,
        "repeats": a.repeats,
        "lanes": rsddpg_quadrotor::LANES,
        "lockstep_median_s": l,
        "single_median_s": s1,
        "speedup": s1 / l,
        "identical_metrics": identical,
    });
    println!("{}", serde_json::to_string(&line)?);
    if !identical {
        bail!("lockstep and one-at-a-time evaluation disagree");
    }
    Ok(())
}

fn train(a: TrainArgs) -> Result<()> {
    let backends: Vec<Backend> = if a.backend == "all" {
        Backend::ALL.to_vec()
    } else {
        match Backend::from_name(&a.backend) {
            Some(b) if b.is_compiled() => vec![b],
            Some(b) => bail!(
                "backend {:?} is not compiled in: build with `--features bench-backends`",
                b.name()
            ),
            None => bail!(
                "unknown backend {:?} (hand, portable, matrixmultiply, gemm, nalgebra, all)",
                a.backend
            ),
        }
    };
    if a.updates == 0 {
        bail!("--updates must be at least 1");
    }
    let mut loaded = crate::task::load(a.task.task.as_deref(), a.fmu.as_deref())?;
    loaded.measure_dead_time();
    let base = Config::resolve_task(
        Some(&a.preset),
        Some(&loaded.config_defaults()),
        None,
        &a.set,
    )?;
    let act_dim = loaded.task.actions.len();
    let mut env = if a.env_steps > 0 {
        Some(loaded.env()?)
    } else {
        None
    };
    for be in backends {
        let cfg = Config {
            backend: be,
            ..base.clone()
        };
        let ub = bench_updates(&cfg, cfg.obs_scale.len(), act_dim, a.updates, a.fill);
        let mut line = serde_json::to_value(&ub)?;
        if let Some(env) = env.as_mut() {
            let sb = bench_env_steps(&cfg, env, a.env_steps)?;
            line["env"] = "fmu".into();
            line["env_steps"] = sb.steps.into();
            line["env_steps_per_s"] = sb.env_steps_per_s.into();
            line["raw_env_steps_per_s"] = sb.raw_env_steps_per_s.into();
        }
        println!("{}", serde_json::to_string(&line)?);
    }
    Ok(())
}

/// A timed training evaluation: (seconds since the start, episode,
/// success, median settling time).
type Timed = (f64, usize, f64, f64);

/// `bench quality`: trains, timing every training evaluation.
fn quality(a: QualityArgs) -> Result<()> {
    if a.train.resume.is_some() {
        bail!("bench quality times a fresh run: no --resume");
    }
    if !(0.0..=1.0).contains(&a.success) {
        bail!("--success {}: a fraction in [0, 1]", a.success);
    }
    let loaded = crate::train::prepare(&a.train)?;
    let cfg = crate::train::resolve_config(&a.train, &loaded)?;
    let dir = tempfile::Builder::new()
        .prefix("rsddpg-quality-")
        .tempdir()?;
    let out = a.train.out.clone().unwrap_or_else(|| dir.path().to_owned());
    let mut env = loaded.env()?;
    let start = std::time::Instant::now();
    let mut evals: Vec<Timed> = Vec::new();
    let mut hook = |p: &rsddpg_trainer::Progress<'_>| {
        if let Some(e) = p.eval {
            let t = start.elapsed().as_secs_f64();
            eprintln!(
                "bench quality: {t:.1} s, episode {}/{}: success {:.0} %, median settling {}",
                p.episode,
                p.episodes,
                100.0 * e.success,
                if e.median_settling_time.is_finite() {
                    format!("{:.2} s", e.median_settling_time)
                } else {
                    "never".into()
                }
            );
            evals.push((t, p.episode, e.success, e.median_settling_time));
        }
    };
    let opts = rsddpg_trainer::TrainOptions {
        stop: None,
        progress: Some(&mut hook),
    };
    let summary = rsddpg_trainer::train(&cfg, &mut env, &out, opts)?;
    let total = start.elapsed().as_secs_f64();
    let first = |f: &dyn Fn(&Timed) -> bool| evals.iter().find(|e| f(e)).copied();
    let reached = first(&|e| e.2 >= a.success);
    let quality =
        first(&|e| e.2 >= a.success && a.target_median.is_none_or(|m| e.3.is_finite() && e.3 <= m));
    let selected = summary
        .best_episode
        .and_then(|b| evals.iter().find(|e| e.1 == b).copied());
    let at = |e: Option<Timed>| {
        e.map(|e| serde_json::json!({"seconds": e.0, "episode": e.1, "success": e.2,
            "median_settling_time": if e.3.is_finite() { serde_json::json!(e.3) } else { serde_json::Value::Null }}))
    };
    println!(
        "{}",
        serde_json::json!({
            "bench": "quality",
            "task": loaded.task.name,
            "preset": cfg.preset.name(),
            "seed": cfg.seed,
            "episodes": cfg.episodes,
            "success_target": a.success,
            "median_target": a.target_median,
            "first_success": at(reached),
            "first_quality": at(quality),
            "selected": at(selected),
            "total_seconds": total,
        })
    );
    Ok(())
}
