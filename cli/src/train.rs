//! `rsddpg train`: trains a preset through the QuadrotorAttitude FMU into a
//! run folder (config.json, curve.csv, policy.json, final_policy.json,
//! checkpoint.bin, summary.json), with a progress bar, Ctrl-C handling
//! (stop after the episode, with a checkpoint) and `--resume`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rsddpg_trainer::train::files;
use rsddpg_trainer::{Config, Progress, RunSummary, TrainOptions};

use crate::task;

/// Arguments of `rsddpg train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Preset: rs-ddpg, ddpg, td3, rs-ddpg-no-delay, rs-ddpg-no-exp,
    /// rs-ddpg-no-curriculum, td3-exp [default: the config file's, else rs-ddpg]
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Seed [default: 0]
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Training episodes [default: the task's (600 for the built-in
    /// quadrotor task; a task file's "config" may set it), else 300]
    #[arg(long, value_name = "N")]
    pub episodes: Option<usize>,
    /// A JSON file of config keys, applied over the preset
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Train a residual policy on this tuned baseline (`rsddpg baseline`,
    /// on a task with its integral on): the command is clip(pid(obs) + a).
    /// The actor starts at zero and is evaluated before the first episode,
    /// so the first evaluation is the baseline's and the best-model
    /// selection keeps only what beats it, on the training evaluation and
    /// again, at the end, on 100 fresh states (the 5 best and the baseline).
    /// The file is copied into the run's config and policy (the same as
    /// --set base_law={"pid": …} --set actor_out_init=0 --set
    /// eval_at_start=true, and eval_randomize=true on a task that draws
    /// its plant; the confirmation is the trainer's default). A task with
    /// its integral on trains a residual on its own tuned baseline by
    /// default (docs/tasks.md)
    #[arg(long, value_name = "PID.json")]
    pub residual: Option<PathBuf>,
    /// Train the pure policy on a task that trains a residual by default
    /// (a task with its integral on: docs/tasks.md)
    #[arg(long, conflicts_with = "residual")]
    pub no_residual: bool,
    /// Override one config key (repeatable; applied after --config, before
    /// --seed/--episodes), e.g. --set episode_steps=300 --set grad_clip=null
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Fix an FMU parameter for every training episode (repeatable), e.g.
    /// --fmu-set Ixx=0.015 --fmu-set disturbance_mode=1: the same as
    /// --set fmu_set.NAME=VALUE. Per-episode draws: --set
    /// 'randomize.Ixx={"scale":[0.5,1.5]}'; the evaluation's own overrides:
    /// --set eval_fmu_set.NAME=VALUE
    #[arg(long = "fmu-set", value_name = "NAME=VALUE")]
    pub fmu_set: Vec<String>,
    /// Run folder [default: a fresh results/runs/<preset>-s<seed>-<n>]
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue the run in DIR from its last checkpoint
    #[arg(long, value_name = "DIR", conflicts_with_all = ["preset", "seed", "episodes", "config", "set", "fmu_set", "out", "task"])]
    pub resume: Option<PathBuf>,
    /// The .fmu to train on [default: the task's; for the built-in task
    /// target/fmu/QuadrotorAttitude.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    #[command(flatten)]
    pub task: task::TaskArg,
}

static STOP: AtomicBool = AtomicBool::new(false);
static INTERRUPTS: AtomicUsize = AtomicUsize::new(0);

/// Loads the task of a new run with its residual: `--residual`'s
/// baseline, none with `--no-residual`, else the task's
/// ([`task::Loaded::residual`]), tuned first (`rsddpg baseline`'s
/// defaults, written where the task looks for it) when it does not exist.
pub fn prepare(args: &Args) -> Result<task::Loaded> {
    let load = || task::load(args.task.task.as_deref(), args.fmu.as_deref());
    let mut loaded = load()?;
    if args.no_residual {
        loaded.without_residual();
    } else if let Some(r) = &args.residual {
        loaded.set_residual(r)?;
    } else if let Some(b) = loaded.missing_baseline().map(Path::to_owned) {
        if let Some(why) = crate::baseline::untunable(&loaded.task) {
            eprintln!("{why}: no baseline to start from, training the pure policy");
            loaded.without_residual();
            return Ok(loaded);
        }
        eprintln!(
            "task {} trains a residual on its tuned baseline, and {} does not exist yet: tuning it first (rsddpg baseline; --no-residual trains the pure policy)",
            loaded.task.name,
            b.display()
        );
        crate::baseline::run(crate::baseline::Args::defaults(
            args.task.clone(),
            args.fmu.clone(),
            b,
        ))?;
        loaded = load()?;
        anyhow::ensure!(loaded.base.is_some(), "the tuned baseline was not written");
    }
    loaded.measure_dead_time();
    if let Some(d) = loaded.dead_time.filter(|&d| d > 0) {
        eprintln!(
            "note: {} shows a change of its commands only after {d} steps (an input dead time): \
             the policy observes its last {d} commands (action_history {d}; the task's config may set it)",
            loaded.fmu.model_description().model_name
        );
    }
    Ok(loaded)
}

/// Resolves the config of a new run from the arguments and the task.
pub fn resolve_config(args: &Args, task: &task::Loaded) -> Result<Config> {
    let file = match &args.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Some(
                serde_json::from_str::<serde_json::Value>(&text)
                    .with_context(|| format!("parsing {}", p.display()))?,
            )
        }
        None => None,
    };
    // The residual (the task's, or --residual's) is in the task's layer
    // (`prepare`), so --set may still change what it implies.
    let mut sets = args.set.clone();
    for s in &args.fmu_set {
        let (name, value) = s
            .split_once('=')
            .with_context(|| format!("--fmu-set {s:?}: expected NAME=VALUE"))?;
        sets.push(format!("fmu_set.{}={}", name.trim(), value.trim()));
    }
    if let Some(s) = args.seed {
        sets.push(format!("seed={s}"));
    }
    if let Some(e) = args.episodes {
        sets.push(format!("episodes={e}"));
    }
    Ok(Config::resolve_task(
        args.preset.as_deref(),
        Some(&task.config_defaults()),
        file.as_ref(),
        &sets,
    )?)
}

/// The config value of `base_law` for a tuned baseline file: `{"pid":
/// FILE}` (checked as a baseline file first).
pub fn residual_base(path: &Path) -> Result<serde_json::Value> {
    base_law_of(&rsddpg_controller::PidLaw::load(path)?)
}

/// The config value of `base_law` for a tuned baseline: `{"pid": FILE}`.
pub fn base_law_of(law: &rsddpg_controller::PidLaw) -> Result<serde_json::Value> {
    Ok(serde_json::json!({ "pid": serde_json::to_value(law.file())? }))
}

/// `results/runs/<preset>-s<seed>-<n>` for the smallest unused n ≥ 1.
fn fresh_dir(cfg: &Config) -> PathBuf {
    let base = Path::new("results").join("runs");
    (1..)
        .map(|n| base.join(format!("{}-s{}-{n}", cfg.preset, cfg.seed)))
        .find(|p| !p.exists())
        .unwrap_or_else(|| base.join(format!("{}-s{}", cfg.preset, cfg.seed)))
}

/// Runs `rsddpg train`.
pub fn run(args: Args) -> Result<()> {
    let (cfg, out, loaded) = match &args.resume {
        Some(dir) => {
            if !dir.is_dir() {
                anyhow::bail!("--resume {}: no such run folder", dir.display());
            }
            let cfg = rsddpg_trainer::run_config(dir)
                .with_context(|| format!("--resume {}", dir.display()))?;
            let loaded = task::of_config(&cfg, args.fmu.as_deref())?;
            (cfg, dir.clone(), loaded)
        }
        None => {
            let loaded = prepare(&args)?;
            let cfg = resolve_config(&args, &loaded)?;
            let out = args.out.clone().unwrap_or_else(|| fresh_dir(&cfg));
            (cfg, out, loaded)
        }
    };
    let mut env = loaded.env()?;
    ctrlc::set_handler(|| {
        if INTERRUPTS.fetch_add(1, Ordering::SeqCst) == 0 {
            STOP.store(true, Ordering::SeqCst);
            eprintln!("\ninterrupt: stopping after this episode with a checkpoint (Ctrl-C again to abort now)");
        } else {
            eprintln!("\naborted; the last checkpoint is kept");
            std::process::exit(130);
        }
    })
    .context("installing the Ctrl-C handler")?;

    eprintln!(
        "training {} (seed {}, {} episodes of {} steps) into {}",
        cfg.preset,
        cfg.seed,
        cfg.episodes,
        cfg.episode_steps,
        out.display()
    );
    let mut reporter = Reporter::new(&cfg);
    let mut hook = |p: &Progress<'_>| reporter.update(p);
    let opts = TrainOptions {
        stop: Some(&STOP),
        progress: Some(&mut hook),
    };
    let summary = match &args.resume {
        Some(dir) if dir.join(files::CHECKPOINT).is_file() => {
            rsddpg_trainer::resume(dir, &mut env, opts)
        }
        Some(dir) => {
            // Killed before its first checkpoint: nothing was learned yet.
            eprintln!(
                "{} has no checkpoint yet (stopped before its first evaluation): starting the run over from its config.json",
                dir.display()
            );
            rsddpg_trainer::train(&cfg, &mut env, dir, opts)
        }
        None => rsddpg_trainer::train(&cfg, &mut env, &out, opts),
    };
    reporter.finish();
    let summary = summary.with_context(|| format!("training into {}", out.display()))?;
    print_summary(&summary);
    Ok(())
}

fn print_summary(s: &RunSummary) {
    let dir = s.out_dir.display();
    match (&s.best_eval, s.best_episode) {
        (Some(b), Some(ep)) => eprintln!(
            "best evaluation: return {:.1} at episode {ep}, success {:.0} %, median settling {} -> {dir}/policy.json",
            b.mean_return,
            100.0 * b.success,
            fmt_time(b.median_settling_time)
        ),
        _ => eprintln!("no evaluation yet"),
    }
    if s.stopped {
        eprintln!(
            "stopped after episode {}; continue with `rsddpg train --resume {dir}`",
            s.episodes
        );
    } else {
        eprintln!(
            "done: {} episodes, {} steps, {} updates; curve in {dir}/curve.csv",
            s.episodes, s.total_steps, s.critic_updates
        );
    }
}

fn fmt_time(t: f64) -> String {
    if t.is_finite() {
        format!("{t:.2} s")
    } else {
        "never".into()
    }
}

/// The progress bar on a terminal, periodic plain lines otherwise.
struct Reporter {
    bar: Option<ProgressBar>,
    eval_every: usize,
    last: Option<(Instant, u64)>,
    ups: f64,
}

impl Reporter {
    fn new(cfg: &Config) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::with_draw_target(
                Some(cfg.episodes as u64),
                ProgressDrawTarget::stderr(),
            );
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:30} ep {pos}/{len} {msg} [{elapsed_precise} ETA {eta}]",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        Reporter {
            bar,
            eval_every: cfg.eval_every,
            last: None,
            ups: 0.0,
        }
    }

    fn update(&mut self, p: &Progress<'_>) {
        let now = Instant::now();
        if let Some((t, u)) = self.last {
            let dt = now.duration_since(t).as_secs_f64();
            if dt > 0.0 && p.critic_updates > u {
                self.ups = (p.critic_updates - u) as f64 / dt;
            }
        }
        self.last = Some((now, p.critic_updates));
        let eval = p
            .last_eval
            .map(|e| format!("eval {:.1} ({:.0} %)", e.mean_return, 100.0 * e.success))
            .unwrap_or_else(|| "eval -".into());
        let best = p
            .best
            .map(|(ep, e)| format!(" best {:.1}@{ep}", e.mean_return))
            .unwrap_or_default();
        let msg = format!(
            "ret {:.1} λ {:.2} {eval}{best} {:.0} upd/s",
            p.train_return, p.lambda, self.ups
        );
        match &self.bar {
            Some(b) => {
                b.set_position(p.episode as u64);
                b.set_message(msg);
            }
            None => {
                if p.eval.is_some()
                    || p.episode.is_multiple_of(self.eval_every.max(1))
                    || p.episode == 1
                {
                    eprintln!("ep {}/{} {msg}", p.episode, p.episodes);
                }
            }
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.abandon();
        }
    }
}
