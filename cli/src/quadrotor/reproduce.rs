//! `rsddpg reproduce`: the whole study into one results folder.
//!
//! 1. **Train**: reproduce is a predefined study (`crate::study`): the
//!    selected presets × seeds, planned into `OUT/plan.json` (one job per
//!    run, `OUT/runs/<preset>/seed<k>/`) and run by the study runner,
//!    `--jobs` at a time. A complete run is skipped, one with a checkpoint
//!    resumed, a folder whose config differs from the plan refused (never
//!    overwritten); so an interrupted reproduce continues where it stopped.
//!    `--plan-only` writes the plan and stops, for any other runner (a Slurm
//!    array, Ray: `rsddpg study run OUT --index I`); `--skip-train` skips
//!    this step.
//! 2. **Evaluate** every run's selected policy and the pd and cascade
//!    baselines on every scenario, select the best rs-ddpg policy, draw the
//!    figures, run the inertia sweeps ([`rsddpg_quadrotor::pipeline`]).
//! 3. **Report**: `OUT/REPORT.md`, generated, with the command and the git
//!    revision.
//!
//! Ctrl-C stops the training runs at the end of their current episode (with
//! a checkpoint), then exits; run the same command again to continue.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Result};
use rsddpg_quadrotor::pipeline::{evaluate_results, PipelineOptions};
use rsddpg_quadrotor::report::{write_report, ReportMeta};
use rsddpg_quadrotor::sweep::SweepOptions;
use rsddpg_trainer::Preset;

use crate::fmu_path;
use crate::study::plan::{self as study_plan, StudyFile, Variant};
use crate::study::run as study_run;
use crate::sweep::parse_list;

/// Arguments of `rsddpg reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Seeds per preset (seeds 0 … N−1).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Training episodes per run [default: the task's (the built-in
    /// quadrotor task: 600)]
    #[arg(long)]
    pub episodes: Option<usize>,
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
    /// Only write OUT/plan.json (the presets × seeds study) and stop: run it
    /// with `rsddpg study run OUT --jobs N` or `--index I` (Slurm, Ray), then
    /// `rsddpg reproduce --skip-train`.
    #[arg(long, conflicts_with = "skip_train")]
    pub plan_only: bool,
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

/// A `--set` value as JSON, as `Config::resolve` reads it (JSON when it
/// parses, else a string).
fn set_value(raw: &str) -> serde_json::Value {
    serde_json::from_str(raw.trim())
        .unwrap_or_else(|_| serde_json::Value::String(raw.trim().to_owned()))
}

/// The reproduce study: every selected preset (a variant named for it) ×
/// seeds 0 … N−1, with the common `--set` overrides.
pub fn study(args: &Args, presets: &[String]) -> Result<StudyFile> {
    let mut set = serde_json::Map::new();
    for s in &args.set {
        let Some((k, v)) = s.split_once('=') else {
            bail!("--set {s:?}: expected KEY=VALUE");
        };
        set.insert(k.trim().to_owned(), set_value(v));
    }
    Ok(StudyFile {
        name: "reproduce".into(),
        description: "Every preset × seed of `rsddpg reproduce`.".into(),
        task: None,
        preset: "rs-ddpg".into(),
        set,
        episodes: args.episodes,
        seeds: (0..args.seeds).collect(),
        variants: presets
            .iter()
            .map(|p| Variant {
                name: p.clone(),
                description: String::new(),
                preset: Some(p.clone()),
                set: serde_json::Map::new(),
                runs: None,
                residual: None,
            })
            .collect(),
        evaluation: study_plan::Evaluation {
            mc_runs: args.mc_runs.max(1),
            mc_seed: args.eval_seed,
            ..study_plan::Evaluation::default()
        },
    })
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

    // 1. Training: the reproduce study, planned into OUT/plan.json (not
    // with --skip-train: a plan made earlier for another runner stays).
    if args.skip_train {
        notes.push("Training skipped (`--skip-train`): the runs found under `runs/` were evaluated as they are.".into());
    } else {
        std::fs::create_dir_all(&args.out)
            .map_err(|e| anyhow::anyhow!("creating {}: {e}", args.out.display()))?;
        let plan = study_plan::resolve(&study(&args, &presets)?, &args.out, &args.out)?;
        let plan_file = plan.write(&args.out)?;
        if args.plan_only {
            eprintln!(
                "reproduce: {} jobs ({} presets × {} seeds, {} episodes) -> {}",
                plan.jobs.len(),
                presets.len(),
                args.seeds,
                plan_episodes(&plan),
                plan_file.display()
            );
            eprintln!(
                "run them with `rsddpg study run {dir} --jobs N` or `--index I` (I = 0..{}), then `rsddpg reproduce --skip-train --out {dir}`",
                plan.jobs.len().saturating_sub(1),
                dir = args.out.display()
            );
            return Ok(());
        }
        eprintln!(
            "reproduce: {} training runs ({} presets × {} seeds, {} episodes), {} at a time",
            plan.jobs.len(),
            presets.len(),
            args.seeds,
            plan_episodes(&plan),
            args.jobs
        );
        study_run::install_stop_handler();
        let dir = args
            .out
            .canonicalize()
            .map_err(|e| anyhow::anyhow!("{}: {e}", args.out.display()))?;
        let fmu_abs = path
            .canonicalize()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let o = study_run::run_local(
            &dir,
            &plan,
            Some(&fmu_abs),
            args.jobs,
            study_run::Locking::default(),
        )?;
        eprintln!(
            "training: {} trained, {} already done, {} failed",
            o.run - o.failed.len(),
            o.complete,
            o.failed.len()
        );
        if o.interrupted {
            bail!("interrupted: run the same command again to continue the training runs");
        }
        for i in &o.failed {
            let j = &plan.jobs[*i];
            notes.push(format!(
                "Training of `{}` seed{} failed (job {i} of `plan.json`; its last selected policy, if any, is evaluated).",
                j.variant, j.seed
            ));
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

/// The training episodes of the plan's jobs, as one number when they agree
/// (the presets take the task's), else the distinct values.
fn plan_episodes(plan: &study_plan::Plan) -> String {
    let mut e: Vec<u64> = plan
        .jobs
        .iter()
        .filter_map(|j| j.config.get("episodes").and_then(|v| v.as_u64()))
        .collect();
    e.sort_unstable();
    e.dedup();
    e.iter()
        .map(|n| n.to_string())
        .collect::<Vec<_>>()
        .join("/")
}
