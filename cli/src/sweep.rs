//! `rsddpg sweep`: the inertia-uncertainty grid of SPEC §4 through the FMU —
//! a Monte Carlo at every (Ixx = Iyy scale, Izz scale), written as a CSV and
//! a heatmap PNG of success rate and median settling time.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use rsddpg_eval::scenario::parse_override;
use rsddpg_eval::sweep::{plot_sweep, run_sweep, write_sweep_csv, SweepOptions};
use rsddpg_eval::{ControllerSource, FmuPlant};

use crate::fmu_path;

/// Arguments of `rsddpg sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// pd, cascade, zero, or a policy JSON file.
    #[arg(long, value_name = "POLICY.json|pd|cascade")]
    pub controller: String,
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
    /// Output folder: sweep.csv and sweep.png.
    #[arg(long, value_name = "DIR", default_value = "sweep")]
    pub out: PathBuf,
    /// Parallel plants (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// The FMU (default: target/fmu/QuadrotorAttitude.fmu, built if missing).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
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

/// Runs `rsddpg sweep`.
pub fn run(args: Args) -> Result<()> {
    let opts = SweepOptions {
        ixx_iyy_scales: parse_list(&args.ixx_iyy_scales)?,
        izz_scales: parse_list(&args.izz_scales)?,
        runs: args.runs,
        seed: args.seed,
        overrides: args
            .set
            .iter()
            .map(|s| parse_override(s))
            .collect::<Result<_, _>>()?,
    };
    let ctrl = ControllerSource::from_spec(&args.controller)
        .with_context(|| format!("loading controller {:?}", args.controller))?;
    let path = fmu_path::resolve(args.fmu.as_deref())?;
    let fmu = fmu_path::open(&path)?;
    let start = Instant::now();
    let points = run_sweep(
        &opts,
        args.jobs,
        || FmuPlant::new(&fmu),
        || Ok(ctrl.build()),
    )?;
    let n = points.len() * opts.runs;
    eprintln!("{n} runs in {:.1} s", start.elapsed().as_secs_f64());
    println!("ixx_iyy_scale  izz_scale  success  success_2deg  median_t_s");
    for p in &points {
        println!(
            "{:>13}  {:>9}  {:>6.1}%  {:>11.1}%  {}",
            p.ixx_iyy_scale,
            p.izz_scale,
            100.0 * p.success_rate,
            100.0 * p.success_rate_2deg,
            p.settling_time_median
                .map_or("never".into(), |t| format!("{t:.2} s"))
        );
    }
    let csv = args.out.join("sweep.csv");
    let png = args.out.join("sweep.png");
    write_sweep_csv(&csv, &points)?;
    plot_sweep(&png, &ctrl.name(), &opts, &points)?;
    eprintln!("wrote {} and {}", csv.display(), png.display());
    Ok(())
}
