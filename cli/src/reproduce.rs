//! `rsddpg reproduce`: the whole study into one results folder.
//!
//! 1. **Train** every selected preset × seed into `OUT/runs/<preset>/seed<k>/`,
//!    `--jobs` runs side by side (one FMU instance each). A run with a
//!    complete `summary.json` is skipped (whatever `--episodes` says), one
//!    with a checkpoint is resumed, one with only a `policy.json` is taken
//!    as it is; so an interrupted reproduce continues where it stopped.
//!    `--skip-train` skips this step.
//! 2. **Evaluate** every run's selected policy and the pd and cascade
//!    baselines on every scenario, select the best rs-ddpg policy, draw the
//!    figures, run the inertia sweeps ([`rsddpg_eval::pipeline`]).
//! 3. **Report**: `OUT/REPORT.md`, generated, with the command and the git
//!    revision.
//!
//! Ctrl-C stops the training runs at the end of their current episode (with
//! a checkpoint), then exits; run the same command again to continue.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Result};
use rsddpg_eval::pipeline::{evaluate_results, PipelineOptions};
use rsddpg_eval::report::{write_report, ReportMeta, RUNS_DIR};
use rsddpg_eval::sweep::SweepOptions;
use rsddpg_harness::{EnvSpec, Fmu, FmuEnv};
use rsddpg_trainer::train::files;
use rsddpg_trainer::{resume, train, Config, Preset, Progress, RunSummary, TrainOptions};

use crate::fmu_path;
use crate::sweep::parse_list;

/// Arguments of `rsddpg reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Seeds per preset (seeds 0 … N−1).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Training episodes per run.
    #[arg(long, default_value_t = 300)]
    pub episodes: usize,
    /// Training runs side by side.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Presets to train, comma-separated (default: all seven).
    #[arg(long, value_name = "LIST")]
    pub presets: Option<String>,
    /// Trainer config override for every run, KEY=VALUE (repeatable; as
    /// `rsddpg train --set`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The results folder.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
    /// Do not train: evaluate the runs already in OUT/runs and rewrite the
    /// figures and the report.
    #[arg(long)]
    pub skip_train: bool,
    /// Monte Carlo runs per policy.
    #[arg(long, default_value_t = 1000)]
    pub mc_runs: usize,
    /// Seed of the evaluation scenarios' draws.
    #[arg(long, default_value_t = 0)]
    pub eval_seed: u64,
    /// Monte Carlo runs per inertia-sweep point (0: no sweep).
    #[arg(long, default_value_t = 100)]
    pub sweep_runs: usize,
    /// Sweep scales of Ixx = Iyy.
    #[arg(long, value_name = "LIST", default_value = "0.5,1,1.5,2,2.5,3")]
    pub ixx_iyy_scales: String,
    /// Sweep scales of Izz.
    #[arg(long, value_name = "LIST", default_value = "0.5,1,1.5,2,2.5,3")]
    pub izz_scales: String,
    /// The FMU (default: target/fmu/QuadrotorAttitude.fmu, built if missing).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
}

/// What happened to one training run.
#[derive(Debug)]
enum Outcome {
    Skipped,
    Trained,
    Stopped,
    Failed(String),
}

struct Job {
    preset: String,
    seed: u64,
    dir: PathBuf,
}

fn presets(list: Option<&str>) -> Result<Vec<String>> {
    match list {
        None => Ok(Preset::ALL.iter().map(|p| p.name().to_owned()).collect()),
        Some(s) => s
            .split(',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|p| Ok(Preset::from_name(p)?.name().to_owned()))
            .collect(),
    }
}

/// Whether the run in `dir` finished (a summary that was not a stop).
fn finished(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join(files::SUMMARY))
        .ok()
        .and_then(|t| serde_json::from_str::<RunSummary>(&t).ok())
        .is_some_and(|s| !s.stopped)
}

fn train_one(job: &Job, args: &Args, fmu: &Fmu, stop: &AtomicBool, log: &Mutex<()>) -> Outcome {
    let tag = format!("{} seed{}", job.preset, job.seed);
    let say = |msg: &str| {
        let _g = log.lock();
        eprintln!("[{tag}] {msg}");
    };
    if finished(&job.dir) {
        say("already trained: skipped");
        return Outcome::Skipped;
    }
    if job.dir.join(files::POLICY).is_file() && !job.dir.join(files::CHECKPOINT).is_file() {
        // A policy without a checkpoint cannot be resumed, and training anew
        // would overwrite it: take it as it is.
        say("has a policy.json but no checkpoint: taken as it is");
        return Outcome::Skipped;
    }
    let mut env = match FmuEnv::new(fmu, EnvSpec::quadrotor()) {
        Ok(e) => e,
        Err(e) => return Outcome::Failed(format!("instantiating the FMU: {e}")),
    };
    let start = Instant::now();
    let mut hook = |p: &Progress<'_>| {
        if let Some(e) = p.eval {
            let best = p.best.map_or(String::new(), |(ep, b)| {
                format!(", best {:.1} after episode {ep}", b.mean_return)
            });
            say(&format!(
                "episode {}/{}: eval return {:.1}, success {:.0} %, median t_s {}{best} ({:.0} s)",
                p.episode,
                p.episodes,
                e.mean_return,
                100.0 * e.success,
                if e.median_settling_time.is_finite() {
                    format!("{:.2} s", e.median_settling_time)
                } else {
                    "never".into()
                },
                start.elapsed().as_secs_f64()
            ));
        }
    };
    let opts = TrainOptions {
        stop: Some(stop),
        progress: Some(&mut hook),
    };
    let result = if job.dir.join(files::CHECKPOINT).is_file() {
        say("resuming from its checkpoint");
        resume(&job.dir, &mut env, opts)
    } else {
        let mut sets = vec![
            format!("episodes={}", args.episodes),
            format!("seed={}", job.seed),
        ];
        sets.extend(args.set.iter().cloned());
        match Config::resolve(Some(&job.preset), None, &sets) {
            Ok(cfg) => {
                say(&format!("training {} episodes", cfg.episodes));
                train(&cfg, &mut env, &job.dir, opts)
            }
            Err(e) => return Outcome::Failed(e.to_string()),
        }
    };
    match result {
        Ok(s) if s.stopped => {
            say("stopped (checkpoint written; run again to continue)");
            Outcome::Stopped
        }
        Ok(s) => {
            say(&format!(
                "done: {} episodes, best eval return {} ({:.0} s)",
                s.episodes,
                s.best_eval
                    .as_ref()
                    .map_or("—".into(), |e| format!("{:.1}", e.mean_return)),
                start.elapsed().as_secs_f64()
            ));
            Outcome::Trained
        }
        Err(e) => {
            say(&format!("FAILED: {e}"));
            Outcome::Failed(e.to_string())
        }
    }
}

fn git(args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// Runs `rsddpg reproduce`.
pub fn run(args: Args) -> Result<()> {
    let command = std::iter::once("rsddpg".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    // The revision and whether the tracked sources (outside the results
    // folder) differ from it, taken before anything is written.
    let exclude = format!(":(exclude){}", args.out.display());
    let dirty = git(&[
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        ".",
        &exclude,
    ])
    .or_else(|| git(&["status", "--porcelain", "--untracked-files=no"]))
    .map(|s| !s.is_empty());
    let revision = git(&["rev-parse", "HEAD"]);
    let presets = presets(args.presets.as_deref())?;
    if args.jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    let path = fmu_path::resolve(args.fmu.as_deref())?;
    let fmu = fmu_path::open(&path)?;
    let mut notes = Vec::new();

    // 1. Training.
    if args.skip_train {
        notes.push("Training skipped (`--skip-train`): the runs found under `runs/` were evaluated as they are.".into());
    } else {
        let out = &args.out;
        // Seed-major order: a reproduce stopped part-way has every preset at
        // the same number of seeds.
        let jobs: Vec<Job> = (0..args.seeds)
            .flat_map(|seed| {
                presets.iter().map(move |p| Job {
                    preset: p.clone(),
                    seed,
                    dir: out.join(RUNS_DIR).join(p).join(format!("seed{seed}")),
                })
            })
            .collect();
        eprintln!(
            "reproduce: {} training runs ({} presets × {} seeds, {} episodes), {} at a time",
            jobs.len(),
            presets.len(),
            args.seeds,
            args.episodes,
            args.jobs
        );
        static STOP: AtomicBool = AtomicBool::new(false);
        if ctrlc::set_handler(|| {
            eprintln!("\nstopping after the current episodes (checkpoints are written) ...");
            STOP.store(true, Ordering::SeqCst);
        })
        .is_err()
        {
            eprintln!(
                "warning: no Ctrl-C handler; an interrupted run resumes from its last checkpoint"
            );
        }
        let next = AtomicUsize::new(0);
        let log = Mutex::new(());
        let outcomes: Mutex<Vec<(usize, Outcome)>> = Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..args.jobs.min(jobs.len()) {
                s.spawn(|| loop {
                    if STOP.load(Ordering::SeqCst) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = jobs.get(i) else { break };
                    let o = train_one(job, &args, &fmu, &STOP, &log);
                    if let Ok(mut v) = outcomes.lock() {
                        v.push((i, o));
                    }
                });
            }
        });
        let mut outcomes = outcomes.into_inner().unwrap_or_default();
        outcomes.sort_by_key(|(i, _)| *i);
        let count = |f: fn(&Outcome) -> bool| outcomes.iter().filter(|(_, o)| f(o)).count();
        let (trained, skipped, stopped) = (
            count(|o| matches!(o, Outcome::Trained)),
            count(|o| matches!(o, Outcome::Skipped)),
            count(|o| matches!(o, Outcome::Stopped)),
        );
        eprintln!("training: {trained} trained, {skipped} already done, {stopped} stopped");
        for (i, o) in &outcomes {
            if let Outcome::Failed(e) = o {
                let j = &jobs[*i];
                eprintln!("training FAILED: {} seed{}: {e}", j.preset, j.seed);
                notes.push(format!("Training of `{}` seed{} failed: {e} (its last selected policy, if any, is evaluated).", j.preset, j.seed));
            }
        }
        if STOP.load(Ordering::SeqCst) {
            bail!("interrupted: run the same command again to continue the training runs");
        }
    }

    // 2. Evaluation, figures, sweeps.
    let sweep = (args.sweep_runs > 0)
        .then(|| -> Result<SweepOptions> {
            Ok(SweepOptions {
                ixx_iyy_scales: parse_list(&args.ixx_iyy_scales)?,
                izz_scales: parse_list(&args.izz_scales)?,
                runs: args.sweep_runs,
                seed: args.eval_seed,
                overrides: Vec::new(),
            })
        })
        .transpose()?;
    let opts = PipelineOptions {
        mc_runs: args.mc_runs,
        seed: args.eval_seed,
        workers: 0,
        sweep,
    };
    let start = Instant::now();
    let idx = evaluate_results(&args.out, &fmu, &opts, &mut |m| eprintln!("reproduce: {m}"))?;
    eprintln!(
        "reproduce: evaluation done in {:.0} s",
        start.elapsed().as_secs_f64()
    );
    let wanted: Vec<&String> = presets
        .iter()
        .filter(|p| idx.preset(p).is_empty())
        .collect();
    if !wanted.is_empty() {
        notes.push(format!(
            "No runs found for: {}.",
            wanted
                .iter()
                .map(|p| format!("`{p}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }

    // 3. Report.
    let meta = ReportMeta {
        command,
        git_revision: revision.unwrap_or_else(|| "unknown (not a git checkout)".into()),
        git_dirty: dirty.unwrap_or(false),
        notes,
    };
    let report = write_report(&args.out, &meta)?;
    eprintln!("reproduce: wrote {}", report.display());
    Ok(())
}
