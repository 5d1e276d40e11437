//! `rsddpg study run DIR [--jobs N | --index I]`: trains a study's jobs.
//!
//! `--index I` runs exactly job I in this process: it changes into DIR and
//! trains into the relative folder `runs/<variant>/seed<k>`, so the run
//! folder (whose summary.json records its path) has the same bytes
//! whichever machine, runner or study path made it. Under the job's lock:
//! a complete job is skipped, a checkpoint is resumed, anything else starts
//! over ([`super::job`]). This is the entry point of every scheduler: a
//! Slurm array (`--array=0-(N-1)`), a Kubernetes Indexed Job, GNU parallel,
//! the Ray driver in `tools/ray/`.
//!
//! A job of a study with a task (its config's `task`, relative to the
//! study folder) trains on the task's environment ([`crate::task`]: the
//! task file's FMU, or `--fmu`); a job without one on the quadrotor's, as
//! it always has.
//!
//! `--jobs N` (default 1) runs the unfinished jobs N at a time, each as a
//! child `rsddpg study run DIR --index I` process: the same code path as a
//! scheduler's. Ctrl-C stops every job at the end of its episode with a
//! checkpoint; run the same command again to continue.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use rsddpg_trainer::{Progress, TrainOptions};

use super::job::{self, JobRecord, RecordWrite, State};
use super::plan::{Job, Plan};
use crate::fmu_path;

/// Arguments of `rsddpg study run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The study folder (with plan.json).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Jobs side by side (each a child process).
    #[arg(long, value_name = "N", conflicts_with = "index")]
    pub jobs: Option<usize>,
    /// Run exactly job I (0-based, as in plan.json) in this process.
    #[arg(long, value_name = "I")]
    pub index: Option<usize>,
    /// Take over the job's lock even when it looks alive (or is held from
    /// another host). Only when you know its holder is gone.
    #[arg(long)]
    pub force_unlock: bool,
    /// A lock not touched for this long is stale (its holder touches it
    /// after every episode), s.
    #[arg(long, value_name = "SECS", default_value_t = DEFAULT_STALE_AFTER)]
    pub stale_after: f64,
    /// The FMU (default: the study's task's; without a task
    /// target/fmu/QuadrotorAttitude.fmu, built if missing).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    /// Test hook: exit abruptly (as if killed) after this many episodes of
    /// this attempt, leaving the lock and the files as a kill would.
    #[arg(long, value_name = "N", hide = true, requires = "index")]
    pub kill_after_episodes: Option<usize>,
    /// Set by `--jobs` on its children: the config hash job I had when the
    /// runner read the plan. A plan made again since (other jobs at that
    /// index) is refused instead of training another job.
    #[arg(long, value_name = "HASH", hide = true, requires = "index")]
    pub expect_config_hash: Option<String>,
}

static STOP: AtomicBool = AtomicBool::new(false);

/// Default of `--stale-after`: 30 min, far longer than an episode (≈ 1 s)
/// plus an evaluation.
pub const DEFAULT_STALE_AFTER: f64 = 1800.0;

/// What [`run_local`] did.
#[derive(Debug, Default)]
pub struct LocalOutcome {
    /// Jobs that were complete before.
    pub complete: usize,
    /// Jobs run now.
    pub run: usize,
    /// Indices of the jobs that failed (or were held by another runner).
    pub failed: Vec<usize>,
    /// Stopped by Ctrl-C (the running jobs wrote checkpoints).
    pub interrupted: bool,
}

/// Ctrl-C stops the jobs at the end of their episode (a second one aborts).
pub fn install_stop_handler() {
    // A second handler in the same process is refused; the first one is fine.
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            eprintln!("\naborted; the last checkpoint is kept");
            std::process::exit(130);
        }
        eprintln!("\nstopping after the current episode (a checkpoint is written) ...");
    });
}

/// Runs `rsddpg study run`.
pub fn run(args: Args) -> Result<()> {
    let dir = args
        .dir
        .canonicalize()
        .with_context(|| format!("study folder {}", args.dir.display()))?;
    let plan = Plan::load(&dir)?;
    // A task's FMU is the task file's unless --fmu names one.
    let fmu = match (&plan.task, &args.fmu) {
        (Some(_), None) => None,
        (_, explicit) => Some(
            fmu_path::resolve(explicit.as_deref())?
                .canonicalize()
                .context("resolving the FMU path")?,
        ),
    };
    let fmu = fmu.as_deref();
    install_stop_handler();
    match args.index {
        Some(i) => {
            let job = plan.jobs.get(i).with_context(|| {
                format!(
                    "no job {i}: the plan has {} jobs (indices 0..{})",
                    plan.jobs.len(),
                    plan.jobs.len().saturating_sub(1)
                )
            })?;
            if let Some(h) = &args.expect_config_hash {
                if &job.config_hash != h {
                    bail!(
                        "job {i} of {} is now {} seed {} (config {}), not the job this runner \
                         read (config {h}): the study was planned again while it ran; run \
                         `rsddpg study run` again",
                        dir.display(),
                        job.variant,
                        job.seed,
                        job.config_hash
                    );
                }
            }
            let locking = Locking {
                force: args.force_unlock,
                stale_after: args.stale_after,
            };
            run_index(&dir, job, fmu, locking, args.kill_after_episodes)
        }
        None => {
            let locking = Locking {
                force: args.force_unlock,
                stale_after: args.stale_after,
            };
            let o = run_local(&dir, &plan, fmu, args.jobs.unwrap_or(1), locking)?;
            if o.interrupted {
                bail!("interrupted: run the same command again to continue");
            }
            if !o.failed.is_empty() {
                bail!(
                    "jobs {} failed (see their messages above)",
                    o.failed
                        .iter()
                        .map(|i| i.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            Ok(())
        }
    }
}

/// How a job takes its lock.
#[derive(Debug, Clone, Copy)]
pub struct Locking {
    /// Take over any lock (`--force-unlock`).
    pub force: bool,
    /// A lock untouched for this long is stale, s.
    pub stale_after: f64,
}

impl Default for Locking {
    fn default() -> Self {
        Locking {
            force: false,
            stale_after: DEFAULT_STALE_AFTER,
        }
    }
}

/// Runs one job in this process (see the module documentation). `fmu`:
/// the FMU to train on (None: the job's task's).
pub fn run_index(
    dir: &Path,
    job: &Job,
    fmu: Option<&Path>,
    locking: Locking,
    kill_after: Option<usize>,
) -> Result<()> {
    let tag = format!("[job {} {}]", job.index, job.label());
    let cfg = job.config()?;
    std::env::set_current_dir(dir).with_context(|| format!("entering {}", dir.display()))?;
    let run_dir = PathBuf::from(&job.run);
    let lock = job::lock(&run_dir, locking.force, locking.stale_after)
        .with_context(|| format!("job {}", job.index))?;
    let state = job::inspect(&run_dir, &cfg).with_context(|| format!("job {}", job.index))?;
    let from_episode = match &state {
        State::Complete(s) => {
            eprintln!("{tag} complete ({} episodes): skipped", s.episodes);
            return Ok(());
        }
        State::Resumable { episode } => *episode,
        State::Fresh => 0,
    };
    let mut record = JobRecord::load(Path::new("."), &job.variant, job.seed);
    record.begin(from_episode);
    record.save(Path::new("."))?;

    // The environment: the job's task (its path is relative to the study
    // folder, the current directory now; none: the built-in quadrotor task).
    let mut env = crate::task::of_config(&cfg, fmu)?.env()?;
    let start = Instant::now();
    let mut done_here = 0usize;
    let mut hook = |p: &Progress<'_>| {
        done_here += 1;
        lock.touch();
        if let Some(e) = p.eval {
            eprintln!(
                "{tag} episode {}/{}: eval return {:.1}, success {:.0} % ({:.0} s)",
                p.episode,
                p.episodes,
                e.mean_return,
                100.0 * e.success,
                start.elapsed().as_secs_f64()
            );
        }
        if kill_after.is_some_and(|k| done_here >= k) {
            eprintln!("{tag} simulated kill after episode {}", p.episode);
            std::process::exit(137);
        }
    };
    let opts = TrainOptions {
        stop: Some(&STOP),
        progress: Some(&mut hook),
    };
    let result = match state {
        State::Resumable { episode } => {
            eprintln!("{tag} resuming after episode {episode}");
            rsddpg_trainer::resume(&run_dir, &mut env, opts)
        }
        _ => {
            eprintln!(
                "{tag} training {} episodes of {} steps into {}",
                cfg.episodes,
                cfg.episode_steps,
                dir.join(&run_dir).display()
            );
            rsddpg_trainer::train(&cfg, &mut env, &run_dir, opts)
        }
    };
    match result {
        Ok(s) if s.stopped => {
            record.end("stopped");
            record.save(Path::new("."))?;
            bail!(
                "job {} stopped after episode {} (checkpoint written; run it again to continue)",
                job.index,
                s.episodes
            );
        }
        Ok(s) => {
            record.end("completed");
            record.save(Path::new("."))?;
            eprintln!(
                "{tag} done: {} episodes in {:.1} s",
                s.episodes,
                start.elapsed().as_secs_f64()
            );
            Ok(())
        }
        Err(e) => {
            record.end(&format!("failed: {e}"));
            record.save(Path::new("."))?;
            Err(e).with_context(|| format!("job {} ({})", job.index, job.label()))
        }
    }
}

/// Runs the unfinished jobs of `plan`, `jobs` at a time, each as a child
/// `rsddpg study run DIR --index I` (with `--fmu` when `fmu` is given;
/// None: each job's task names its FMU). Refuses to start anything when a
/// job cannot run (a folder whose config differs from the plan, …).
pub fn run_local(
    dir: &Path,
    plan: &Plan,
    fmu: Option<&Path>,
    jobs: usize,
    locking: Locking,
) -> Result<LocalOutcome> {
    if jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    let mut pending = Vec::new();
    let mut complete = 0;
    let mut problems = Vec::new();
    for j in &plan.jobs {
        let cfg = j.config()?;
        match job::inspect(&dir.join(&j.run), &cfg) {
            Ok(State::Complete(_)) => complete += 1,
            Ok(_) => pending.push(j),
            Err(e) => problems.push(format!("job {} ({}): {e:#}", j.index, j.label())),
        }
    }
    if !problems.is_empty() {
        bail!(
            "{} jobs cannot run, nothing was started:\n  {}",
            problems.len(),
            problems.join("\n  ")
        );
    }
    eprintln!(
        "study {}: {} jobs, {complete} complete, {} to run, {} at a time",
        plan.name,
        plan.jobs.len(),
        pending.len(),
        jobs.min(pending.len().max(1))
    );
    let exe = std::env::current_exe().context("locating the rsddpg binary")?;
    let next = AtomicUsize::new(0);
    let failed = Mutex::new(Vec::new());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs.min(pending.len()) {
            s.spawn(|| loop {
                if STOP.load(Ordering::SeqCst) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(j) = pending.get(k) else { break };
                let mut c = Command::new(&exe);
                c.args(["study", "run"])
                    .arg(dir)
                    .arg("--index")
                    .arg(j.index.to_string())
                    .arg("--expect-config-hash")
                    .arg(&j.config_hash);
                if let Some(f) = fmu {
                    c.arg("--fmu").arg(f);
                }
                if locking.force {
                    c.arg("--force-unlock");
                }
                c.arg("--stale-after").arg(locking.stale_after.to_string());
                let ok = c.status().map(|st| st.success()).unwrap_or(false);
                if !ok {
                    if let Ok(mut f) = failed.lock() {
                        f.push(j.index);
                    }
                }
            });
        }
    });
    let mut failed = failed.into_inner().unwrap_or_default();
    failed.sort_unstable();
    eprintln!(
        "study {}: {} jobs run in {:.1} s, {} failed",
        plan.name,
        pending.len(),
        start.elapsed().as_secs_f64(),
        failed.len()
    );
    Ok(LocalOutcome {
        complete,
        run: pending.len(),
        failed,
        interrupted: STOP.load(Ordering::SeqCst),
    })
}
