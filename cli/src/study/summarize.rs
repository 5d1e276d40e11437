//! `rsddpg study summarize DIR`: evaluates every finished job and writes
//! the study's report.
//!
//! For each finished run (trained jobs and external runs) its selected
//! policy (`policy.json`) is evaluated through the FMU on the Monte Carlo
//! scenario (the study's `evaluation.mc_runs` starts from
//! `evaluation.mc_seed`, not the training evaluation states) and on the
//! nominal scenario, with the eval crate (as `rsddpg evaluate`). The
//! summaries are cached in `DIR/eval/<variant>/seed<k>/{monte-carlo,nominal}.json`,
//! keyed on the policy file's FNV-1a hash and the protocol, so summarising
//! again is cheap. With `evaluation.inertia_draws` / `evaluation.sweep_runs`
//! the inertia scenario and the inertia sweep grid are evaluated (and
//! cached) too, and the report gains a robustness table; with
//! `evaluation.deployment` the deployment scenario (SPEC §4 "The real
//! loop") is evaluated (and cached) too, and the report gains a deployment
//! table. `evaluation.controller_delay` delays the controller in every
//! evaluation (as `rsddpg evaluate --controller-delay`). Every table
//! reports the command's smoothness beside the settling: mean |u| and the
//! total variation of u per second over 5–10 s, each the mean over the
//! runs.
//!
//! Writes `DIR/STUDY.md` (generated: the command, the git revision,
//! per-variant mean ± sd over seeds, per-seed rows, the missing jobs),
//! `DIR/study.csv` (one row per run) and `DIR/study.png` (per variant:
//! success and median t_s, one point per seed). A partly finished study is
//! summarised over what is finished, and the report lists what is missing.
//!
//! A study whose `task` is another task than the quadrotor is summarised
//! by [`super::summarize_task`] (the generic task evaluation, the task's
//! baselines); the quadrotor's task file named as `task` is summarised
//! here, on its FMU. The pieces both share live here: the run list
//! ([`collect_entries`]), the cache ([`cached_as`]), the variants and
//! missing-runs sections, the study figure ([`figure`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use plotters::prelude::*;
use rsddpg_controller::policy::PolicyFile;
use rsddpg_quadrotor::sweep::{run_sweep, SweepOptions, SweepPoint};
use rsddpg_quadrotor::{
    fmu::evaluate, ControllerSource, FmuPlant, Scenario, ScenarioOptions, Summary,
};
use rsddpg_trainer::train::files;
use serde::{Deserialize, Serialize};

use super::fnv1a64;
use super::job::{self, JobRecord, State};
use super::plan::{Evaluation, Plan, PLAN_FILE};
use crate::fmu_path;

/// The evaluation cache's folder in the study folder.
pub const EVAL_DIR: &str = "eval";

/// Arguments of `rsddpg study summarize`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The study folder (with plan.json).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Parallel plants per evaluation (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub workers: usize,
    /// The FMU (default: the study's task's; without a task
    /// target/fmu/QuadrotorAttitude.fmu, built if missing).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
}

/// A cached result of a policy's evaluation, valid while the policy file's
/// hash, the scenario, the number of runs and the seed are the same.
#[derive(Debug, Serialize, Deserialize)]
struct Cached<T> {
    policy_hash: String,
    /// The scenario (absent for the inertia sweep).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scenario: Option<String>,
    runs: usize,
    seed: u64,
    /// The controller's exchange delay, steps (absent: 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    controller_delay: usize,
    /// A task study's [`super::json_hash`] of the task and its FMU
    /// (absent: the built-in quadrotor's evaluation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    task_hash: Option<String>,
    #[serde(flatten)]
    value: T,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A cache entry's key: the scenario (None: the sweep), runs, seed, the
/// controller's exchange delay.
pub(super) type Key = (Option<String>, usize, u64, usize);

/// A cached scenario evaluation's payload.
#[derive(Debug, Serialize, Deserialize)]
struct ScenarioValue {
    summary: Summary,
}

/// A cached inertia sweep's payload.
#[derive(Debug, Serialize, Deserialize)]
struct SweepValue {
    points: Vec<SweepPoint>,
}

/// `compute` for the policy file `policy` (as the controller `name`), or
/// its result cached in `path` under the same key (policy hash, scenario,
/// runs, seed, controller delay) that is still `current` (a summary from
/// before the smoothness metrics is not); a fresh result is written there
/// atomically.
fn cached<T: Serialize + serde::de::DeserializeOwned>(
    policy: &Path,
    path: &Path,
    key: Key,
    name: &str,
    current: impl Fn(&T) -> bool,
    compute: impl FnOnce(&ControllerSource) -> Result<T>,
) -> Result<T> {
    let bytes = std::fs::read(policy).with_context(|| format!("reading {}", policy.display()))?;
    let hash = fnv1a64(&bytes);
    let (value, _) = cached_as(&hash, None, path, key, current, || {
        let file: PolicyFile = serde_json::from_slice(&bytes)
            .with_context(|| format!("parsing {}", policy.display()))?;
        let ctrl = ControllerSource::from_policy_file(file, name)?;
        compute(&ctrl)
    })?;
    Ok(value)
}

/// The cache itself: the value cached in `path` when its controller hash
/// (`hash`: a policy file's FNV-1a, or a built-in law's name), `task_hash`
/// and `key` are the same and it is still `current`, else `compute`'s,
/// written there atomically. The flag: true when it came from the cache.
pub(super) fn cached_as<T: Serialize + serde::de::DeserializeOwned>(
    hash: &str,
    task_hash: Option<&str>,
    path: &Path,
    key: Key,
    current: impl Fn(&T) -> bool,
    compute: impl FnOnce() -> Result<T>,
) -> Result<(T, bool)> {
    let (scenario, runs, seed, controller_delay) = key;
    if let Some(c) = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<Cached<T>>(&t).ok())
    {
        if c.policy_hash == hash
            && c.runs == runs
            && c.seed == seed
            && c.scenario == scenario
            && c.controller_delay == controller_delay
            && c.task_hash.as_deref() == task_hash
            && current(&c.value)
        {
            return Ok((c.value, true));
        }
    }
    let value = compute()?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let c = Cached {
        policy_hash: hash.to_owned(),
        scenario,
        runs,
        seed,
        controller_delay,
        task_hash: task_hash.map(str::to_owned),
        value,
    };
    let mut text = serde_json::to_vec_pretty(&c)?;
    text.push(b'\n');
    rsddpg_trainer::checkpoint::atomic_write(path, &text)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok((c.value, false))
}

/// The inertia sweep of a policy (cached in `cache`/sweep.json).
fn cached_sweep(
    fmu: &rsddpg_harness::Fmu,
    policy: &Path,
    cache: &Path,
    runs: usize,
    seed: u64,
    workers: usize,
    name: &str,
) -> Result<Vec<SweepPoint>> {
    let path = cache.join("sweep.json");
    let v = cached(
        policy,
        &path,
        (None, runs, seed, 0),
        name,
        |_| true,
        |ctrl| {
            let opts = SweepOptions {
                runs,
                seed,
                ..SweepOptions::default()
            };
            let points = run_sweep(&opts, workers, || FmuPlant::new(fmu), || Ok(ctrl.build()))
                .with_context(|| format!("the inertia sweep of {}", policy.display()))?;
            Ok(SweepValue { points })
        },
    )?;
    Ok(v.points)
}

/// One run of the study, finished or not, and its evaluation `R` (the
/// quadrotor's [`RunResult`], or a task's).
#[derive(Debug)]
pub(super) struct Entry<R = RunResult> {
    pub(super) variant: String,
    pub(super) seed: u64,
    /// `job I`, or `external`.
    pub(super) source: String,
    pub(super) run: PathBuf,
    /// The run folder as the plan names it (relative to the study folder).
    pub(super) rel: String,
    pub(super) result: Option<R>,
    /// Why there is no result.
    pub(super) missing: Option<String>,
}

#[derive(Debug)]
pub(super) struct RunResult {
    mc: Summary,
    nominal: Summary,
    best_return: Option<f64>,
    best_episode: Option<usize>,
    episodes: usize,
    wall_seconds: Option<f64>,
    /// max |u| of the policy at the setpoint (level hover): 0 for an actor
    /// exact at the setpoint.
    u_at_setpoint: f64,
    /// The inertia scenario, when the study asks for it.
    inertia: Option<Summary>,
    /// The inertia sweep grid, when the study asks for it.
    sweep: Option<Vec<SweepPoint>>,
    /// The deployment scenario, when the study asks for it.
    deployment: Option<Summary>,
}

impl RunResult {
    /// (mean, worst) success at 0.5° over the sweep grid's points.
    fn sweep_success(&self) -> Option<(f64, f64)> {
        let pts = self.sweep.as_ref().filter(|p| !p.is_empty())?;
        let mean = pts.iter().map(|p| p.success_rate).sum::<f64>() / pts.len() as f64;
        let worst = pts
            .iter()
            .map(|p| p.success_rate)
            .fold(f64::INFINITY, f64::min);
        Some((mean, worst))
    }
}

/// max_i |π(0)_i|: the command a policy file gives at the setpoint, through
/// the controller crate (exactly what the policy does in deployment).
fn command_at_setpoint(policy: &Path) -> Result<f64> {
    let mut p = rsddpg_controller::Policy::load(policy)
        .with_context(|| format!("loading {}", policy.display()))?;
    let mut u = vec![0.0; p.act_dim()];
    let obs = vec![0.0; p.obs_dim()];
    rsddpg_controller::Controller::act(&mut p, &obs, &mut u);
    Ok(u.iter().fold(0.0f64, |m, v| m.max(v.abs())))
}

pub(super) fn git(args: &[&str], dir: &Path) -> Option<String> {
    let out = std::process::Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// A scenario evaluation of a policy (cached in `cache/<scenario>.json`).
fn cached_eval(
    fmu: &rsddpg_harness::Fmu,
    policy: &Path,
    cache: &Path,
    scenario: Scenario,
    ev: &Evaluation,
    workers: usize,
    name: &str,
) -> Result<Summary> {
    // The Monte Carlo starts, or the inertia scenario's random draws.
    let runs = if scenario.is_monte_carlo() || scenario == Scenario::Inertia {
        ev.mc_runs
    } else {
        1
    };
    let path = cache.join(format!("{scenario}.json"));
    let key = (
        Some(scenario.to_string()),
        runs,
        ev.mc_seed,
        ev.controller_delay,
    );
    // A summary from before the smoothness metrics is evaluated again.
    let current = |v: &ScenarioValue| v.summary.u_mean_abs_mean.is_some();
    let v = cached(policy, &path, key, name, current, |ctrl| {
        let opts = ScenarioOptions {
            runs: Some(runs),
            seed: ev.mc_seed,
            controller_delay: ev.controller_delay,
            ..ScenarioOptions::default()
        };
        let (summary, _) = evaluate(fmu, ctrl, scenario, &opts, workers, &|_| false)
            .with_context(|| format!("evaluating {} on {scenario}", policy.display()))?;
        Ok(ScenarioValue { summary })
    })?;
    Ok(v.summary)
}

/// Every run of the plan (the jobs, then the external runs), each with why
/// it has no result yet (`missing`: unfinished, unusable), unevaluated.
pub(super) fn collect_entries<R>(plan: &Plan, dir: &Path) -> Vec<Entry<R>> {
    let mut entries = Vec::new();
    for j in &plan.jobs {
        let run = dir.join(&j.run);
        let (done, missing) = match j.config().and_then(|c| job::inspect(&run, &c)) {
            Ok(State::Complete(_)) => (true, None),
            Ok(State::Resumable { episode }) => (
                false,
                Some(format!(
                    "in progress: checkpoint after episode {episode} of {}",
                    j.config
                        .get("episodes")
                        .map_or("?".into(), |v| v.to_string())
                )),
            ),
            Ok(State::Fresh) => (false, Some("not started".into())),
            Err(e) => (false, Some(format!("cannot be used: {e:#}"))),
        };
        let _ = done;
        entries.push(Entry {
            variant: j.variant.clone(),
            seed: j.seed,
            source: format!("job {}", j.index),
            run,
            rel: j.run.clone(),
            result: None,
            missing,
        });
    }
    for x in &plan.external {
        let run = dir.join(&x.run);
        let missing = job::completed_summary(&run)
            .is_none()
            .then(|| "external run without a complete summary.json".to_owned());
        entries.push(Entry {
            variant: x.variant.clone(),
            seed: x.seed,
            source: "external".into(),
            run,
            rel: x.run.clone(),
            result: None,
            missing,
        });
    }
    entries
}

/// The note a compacted study folder keeps (`tools/results/compact.sh`).
pub(super) const COMPACTED_NOTE: &str = "POLICIES.md";

/// A compacted study (its policies taken out of the tree, `POLICIES.md`
/// says so) keeps the STUDY.md, study.csv and study.png it was decided on:
/// summarising it without its policies would rewrite them with every
/// finished run missing. The error names the runs and the way back.
pub(super) fn refuse_compacted(plan: &Plan, dir: &Path) -> Result<()> {
    if !dir.join(COMPACTED_NOTE).is_file() {
        return Ok(());
    }
    let gone: Vec<String> = collect_entries::<()>(plan, dir)
        .into_iter()
        .filter(|e| e.missing.is_none() && !e.run.join(files::POLICY).is_file())
        .map(|e| e.rel)
        .collect();
    if gone.is_empty() {
        return Ok(());
    }
    anyhow::bail!(
        "{} was compacted ({COMPACTED_NOTE}): {} finished run(s) have no {} ({}{}), so summarising \
         would rewrite STUDY.md, study.csv and study.png with them missing; these stay as written. \
         Bring the policies back as {COMPACTED_NOTE} says, then summarise",
        dir.display(),
        gone.len(),
        files::POLICY,
        gone.iter().take(3).cloned().collect::<Vec<_>>().join(", "),
        if gone.len() > 3 { ", …" } else { "" }
    )
}

/// Runs `rsddpg study summarize`.
pub fn run(args: Args) -> Result<()> {
    let command = std::iter::once("rsddpg".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let dir = args.dir.clone();
    let plan = Plan::load(&dir)?;
    refuse_compacted(&plan, &dir)?;
    // A study on a task: its own evaluation (the quadrotor's task file
    // keeps the quadrotor's, on the task's FMU).
    let mut task_fmu = None;
    if let Some(t) = &plan.task {
        let loaded = crate::task::load(Some(&dir.join(t)), args.fmu.as_deref())
            .with_context(|| format!("the study's task {t} (relative to {})", dir.display()))?;
        if loaded.quadrotor().is_none() {
            return super::summarize_task::run(&args, &plan, &loaded, &command);
        }
        task_fmu = Some(loaded.fmu_path);
    }
    let path = match task_fmu {
        Some(p) => p,
        None => fmu_path::resolve(args.fmu.as_deref())?,
    };
    let fmu = FmuPlant::open_fmu(&path).with_context(|| format!("opening {}", path.display()))?;
    let ev = &plan.study.evaluation;

    // 1. Every run and its state.
    let mut entries: Vec<Entry> = collect_entries(&plan, &dir);

    // 2. Evaluate the finished ones.
    let total = entries.iter().filter(|e| e.missing.is_none()).count();
    let mut k = 0;
    for e in entries.iter_mut().filter(|e| e.missing.is_none()) {
        k += 1;
        let policy = e.run.join(files::POLICY);
        if !policy.is_file() {
            e.missing = Some("finished but has no policy.json".into());
            continue;
        }
        let name = format!("{} seed{}", e.variant, e.seed);
        eprintln!("study summarize: [{k}/{total}] {name}");
        let cache = dir
            .join(EVAL_DIR)
            .join(&e.variant)
            .join(format!("seed{}", e.seed));
        let mc = cached_eval(
            &fmu,
            &policy,
            &cache,
            Scenario::MonteCarlo,
            ev,
            args.workers,
            &name,
        )?;
        let nominal = cached_eval(
            &fmu,
            &policy,
            &cache,
            Scenario::Nominal,
            ev,
            args.workers,
            &name,
        )?;
        let inertia = match ev.inertia_draws {
            Some(n) => {
                let iev = Evaluation {
                    mc_runs: n,
                    ..ev.clone()
                };
                Some(cached_eval(
                    &fmu,
                    &policy,
                    &cache,
                    Scenario::Inertia,
                    &iev,
                    args.workers,
                    &name,
                )?)
            }
            None => None,
        };
        let sweep = match ev.sweep_runs {
            Some(n) => Some(cached_sweep(
                &fmu,
                &policy,
                &cache,
                n,
                ev.mc_seed,
                args.workers,
                &name,
            )?),
            None => None,
        };
        let deployment = if ev.deployment {
            Some(cached_eval(
                &fmu,
                &policy,
                &cache,
                Scenario::Deployment,
                ev,
                args.workers,
                &name,
            )?)
        } else {
            None
        };
        let s = job::completed_summary(&e.run);
        let record = JobRecord::load(&dir, &e.variant, e.seed);
        e.result = Some(RunResult {
            mc,
            nominal,
            best_return: s
                .as_ref()
                .and_then(|s| s.best_eval.as_ref().map(|b| b.mean_return)),
            best_episode: s.as_ref().and_then(|s| s.best_episode),
            episodes: s.as_ref().map_or(0, |s| s.episodes),
            wall_seconds: record.wall_seconds(),
            u_at_setpoint: command_at_setpoint(&policy)?,
            inertia,
            sweep,
            deployment,
        });
    }
    // Order: the plan's variants, then seeds.
    let order = |v: &str| {
        plan.variants
            .iter()
            .position(|n| n == v)
            .unwrap_or(usize::MAX)
    };
    entries.sort_by_key(|e| (order(&e.variant), e.seed));

    // 3. Outputs.
    write_csv(&dir.join("study.csv"), &entries)?;
    let fig = dir.join("study.png");
    figure(
        &fig,
        &plan,
        &entries,
        &FigureLook::QUADROTOR,
        &|r: &RunResult| {
            (
                r.mc.success_rate,
                Some(r.mc.success_rate_2deg),
                r.mc.settling_time_median,
            )
        },
        &[],
    )?;
    let revision = git(&["rev-parse", "HEAD"], &dir).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"], &dir)
        .is_some_and(|s| !s.is_empty());
    let md = render(&plan, &entries, &command, &revision, dirty);
    let md_path = dir.join("STUDY.md");
    std::fs::write(&md_path, md).with_context(|| format!("writing {}", md_path.display()))?;
    let missing = entries.iter().filter(|e| e.result.is_none()).count();
    eprintln!(
        "study summarize: {} of {} runs evaluated{} -> {}, study.csv, study.png",
        entries.len() - missing,
        entries.len(),
        if missing > 0 {
            format!(" ({missing} missing: see STUDY.md)")
        } else {
            String::new()
        },
        md_path.display()
    );
    Ok(())
}

pub(super) fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", 100.0 * x)
    } else {
        "—".into()
    }
}

/// A command magnitude (an exact 0 shown as 0).
pub(super) fn fmt_u(u: f64) -> String {
    if u == 0.0 {
        "0".into()
    } else {
        format!("{u:.3}")
    }
}

/// The runs tables' "best return (episode)" cell.
pub(super) fn best_return_cell(ret: Option<f64>, episode: Option<usize>) -> String {
    match (ret, episode) {
        (Some(x), Some(ep)) => format!("{x:.1} ({ep})"),
        (Some(x), None) => format!("{x:.1}"),
        _ => "—".into(),
    }
}

/// The runs tables' wall-time cell.
pub(super) fn wall_cell(seconds: Option<f64>) -> String {
    seconds.map_or("—".into(), |w| format!("{w:.1} s"))
}

pub(super) fn secs(x: Option<f64>) -> String {
    x.filter(|t| t.is_finite())
        .map_or("never".into(), |t| format!("{t:.2} s"))
}

/// Mean and sample standard deviation.
pub(super) fn mean_sd(xs: &[f64]) -> Option<(f64, Option<f64>)> {
    if xs.is_empty() {
        return None;
    }
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let sd = (xs.len() > 1)
        .then(|| (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    Some((m, sd))
}

pub(super) fn fmt_mean_sd(xs: &[f64], f: impl Fn(f64) -> String) -> String {
    match mean_sd(xs) {
        None => "—".into(),
        Some((m, None)) => f(m),
        Some((m, Some(sd))) => format!("{} ± {}", f(m), f(sd)),
    }
}

/// Mean ± sd over seeds of a per-seed smoothness number (`—` where no seed
/// has one).
fn smooth(
    rs: &[&RunResult],
    f: &dyn Fn(&RunResult) -> Option<f64>,
    fmt: &dyn Fn(f64) -> String,
) -> String {
    let xs: Vec<f64> = rs.iter().filter_map(|r| f(r)).collect();
    if xs.is_empty() {
        "—".into()
    } else {
        fmt_mean_sd(&xs, fmt)
    }
}

/// The deployment table, when the study evaluates it: per variant mean ±
/// sd over seeds, then per seed.
fn render_deployment(s: &mut String, plan: &Plan, entries: &[Entry]) {
    let ev = &plan.study.evaluation;
    if !ev.deployment {
        return;
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "## Deployment");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "The deployment scenario (SPEC §4 \"The real loop\"): {} Monte Carlo starts (seed {}) behind 20 ms of loop delay (plant dead time + the controller's exchange delay of {} steps), a 30 ms first-order actuator lag and sensor noise σ 0.2° on the angles, 0.01 rad/s on the rates; metrics on the true state. Success 0.5° floor, 3 s; mean abs u and TV(u) over 5–10 s, means over the starts.",
        ev.mc_runs, ev.mc_seed, ev.controller_delay
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| variant | seed | success (0.5°) | success (2°) | never settled | median t_s | p95 t_s | mean abs u | TV(u) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    let dep = |r: &RunResult| r.deployment.clone();
    for v in &plan.variants {
        let rs = finished_runs(entries, v);
        let ds: Vec<Summary> = rs.iter().filter_map(|r| dep(r)).collect();
        let col = |f: &dyn Fn(&Summary) -> Option<f64>, fmt: &dyn Fn(f64) -> String| {
            let xs: Vec<f64> = ds.iter().filter_map(f).filter(|x| x.is_finite()).collect();
            match xs.len() {
                0 if ds.is_empty() => "—".to_owned(),
                0 => "never".to_owned(),
                n if n < ds.len() => {
                    format!("{} ({n} of {} seeds)", fmt_mean_sd(&xs, fmt), ds.len())
                }
                _ => fmt_mean_sd(&xs, fmt),
            }
        };
        let p = |x: f64| format!("{:.1} %", 100.0 * x);
        let t = |x: f64| format!("{x:.2} s");
        let _ = writeln!(
            s,
            "| **{v}** | mean ± sd | {} | {} | {} | {} | {} | {} | {} |",
            col(&|d| Some(d.success_rate), &p),
            col(&|d| Some(d.success_rate_2deg), &p),
            col(&|d| Some(d.never_settled as f64), &|x| format!("{x:.1}")),
            col(&|d| d.settling_time_median, &t),
            col(&|d| d.settling_time_p95, &t),
            col(&|d| d.u_mean_abs_mean, &fmt_u),
            col(&|d| d.u_tv_mean, &|x| format!("{x:.2} /s")),
        );
        for e in entries.iter().filter(|e| &e.variant == v) {
            if let Some(d) = e.result.as_ref().and_then(dep) {
                let _ = writeln!(
                    s,
                    "| {v} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    e.seed,
                    pct(d.success_rate),
                    pct(d.success_rate_2deg),
                    d.never_settled,
                    secs(d.settling_time_median),
                    secs(d.settling_time_p95),
                    d.u_mean_abs_mean.map_or("—".into(), fmt_u),
                    d.u_tv_mean.map_or("—".into(), |x| format!("{x:.2} /s")),
                );
            }
        }
    }
}

/// The finished runs of variant `v`, in seed order.
fn finished_runs<'a>(entries: &'a [Entry], v: &str) -> Vec<&'a RunResult> {
    entries
        .iter()
        .filter(|e| e.variant == v)
        .filter_map(|e| e.result.as_ref())
        .collect()
}

fn render(plan: &Plan, entries: &[Entry], command: &str, revision: &str, dirty: bool) -> String {
    let ev = &plan.study.evaluation;
    let mut s = String::new();
    let _ = writeln!(s, "# Study: {}", plan.name);
    let _ = writeln!(s);
    if !plan.description.is_empty() {
        let _ = writeln!(s, "{}", plan.description);
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "Generated by `{command}` at git revision `{revision}`{} from `{PLAN_FILE}` ({} jobs, {} external runs). Do not edit: run the command again.",
        if dirty { " (with uncommitted changes)" } else { "" },
        plan.jobs.len(),
        plan.external.len()
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Each run's selected policy (`policy.json`) is evaluated through the FMU on {} Monte Carlo starts (seed {}, not the training evaluation states) and on the nominal state. Success: settled within 3 s, 0.5° floor (and 2° floor); t_s: settling time over the Monte Carlo starts (0.5° floor; \"never\" when too few settle); best return: the mean return of the selected policy in its training evaluation (and its episode); mean abs u and TV(u): the command's steady-state size (fraction of full authority) and total variation per second over 5–10 s, means over the Monte Carlo starts; wall time: the training's, summed over the attempts that ended (from `jobs/`).{}",
        ev.mc_runs,
        ev.mc_seed,
        if ev.controller_delay > 0 {
            format!(" Every evaluation delays the controller by {} communication steps (as `rsddpg evaluate --controller-delay {}`).", ev.controller_delay, ev.controller_delay)
        } else {
            String::new()
        }
    );
    let _ = writeln!(s);
    render_variants(&mut s, plan);
    let _ = writeln!(s);
    let _ = writeln!(s, "Mean ± sd over seeds:");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| variant | seeds | success (0.5°) | success (2°) | median t_s | p95 t_s | nominal t_s | mean abs u | TV(u) | best return | wall time |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for v in &plan.variants {
        let rs = finished_runs(entries, v);
        let planned = entries.iter().filter(|e| &e.variant == v).count();
        if rs.is_empty() {
            let _ = writeln!(
                s,
                "| {v} | 0 of {planned} | — | — | — | — | — | — | — | — | — |"
            );
            continue;
        }
        let finite = |f: &dyn Fn(&RunResult) -> Option<f64>| -> (Vec<f64>, usize) {
            let xs: Vec<f64> = rs
                .iter()
                .filter_map(|r| f(r))
                .filter(|x| x.is_finite())
                .collect();
            let n = xs.len();
            (xs, n)
        };
        let times = |f: &dyn Fn(&RunResult) -> Option<f64>| -> String {
            let (xs, n) = finite(f);
            let body = fmt_mean_sd(&xs, |t| format!("{t:.2}"));
            if n == rs.len() {
                format!("{body} s")
            } else if n == 0 {
                "never".into()
            } else {
                format!("{body} s ({n} of {} seeds)", rs.len())
            }
        };
        let succ: Vec<f64> = rs.iter().map(|r| r.mc.success_rate).collect();
        let succ2: Vec<f64> = rs.iter().map(|r| r.mc.success_rate_2deg).collect();
        let (ret, _) = finite(&|r| r.best_return);
        let (wall, nw) = finite(&|r| r.wall_seconds);
        let _ = writeln!(
            s,
            "| {v} | {}{} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            if rs.len() < planned {
                format!(" of {planned}")
            } else {
                String::new()
            },
            fmt_mean_sd(&succ, |x| format!("{:.1}", 100.0 * x)) + " %",
            fmt_mean_sd(&succ2, |x| format!("{:.1}", 100.0 * x)) + " %",
            times(&|r| r.mc.settling_time_median),
            times(&|r| r.mc.settling_time_p95),
            times(&|r| r.nominal.settling_time_median),
            smooth(&rs, &|r| r.mc.u_mean_abs_mean, &fmt_u),
            smooth(&rs, &|r| r.mc.u_tv_mean, &|x| format!("{x:.2} /s")),
            fmt_mean_sd(&ret, |x| format!("{x:.1}")),
            if nw == 0 {
                "—".into()
            } else {
                fmt_mean_sd(&wall, |x| format!("{x:.1}")) + " s"
            },
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "![per-variant success and median t_s, one point per seed](study.png)"
    );
    render_robustness(&mut s, plan, entries);
    render_deployment(&mut s, plan, entries);
    let _ = writeln!(s);
    let _ = writeln!(s, "## Runs");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| variant | seed | job | success (0.5°) | success (2°) | never settled | median t_s | p95 t_s | nominal t_s | mean abs u | TV(u) | max abs π(0) | best return (episode) | episodes | wall time | run folder |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for e in entries {
        let folder = &e.rel;
        match &e.result {
            Some(r) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | `{folder}` |",
                    e.variant,
                    e.seed,
                    e.source,
                    pct(r.mc.success_rate),
                    pct(r.mc.success_rate_2deg),
                    r.mc.never_settled,
                    secs(r.mc.settling_time_median),
                    secs(r.mc.settling_time_p95),
                    secs(r.nominal.settling_time_median),
                    r.mc.u_mean_abs_mean.map_or("—".into(), fmt_u),
                    r.mc.u_tv_mean.map_or("—".into(), |x| format!("{x:.2} /s")),
                    fmt_u(r.u_at_setpoint),
                    best_return_cell(r.best_return, r.best_episode),
                    r.episodes,
                    wall_cell(r.wall_seconds),
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | missing | | | | | | | | | | | | `{folder}` |",
                    e.variant, e.seed, e.source
                );
            }
        }
    }
    render_missing(&mut s, entries);
    s
}

/// The `## Variants` list: what each variant trains (or that it is
/// external).
pub(super) fn render_variants(s: &mut String, plan: &Plan) {
    let _ = writeln!(s, "## Variants");
    let _ = writeln!(s);
    let base = if plan.study.set.is_empty() {
        String::new()
    } else {
        format!(", with {}", fmt_set(&plan.study.set))
    };
    for v in &plan.study.variants {
        let what = if v.runs.is_some() {
            "external runs, summarised as they are".to_owned()
        } else {
            let preset = v.preset.as_deref().unwrap_or(&plan.study.preset);
            let mut w = format!("`{preset}`{base}");
            if !v.set.is_empty() {
                w.push_str(&format!(", {}", fmt_set(&v.set)));
            }
            match plan.study.episodes {
                Some(e) => format!("{w}; {e} episodes"),
                None => w,
            }
        };
        let desc = if v.description.is_empty() {
            String::new()
        } else {
            format!("{} — ", v.description)
        };
        let _ = writeln!(s, "- **{}**: {desc}{what}", v.name);
    }
}

/// The closing lines: every job complete, or the missing runs and how to
/// finish them.
pub(super) fn render_missing<R>(s: &mut String, entries: &[Entry<R>]) {
    let missing: Vec<&Entry<R>> = entries.iter().filter(|e| e.result.is_none()).collect();
    let _ = writeln!(s);
    if missing.is_empty() {
        let _ = writeln!(s, "Every job is complete.");
    } else {
        let _ = writeln!(s, "## Missing ({} of {})", missing.len(), entries.len());
        let _ = writeln!(s);
        for e in missing {
            let _ = writeln!(
                s,
                "- {} seed{} ({}): {}",
                e.variant,
                e.seed,
                e.source,
                e.missing.as_deref().unwrap_or("missing")
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Run them with `rsddpg study run DIR --jobs N` (or `--index I`), then summarise again."
        );
    }
}

/// The robustness table (inertia scenario, inertia sweep), when the study
/// evaluates them: per variant mean ± sd over seeds, then per seed.
fn render_robustness(s: &mut String, plan: &Plan, entries: &[Entry]) {
    let ev = &plan.study.evaluation;
    if ev.inertia_draws.is_none() && ev.sweep_runs.is_none() {
        return;
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "## Robustness to inertia");
    let _ = writeln!(s);
    let mut what = Vec::new();
    if let Some(n) = ev.inertia_draws {
        what.push(format!(
            "**inertia**: the nominal start with I ×0.5, ×1.5, ×2, ×3 and {n} random ±50 % per-axis draws (seed {}): the share of these {} cases that succeed (0.5° floor, 3 s)",
            ev.mc_seed,
            4 + n
        ));
    }
    if let Some(n) = ev.sweep_runs {
        what.push(format!(
            "**sweep**: Ixx = Iyy and Izz each scaled 0.5, 1, 1.5, 2, 2.5, 3 (36 points), {n} Monte Carlo starts per point (seed {}): Monte Carlo success (0.5°) averaged over the points, and at the worst point",
            ev.mc_seed
        ));
    }
    let _ = writeln!(s, "{}.", what.join("; "));
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| variant | seed | inertia cases | sweep mean | sweep worst point |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    let cell = |r: &RunResult| {
        (
            r.inertia.as_ref().map(|i| i.success_rate),
            r.sweep_success(),
        )
    };
    for v in &plan.variants {
        let rs = finished_runs(entries, v);
        let inertia: Vec<f64> = rs.iter().filter_map(|r| cell(r).0).collect();
        let mean: Vec<f64> = rs.iter().filter_map(|r| cell(r).1.map(|x| x.0)).collect();
        let worst: Vec<f64> = rs.iter().filter_map(|r| cell(r).1.map(|x| x.1)).collect();
        let p = |xs: &[f64]| {
            if xs.is_empty() {
                "—".into()
            } else {
                fmt_mean_sd(xs, |x| format!("{:.1}", 100.0 * x)) + " %"
            }
        };
        let _ = writeln!(
            s,
            "| **{v}** | mean ± sd | {} | {} | {} |",
            p(&inertia),
            p(&mean),
            p(&worst)
        );
        for e in entries.iter().filter(|e| &e.variant == v) {
            if let Some(r) = &e.result {
                let (i, sw) = cell(r);
                let _ = writeln!(
                    s,
                    "| {v} | {} | {} | {} | {} |",
                    e.seed,
                    i.map_or("—".into(), pct),
                    sw.map_or("—".into(), |x| pct(x.0)),
                    sw.map_or("—".into(), |x| pct(x.1)),
                );
            }
        }
    }
}

/// `key = value` pairs of a config override map.
pub(super) fn fmt_set(m: &serde_json::Map<String, serde_json::Value>) -> String {
    m.iter()
        .map(|(k, v)| format!("`{k} = {v}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn write_csv(path: &Path, entries: &[Entry]) -> Result<()> {
    let opt = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map_or(String::new(), |v| v.to_string())
    };
    let mut s = String::from(
        "variant,seed,job,status,mc_success,mc_success_2deg,mc_never_settled,mc_settling_median,mc_settling_p95,nominal_settling,u_at_setpoint,inertia_success,sweep_success_mean,sweep_success_worst,best_return,best_episode,episodes,wall_seconds,mc_u_mean_abs,mc_u_tv,deployment_success,deployment_success_2deg,deployment_settling_median,deployment_settling_p95,deployment_u_mean_abs,deployment_u_tv\n",
    );
    for e in entries {
        match &e.result {
            Some(r) => {
                let d = r.deployment.as_ref();
                let _ = writeln!(
                    s,
                    "{},{},{},complete,{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    e.variant,
                    e.seed,
                    e.source,
                    r.mc.success_rate,
                    r.mc.success_rate_2deg,
                    r.mc.never_settled,
                    opt(r.mc.settling_time_median),
                    opt(r.mc.settling_time_p95),
                    opt(r.nominal.settling_time_median),
                    r.u_at_setpoint,
                    opt(r.inertia.as_ref().map(|i| i.success_rate)),
                    opt(r.sweep_success().map(|x| x.0)),
                    opt(r.sweep_success().map(|x| x.1)),
                    opt(r.best_return),
                    r.best_episode.map_or(String::new(), |x| x.to_string()),
                    r.episodes,
                    opt(r.wall_seconds),
                    opt(r.mc.u_mean_abs_mean),
                    opt(r.mc.u_tv_mean),
                    opt(d.map(|d| d.success_rate)),
                    opt(d.map(|d| d.success_rate_2deg)),
                    opt(d.and_then(|d| d.settling_time_median)),
                    opt(d.and_then(|d| d.settling_time_p95)),
                    opt(d.and_then(|d| d.u_mean_abs_mean)),
                    opt(d.and_then(|d| d.u_tv_mean)),
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "{},{},{},missing,,,,,,,,,,,,,,,,,,,,,,",
                    e.variant, e.seed, e.source
                );
            }
        }
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// A chart on a bitmap with f64 axes.
type Panel<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// What drawing on a bitmap fails with.
type PanelError<'b> = DrawingAreaErrorKind<<BitMapBackend<'b> as DrawingBackend>::ErrorType>;

/// A panel of the study figure: `variants.0` variants on x (labelled by
/// `variants.1`), 0..`ymax` on y.
fn study_panel<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    variants: (usize, &dyn Fn(&f64) -> String),
    ymax: f64,
    y_desc: &str,
) -> Result<Panel<'a, 'b>, PanelError<'b>> {
    let (n, label) = variants;
    let mut c = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .caption(caption, ("sans-serif", 16))
        .build_cartesian_2d(-0.6f64..(n as f64 - 0.4), 0f64..ymax)?;
    c.configure_mesh()
        .x_labels(n + 1)
        .x_label_formatter(label)
        .disable_x_mesh()
        .y_desc(y_desc)
        .label_style(("sans-serif", 13))
        .draw()?;
    Ok(c)
}

/// The captions and time scale of the study figure.
pub(super) struct FigureLook<'a> {
    /// The success panel's caption.
    pub(super) success: &'a str,
    /// The settling panel's caption.
    pub(super) settling: &'a str,
    /// The settling axis reaches at least this, s (the success time).
    pub(super) t_min: f64,
}

impl FigureLook<'static> {
    /// The quadrotor's: two floors, 3 s.
    pub(super) const QUADROTOR: FigureLook<'static> = FigureLook {
        success: "Monte Carlo success (● 0.5° floor, ○ 2° floor)",
        settling: "Monte Carlo median t_s (0.5° floor; × at the top: never)",
        t_min: 3.0,
    };
}

/// A point of the study figure: (success, second success (a hollow
/// circle), median t_s) of one run.
pub(super) type FigurePoint = (f64, Option<f64>, Option<f64>);

/// Two panels: Monte Carlo success (filled; a second success, e.g. the 2°
/// floor, hollow) and median t_s (a cross at the top: never settled), one
/// point per seed, variants on x; `refs` (name, success, median t_s): a
/// horizontal line each across both panels (the baselines).
pub(super) fn figure<R>(
    path: &Path,
    plan: &Plan,
    entries: &[Entry<R>],
    look: &FigureLook<'_>,
    point: &dyn Fn(&R) -> FigurePoint,
    refs: &[(String, FigurePoint)],
) -> Result<()> {
    rsddpg_eval::plot::init_font()?;
    let n = plan.variants.len().max(1);
    let width = (220 * n as u32).clamp(700, 1800);
    let root = BitMapBackend::new(path, (width, 760)).into_drawing_area();
    let pe = |e: String| anyhow::anyhow!("drawing {}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| pe(e.to_string()))?;
    let root = root
        .titled(
            &format!("Study {}: one point per seed", plan.name),
            ("sans-serif", 22),
        )
        .map_err(|e| pe(e.to_string()))?;
    let panels = root.split_evenly((2, 1));
    let x_of = |e: &Entry<R>| {
        let vi = plan
            .variants
            .iter()
            .position(|v| v == &e.variant)
            .unwrap_or(0);
        let seeds: Vec<u64> = entries
            .iter()
            .filter(|x| x.variant == e.variant)
            .map(|x| x.seed)
            .collect();
        let k = seeds.iter().position(|s| *s == e.seed).unwrap_or(0);
        let m = seeds.len().max(1);
        vi as f64
            + if m > 1 {
                -0.25 + 0.5 * k as f64 / (m - 1) as f64
            } else {
                0.0
            }
    };
    let label = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-9 && i >= 0.0 {
            plan.variants.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let variant_color = |e: &Entry<R>| {
        let vi = plan
            .variants
            .iter()
            .position(|v| v == &e.variant)
            .unwrap_or(0);
        rsddpg_eval::plot::color(vi)
    };
    let finished = || {
        entries
            .iter()
            .filter_map(|e| Some((e, point(e.result.as_ref()?))))
    };
    let (xlo, xhi) = (-0.6f64, n as f64 - 0.4);
    let ref_color = |i: usize| [BLACK, RGBColor(120, 120, 120), RED][i % 3];
    let mut c = study_panel(&panels[0], look.success, (n, &label), 105.0, "success, %")
        .map_err(|e| pe(e.to_string()))?;
    for (e, (ok, ok2, _)) in finished() {
        let (col, x) = (variant_color(e), x_of(e));
        c.draw_series([Circle::new((x, 100.0 * ok), 6, col.filled())])
            .map_err(|e| pe(e.to_string()))?;
        if let Some(ok2) = ok2 {
            c.draw_series([Circle::new((x, 100.0 * ok2), 6, col.stroke_width(2))])
                .map_err(|e| pe(e.to_string()))?;
        }
    }
    for (i, (name, (ok, _, _))) in refs.iter().enumerate() {
        let col = ref_color(i);
        c.draw_series([PathElement::new(
            vec![(xlo, 100.0 * ok), (xhi, 100.0 * ok)],
            col.stroke_width(1),
        )])
        .map_err(|e| pe(e.to_string()))?
        .label(name.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(1)));
    }
    if !refs.is_empty() {
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| pe(e.to_string()))?;
    }
    let tmax = finished()
        .filter_map(|(_, (_, _, t))| t)
        .chain(refs.iter().filter_map(|(_, (_, _, t))| *t))
        .filter(|t| t.is_finite())
        .fold(look.t_min, f64::max)
        * 1.15;
    let mut c = study_panel(
        &panels[1],
        look.settling,
        (n, &label),
        tmax,
        "median t_s, s",
    )
    .map_err(|e| pe(e.to_string()))?;
    for (e, (_, _, t)) in finished() {
        let (col, x) = (variant_color(e), x_of(e));
        match t.filter(|t| t.is_finite()) {
            Some(t) => c
                .draw_series([Circle::new((x, t), 6, col.filled())])
                .map(|_| ()),
            None => c
                .draw_series([Cross::new((x, tmax * 0.97), 7, col.stroke_width(2))])
                .map(|_| ()),
        }
        .map_err(|e| pe(e.to_string()))?;
    }
    for (i, (_, (_, _, t))) in refs.iter().enumerate() {
        if let Some(t) = t.filter(|t| t.is_finite()) {
            c.draw_series([PathElement::new(
                vec![(xlo, t), (xhi, t)],
                ref_color(i).stroke_width(1),
            )])
            .map_err(|e| pe(e.to_string()))?;
        }
    }
    root.present().map_err(|e| pe(e.to_string()))?;
    rsddpg_eval::plot::compress_png(path)?;
    Ok(())
}
