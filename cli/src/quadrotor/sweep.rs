//! `rsddpg sweep` on the quadrotor's task without `--param`: the inertia
//! uncertainty grid of docs/spec.md §4, a Monte Carlo at every (Ixx = Iyy
//! scale, Izz scale), written as `sweep.csv` and a heatmap `sweep.png` of
//! success rate and median settling time.

use std::time::Instant;

use anyhow::{Context, Result};
use rsddpg_quadrotor::scenario::parse_override;
use rsddpg_quadrotor::sweep::{plot_sweep, run_sweep, write_sweep_csv, SweepOptions};
use rsddpg_quadrotor::{ControllerSource, FmuPlant};

use crate::sweep::{parse_list, Args};
use crate::task::Loaded;

/// The quadrotor's inertia grid (SPEC §4).
pub fn run(args: &Args, loaded: &Loaded) -> Result<()> {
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
    let fmu = &loaded.fmu;
    let start = Instant::now();
    let points = run_sweep(
        &opts,
        loaded.workers(args.jobs),
        || FmuPlant::new(fmu),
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
