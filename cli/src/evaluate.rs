//! `rsddpg evaluate`: one controller on one SPEC §4 scenario through the FMU.
//!
//! Prints a human summary (stderr when `--json` puts the JSON summary on
//! stdout). With `--out DIR`: `DIR/<scenario>.json` (the summary),
//! `<scenario>-runs.csv` (one row per run), `<scenario>-traces.csv` (time,
//! phi..r, u, tau for the recorded runs) and the scenario's figures.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use crate::simulate::DelayFill;
use crate::task;
use rsddpg_eval::task::{print_task_summary, write_task_runs_csv, write_task_traces_csv};
use rsddpg_eval::task::{run_task_all, RunsJournal, TaskEvaluation, TaskSpec};
use rsddpg_eval::{TaskProtocol, TaskSummary};

/// Arguments of `rsddpg evaluate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// pd, cascade, zero, or a policy JSON file (with --task: zero, one of
    /// the task's baselines, or a policy trained on the task).
    #[arg(long, value_name = "POLICY.json|pd|cascade")]
    pub controller: String,
    /// nominal, monte-carlo, random-disturbance, periodic-disturbance,
    /// inertia, sensor-noise, actuator-lag, latency, deployment, or all
    /// (another task than the quadrotor: monte-carlo, its default, which
    /// includes the task's nominal case, or nominal).
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Runs (default per scenario: monte-carlo, sensor-noise, actuator-lag
    /// and deployment 1000, latency 1000 at each loop delay,
    /// random-disturbance 20, inertia 10 random ±50 % draws besides the 4
    /// scaled cases; nominal and periodic-disturbance are single runs).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Seed of the scenario's random draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// FMU parameter override for every run, e.g. --set Ixx=0.01 (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Delay the controller by N communication steps, u_k = law(y_(k-N)),
    /// as `rsddpg simulate --controller-delay` (1: a Jacobi master). Part of
    /// the loop delay: the latency and deployment scenarios set the plant's
    /// actuator_dead_time to their loop delay minus N·dt
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub controller_delay: usize,
    /// With --controller-delay N: the commands before the first delayed
    /// sample (as `rsddpg simulate`): `initial` law(y_0), `zero` u = 0 and
    /// the law first reads zero inputs
    #[arg(
        long,
        value_enum,
        value_name = "initial|zero",
        default_value = "initial"
    )]
    pub controller_delay_fill: DelayFill,
    /// Write the summary, per-run table, traces and figures here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Traces to write with --out (the first N runs, in SCENARIO-traces.csv;
    /// on the quadrotor the figures use up to 100 Monte Carlo runs regardless).
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub traces: usize,
    /// Draw the task's `randomize` parameters afresh for every Monte Carlo
    /// run (the plant's uncertainty, as in training; run i's draws come
    /// from the evaluation seed alone, never from a training episode's
    /// stream); the nominal run keeps the nominal plant.
    #[arg(long)]
    pub randomized: bool,
    /// Parallel plants (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// The FMU (default: the task's; target/fmu/QuadrotorAttitude.fmu,
    /// built if missing, for the built-in task).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    #[command(flatten)]
    pub task: task::TaskArg,
}

/// `rsddpg evaluate --task` on a task other than the quadrotor: Monte Carlo
/// over the task's initial states and setpoints (and its nominal case).
fn run_task(args: &Args, loaded: &task::Loaded) -> Result<()> {
    let scenario = args.scenario.as_deref().unwrap_or("monte-carlo");
    let runs = match scenario {
        "monte-carlo" => args.runs.unwrap_or(1000),
        "nominal" => 0,
        other => anyhow::bail!(
            "task {} has the scenarios monte-carlo and nominal, not {other:?} (the quadrotor's \
             scenarios run on the quadrotor task)",
            loaded.task.name
        ),
    };
    if args.controller_delay > 0 {
        anyhow::bail!(
            "--controller-delay is a quadrotor scenario option; a task's delay is its FMU's"
        );
    }
    let params = args
        .set
        .iter()
        .map(|s| crate::simulate::parse_set(s))
        .collect::<Result<Vec<_>, _>>()?;
    let protocol = loaded.protocol(params);
    let ctrl_name = loaded.controller(&args.controller)?.name().to_owned();
    let traces = args.traces;
    let keep = args.out.is_some();
    let record = move |i: usize| keep && i < traces;
    let (specs, randomized) = task_plan(loaded, &protocol, args.seed, runs, args.randomized)?;
    // With --out, the runs go to a file as they finish: a crash or an
    // error leaves what finished, under a name that says it is incomplete.
    let journal = match &args.out {
        Some(dir) => {
            let j = RunsJournal::create(
                &dir.join(format!("{scenario}-runs.incomplete.csv")),
                &protocol,
            )?;
            rsddpg_harness::breadcrumb::kept(|| j.path().display().to_string());
            Some(j)
        }
        None => None,
    };
    let start = Instant::now();
    let runs = run_task_all(
        &protocol,
        &specs,
        loaded.workers(args.jobs),
        &record,
        journal.as_ref(),
        || {
            loaded
                .env()
                .map_err(|e| rsddpg_eval::EvalError::Invalid(format!("{e:#}")))
        },
        || {
            loaded
                .controller(&args.controller)
                .map_err(|e| rsddpg_eval::EvalError::Invalid(format!("{e:#}")))
        },
    )
    .with_context(|| {
        let kept = journal.as_ref().map_or(String::new(), |j| {
            format!(" (the runs that finished are in {})", j.path().display())
        });
        format!("evaluating {ctrl_name} on task {}{kept}", loaded.task.name)
    })?;
    let ev = TaskEvaluation {
        seed: args.seed,
        runs,
    };
    let mut summary = TaskSummary::new(&loaded.task.name, &ctrl_name, &protocol, &ev);
    summary.randomized = randomized;
    {
        let mut human: Box<dyn Write> = if args.json {
            Box::new(std::io::stderr())
        } else {
            Box::new(std::io::stdout())
        };
        print_task_summary(&mut human, &summary)?;
        writeln!(
            human,
            "  ({} runs in {:.2} s)",
            ev.runs.len(),
            start.elapsed().as_secs_f64()
        )?;
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        summary.write_json(&dir.join(format!("{scenario}.json")))?;
        write_task_runs_csv(
            &dir.join(format!("{scenario}-runs.csv")),
            &protocol,
            &ev.runs,
        )?;
        write_task_traces_csv(
            &dir.join(format!("{scenario}-traces.csv")),
            &loaded.trace_columns(),
            &ev.runs,
        )?;
        if let Some(j) = journal {
            j.finish()?;
            rsddpg_harness::breadcrumb::kept(String::new);
        }
        eprintln!(
            "wrote {} ({scenario}.json, {scenario}-runs.csv, {scenario}-traces.csv: {} runs)",
            dir.display(),
            ev.runs.iter().filter(|r| r.trace.is_some()).count()
        );
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}

/// The seed offset of an evaluation's plant draws: run i of `--seed s`
/// draws `PlantVariant::draw(EVAL_DRAW_SEED + s, i)`, a seed no training run
/// of seed < 2^40 uses.
pub const EVAL_DRAW_SEED: u64 = 1 << 40;

/// The runs of a task evaluation: the nominal case, then `runs` Monte
/// Carlo starts of `seed` ([`TaskProtocol::plan`]), each Monte Carlo run on
/// a plant of its own drawn from the task's `randomize` when `randomized`
/// ([`draw_plants`]); and the drawn parameters' names (empty when not
/// `randomized`).
pub fn task_plan(
    loaded: &task::Loaded,
    protocol: &TaskProtocol,
    seed: u64,
    runs: usize,
    randomized: bool,
) -> Result<(Vec<TaskSpec>, Vec<String>)> {
    let mut specs = protocol.plan(seed, runs);
    let names = if randomized {
        draw_plants(loaded, seed, &mut specs[1..])?
    } else {
        Vec::new()
    };
    Ok((specs, names))
}

/// Draws the task's `randomize` parameters for every run of `specs` (the
/// Monte Carlo runs), after the run's fixed overrides (a `--set` of a
/// randomised name keeps the drawn value out); returns the drawn names.
fn draw_plants(loaded: &task::Loaded, seed: u64, specs: &mut [TaskSpec]) -> Result<Vec<String>> {
    if loaded.task.randomize.is_empty() {
        anyhow::bail!(
            "--randomized: task {} has no \"randomize\" parameters (its plant is fixed)",
            loaded.task.name
        );
    }
    let cfg =
        rsddpg_trainer::Config::resolve_task(None, Some(&loaded.config_defaults()), None, &[])?;
    let env = loaded.env()?;
    let variant = rsddpg_trainer::plant::PlantVariant::resolve(&cfg, &env)?;
    let names: Vec<String> = variant.random_names().map(str::to_owned).collect();
    let mut drawn = Vec::new();
    for (i, spec) in specs.iter_mut().enumerate() {
        variant.draw(EVAL_DRAW_SEED + seed, i, &mut drawn);
        spec.params.retain(|(n, _)| !names.contains(n));
        spec.params
            .extend(names.iter().cloned().zip(drawn.iter().copied()));
    }
    Ok(names)
}

/// Runs `rsddpg evaluate`: the task's extension's scenarios when it has
/// one, else the task's Monte Carlo.
pub fn run(args: Args) -> Result<()> {
    let loaded = task::load(args.task.task.as_deref(), args.fmu.as_deref())?;
    match loaded.extension {
        Some(ext) => ext.evaluate(&args, &loaded),
        None => run_task(&args, &loaded),
    }
}
