//! The quadrotor's study summary (`rsddpg study summarize` on a study of
//! the quadrotor's task): every finished run's policy evaluated through the
//! FMU on the Monte Carlo scenario (`evaluation.mc_runs` starts from
//! `evaluation.mc_seed`, not the training evaluation states) and the
//! nominal one, with the inertia scenario, the inertia sweep grid
//! (`inertia_draws`, `sweep_runs`: a robustness table) and the deployment
//! scenario (`deployment`: docs/spec.md §4 "The real loop") when the study
//! asks; `controller_delay` delays the controller in every evaluation.
//! Cached in `DIR/eval/<variant>/seed<k>/<scenario>.json`, keyed on the
//! policy file's hash and the protocol. Every table reports the command's
//! smoothness beside the settling (mean |u| and TV(u)/s over 5–10 s).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use rsddpg_controller::policy::PolicyFile;
use rsddpg_quadrotor::sweep::{run_sweep, SweepOptions, SweepPoint};
use rsddpg_quadrotor::{
    fmu::evaluate, ControllerSource, FmuPlant, Scenario, ScenarioOptions, Summary,
};
use rsddpg_trainer::train::files;
use serde::{Deserialize, Serialize};

use crate::study::fnv1a64;
use crate::study::job::{self, JobRecord};
use crate::study::plan::{Evaluation, Plan};
use crate::study::summarize::{
    best_return_cell, cached_as, collect_entries, figure, finite_of, fmt_mean_sd, fmt_u, pct,
    render_header, render_missing, render_variants, revision, secs, sort_entries, variant_table,
    wall_cell, write_study_md, Args, FigureLook, Key, EVAL_DIR,
};
use crate::task::Loaded;

/// The study figure's captions: two floors, 3 s.
const FIGURE_LOOK: FigureLook<'static> = FigureLook {
    success: "Monte Carlo success (● 0.5° floor, ○ 2° floor)",
    settling: "Monte Carlo median t_s (0.5° floor; × at the top: never)",
    t_min: 3.0,
};

/// A study run with its evaluation.
type Entry<R = RunResult> = crate::study::summarize::Entry<R>;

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

#[derive(Debug)]
pub(crate) struct RunResult {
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
/// `rsddpg study summarize` of a study on the quadrotor's task: its
/// scenarios (Monte Carlo, nominal; inertia, the inertia sweep and
/// deployment when the study's evaluation asks), cached per run.
pub fn summarize(args: &Args, plan: &Plan, loaded: &Loaded, command: &str) -> Result<()> {
    let dir = args.dir.clone();
    let path = &loaded.fmu_path;
    let fmu = FmuPlant::open_fmu(path).with_context(|| format!("opening {}", path.display()))?;
    let ev = &plan.study.evaluation;

    // 1. Every run and its state.
    let mut entries: Vec<Entry> = collect_entries(plan, &dir);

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
    sort_entries(plan, &mut entries);

    // 3. Outputs.
    write_csv(&dir.join("study.csv"), &entries)?;
    let fig = dir.join("study.png");
    figure(
        &fig,
        plan,
        &entries,
        &FIGURE_LOOK,
        &|r: &RunResult| {
            (
                r.mc.success_rate,
                Some(r.mc.success_rate_2deg),
                r.mc.settling_time_median,
            )
        },
        &[],
    )?;
    let (revision, dirty) = revision(&dir);
    let md = render(plan, &entries, command, &revision, dirty);
    write_study_md(&dir, &md, &entries, None)?;
    Ok(())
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
    render_header(&mut s, plan, command, revision, dirty);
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
    let headers = [
        "success (0.5°)",
        "success (2°)",
        "median t_s",
        "p95 t_s",
        "nominal t_s",
        "mean abs u",
        "TV(u)",
        "best return",
        "wall time",
    ];
    variant_table(&mut s, plan, entries, &headers, &|rs: &[&RunResult]| {
        let times = |f: &dyn Fn(&RunResult) -> Option<f64>| -> String {
            let xs = finite_of(rs, f);
            let body = fmt_mean_sd(&xs, |t| format!("{t:.2}"));
            if xs.len() == rs.len() {
                format!("{body} s")
            } else if xs.is_empty() {
                "never".into()
            } else {
                format!("{body} s ({} of {} seeds)", xs.len(), rs.len())
            }
        };
        let succ: Vec<f64> = rs.iter().map(|r| r.mc.success_rate).collect();
        let succ2: Vec<f64> = rs.iter().map(|r| r.mc.success_rate_2deg).collect();
        let ret = finite_of(rs, &|r| r.best_return);
        let wall = finite_of(rs, &|r| r.wall_seconds);
        vec![
            fmt_mean_sd(&succ, |x| format!("{:.1}", 100.0 * x)) + " %",
            fmt_mean_sd(&succ2, |x| format!("{:.1}", 100.0 * x)) + " %",
            times(&|r| r.mc.settling_time_median),
            times(&|r| r.mc.settling_time_p95),
            times(&|r| r.nominal.settling_time_median),
            smooth(rs, &|r| r.mc.u_mean_abs_mean, &fmt_u),
            smooth(rs, &|r| r.mc.u_tv_mean, &|x| format!("{x:.2} /s")),
            fmt_mean_sd(&ret, |x| format!("{x:.1}")),
            if wall.is_empty() {
                "—".into()
            } else {
                fmt_mean_sd(&wall, |x| format!("{x:.1}")) + " s"
            },
        ]
    });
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
