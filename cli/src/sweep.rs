//! `rsddpg sweep`: robustness to a plant parameter, a Monte Carlo at every
//! value.
//!
//! - `--param NAME --values LIST` (any task, `--task FILE`; the built-in
//!   quadrotor task without it): the task's Monte Carlo evaluation (as
//!   `rsddpg evaluate --task`: its nominal case and `--runs` starts over
//!   its initial states and setpoints, the same starts at every value) with
//!   the FMU parameter NAME set to each value. Writes `sweep.csv` (one row
//!   per value), `sweep.json` (the task summaries) and `sweep.png` (success
//!   and median settling time against the value).
//! - without `--param`: the quadrotor's inertia-uncertainty grid of SPEC §4
//!   — a Monte Carlo at every (Ixx = Iyy scale, Izz scale), written as a
//!   CSV and a heatmap PNG of success rate and median settling time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use rsddpg_eval::plot::{color, Figure, Panel, Series};
use rsddpg_eval::{evaluate_task, EvalError, TaskSummary};
use rsddpg_harness::Env;

use crate::task;

/// Arguments of `rsddpg sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// pd, cascade, zero, or a policy JSON file (with --task: zero, one of
    /// the task's baselines, or a policy trained on the task).
    #[arg(long, value_name = "POLICY.json|pd|cascade")]
    pub controller: String,
    /// The FMU parameter to sweep (a Monte Carlo of the task at each of
    /// --values); without it, the quadrotor's inertia grid.
    #[arg(long, value_name = "NAME", requires = "values", conflicts_with_all = ["ixx_iyy_scales", "izz_scales"])]
    pub param: Option<String>,
    /// The values of --param, comma-separated, in the parameter's units.
    #[arg(
        long,
        value_name = "LIST",
        requires = "param",
        allow_hyphen_values = true
    )]
    pub values: Option<String>,
    /// Scales of Ixx and Iyy (together), comma-separated.
    #[arg(long, value_name = "LIST", default_value = "0.5,1,1.5,2,2.5,3")]
    pub ixx_iyy_scales: String,
    /// Scales of Izz, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "0.5,1,1.5,2,2.5,3")]
    pub izz_scales: String,
    /// Monte Carlo runs per grid point (the same initial states at every point).
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Seed of the initial states.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// FMU parameter override for every run (repeatable); the scales
    /// multiply an overridden inertia.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Output folder: sweep.csv and sweep.png (with --param also
    /// sweep.json).
    #[arg(long, value_name = "DIR", default_value = "sweep")]
    pub out: PathBuf,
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

/// Parses "0.5,1,2" into numbers.
pub fn parse_list(s: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .map(|x| {
            x.parse::<f64>()
                .with_context(|| format!("{x:?} in {s:?} is not a number"))
        })
        .collect::<Result<_>>()?;
    if v.is_empty() {
        bail!("empty list {s:?}");
    }
    Ok(v)
}

/// Runs `rsddpg sweep`: `--param` on any task; without it the task's
/// extension's grid (the quadrotor's inertia).
pub fn run(args: Args) -> Result<()> {
    if let Some(name) = &args.param {
        return run_param(&args, name);
    }
    let loaded = task::load(args.task.task.as_deref(), args.fmu.as_deref())?;
    match loaded.extension {
        Some(ext) => ext.sweep(&args, &loaded),
        None => bail!(
            "task {} has no grid of its own; sweep one of its FMU parameters with --param NAME --values LIST",
            loaded.task.name
        ),
    }
}

/// One value of a parameter sweep and the task's evaluation there.
type SweepRow = (f64, TaskSummary);

/// `rsddpg sweep --param NAME --values LIST`: the task's Monte Carlo at
/// every value of the FMU parameter `name` (module docs).
fn run_param(args: &Args, name: &str) -> Result<()> {
    let loaded = task::load(args.task.task.as_deref(), args.fmu.as_deref())?;
    let values = parse_list(args.values.as_deref().unwrap_or_default()).context("--values")?;
    let base = args
        .set
        .iter()
        .map(|s| crate::simulate::parse_set(s))
        .collect::<Result<Vec<_>, _>>()?;
    if base.iter().any(|(n, _)| n == name) {
        bail!("--set {name}=… and --param {name}: sweep the parameter or fix it, not both");
    }
    // The parameter, checked on one instance before anything runs.
    let info = loaded
        .env()?
        .param_info(name)
        .map_err(|e| anyhow!("--param {name}: {e}"))?;
    for &v in &values {
        let outside = info.min.is_some_and(|m| v < m) || info.max.is_some_and(|m| v > m);
        if !v.is_finite() || outside || (!info.real && v.fract() != 0.0) {
            bail!(
                "--values: {v} is not a value of {name} ({}, declared range [{}, {}])",
                if info.real { "Real" } else { "whole numbers" },
                info.min.map_or("-inf".into(), |m| m.to_string()),
                info.max.map_or("inf".into(), |m| m.to_string()),
            );
        }
    }
    let ctrl_name = loaded.controller(&args.controller)?.name().to_owned();
    let invalid = |e: anyhow::Error| EvalError::Invalid(format!("{e:#}"));
    let start = Instant::now();
    let mut rows: Vec<SweepRow> = Vec::new();
    for &v in &values {
        let mut params = base.clone();
        params.push((name.to_owned(), v));
        let protocol = loaded.protocol(params);
        let ev = evaluate_task(
            &protocol,
            args.seed,
            args.runs,
            loaded.workers(args.jobs),
            &|_| false,
            || loaded.env().map_err(invalid),
            || loaded.controller(&args.controller).map_err(invalid),
        )
        .with_context(|| format!("evaluating {ctrl_name} at {name} = {v}"))?;
        rows.push((
            v,
            TaskSummary::new(&loaded.task.name, &ctrl_name, &protocol, &ev),
        ));
    }
    eprintln!(
        "{} runs in {:.1} s",
        values.len() * (args.runs + 1),
        start.elapsed().as_secs_f64()
    );
    let secs = |x: Option<f64>| x.map_or("never".into(), |t| format!("{t:.3} s"));
    let num = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.4}"));
    let err = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.3e}"));
    println!("{name:>14}  success  median_t_s  p95_t_s  tracking_error  mean_abs_u  TV(u)");
    for (v, m) in &rows {
        println!(
            "{v:>14}  {:>6}  {:>10}  {:>7}  {:>14}  {:>10}  {}",
            m.success_rate
                .map_or("—".into(), |r| format!("{:.1}%", 100.0 * r)),
            secs(m.settling_time_median),
            secs(m.settling_time_p95),
            err(m.tracking_error_median),
            num(m.u_mean_abs_mean),
            m.u_tv_mean.map_or("—".into(), |x| format!("{x:.3} /s")),
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let csv = args.out.join("sweep.csv");
    let json = args.out.join("sweep.json");
    let png = args.out.join("sweep.png");
    write_param_csv(&csv, name, args.seed, &rows)?;
    let summaries: Vec<&TaskSummary> = rows.iter().map(|(_, m)| m).collect();
    let mut text = serde_json::to_string_pretty(&summaries)?;
    text.push('\n');
    std::fs::write(&json, text).with_context(|| format!("writing {}", json.display()))?;
    plot_param(&png, name, &ctrl_name, &loaded, args.runs, &rows)?;
    eprintln!(
        "wrote {}, {} and {}",
        csv.display(),
        json.display(),
        png.display()
    );
    Ok(())
}

/// One row per value: param, value, runs, seed, success, never_settled,
/// diverged, settling_median, settling_p95, nominal_settling,
/// tracking_error_median, u_mean_abs, u_tv (an empty field where a value
/// is undefined or infinite).
fn write_param_csv(path: &Path, name: &str, seed: u64, rows: &[SweepRow]) -> Result<()> {
    let opt = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map_or(String::new(), |v| v.to_string())
    };
    let mut s = String::from(
        "param,value,runs,seed,success,never_settled,diverged,settling_median,settling_p95,nominal_settling,tracking_error_median,u_mean_abs,u_tv\n",
    );
    for (v, m) in rows {
        let _ = writeln!(
            s,
            "{name},{v},{},{seed},{},{},{},{},{},{},{},{},{}",
            m.runs,
            opt(m.success_rate),
            m.never_settled,
            m.diverged,
            opt(m.settling_time_median),
            opt(m.settling_time_p95),
            opt(m.nominal.settling_time),
            opt(m.tracking_error_median),
            opt(m.u_mean_abs_mean),
            opt(m.u_tv_mean),
        );
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Success and median t_s against the value (a value whose median never
/// settles has no t_s point), the success time as a reference line.
fn plot_param(
    path: &Path,
    name: &str,
    ctrl: &str,
    loaded: &task::Loaded,
    runs: usize,
    rows: &[SweepRow],
) -> Result<()> {
    let t = &loaded.task;
    let success: Vec<(f64, f64)> = rows
        .iter()
        .map(|(v, m)| (*v, 100.0 * m.success_rate.unwrap_or(f64::NAN)))
        .collect();
    let median: Vec<(f64, f64)> = rows
        .iter()
        .map(|(v, m)| (*v, m.settling_time_median.unwrap_or(f64::NAN)))
        .collect();
    let t_top = median
        .iter()
        .map(|p| p.1)
        .filter(|t| t.is_finite())
        .fold(t.success.time, f64::max);
    let panels = vec![
        Panel {
            title: format!(
                "Monte Carlo success (settled within {} s, floor {})",
                t.success.time, t.success.floor
            ),
            y_label: "success, %".into(),
            series: vec![Series::new(ctrl, success, color(0))],
            y_range: Some((0.0, 105.0)),
            ..Panel::default()
        },
        Panel {
            title:
                "Monte Carlo median settling time (a value whose median never settles is left out)"
                    .into(),
            y_label: "median t_s, s".into(),
            y_range: Some((0.0, 1.1 * t_top)),
            series: vec![Series::new(ctrl, median, color(0))],
            hlines: vec![(t.success.time, "success time".into())],
            ..Panel::default()
        },
    ];
    Figure::new(
        format!(
            "{ctrl} on {}: {runs} Monte Carlo starts at each {name}",
            t.name
        ),
        name,
        panels,
    )
    .draw(path)?;
    Ok(())
}
