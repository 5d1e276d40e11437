//! The inertia-uncertainty grid of SPEC §4: (Ixx = Iyy scale) × (Izz scale),
//! a Monte Carlo at every point, the same initial states at every point
//! (common random numbers, so differences between cells are the inertia's,
//! not the draw's).

use std::path::Path;

use rsddpg_controller::Controller;

use crate::runner::{run_all, EpisodeOptions, Plant, RunSpec};
use crate::scenario::{base_inertia, monte_carlo_states, with_inertia};
use crate::EvalError;
use rsddpg_eval::metrics::SUCCESS_TIME;
use rsddpg_eval::plot::{heatmaps, Heatmap};
use rsddpg_eval::stats::{finite, median_sorted, percentile_sorted, settling_values};

/// The grid and its Monte Carlo.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOptions {
    /// Scales of Ixx and Iyy (together).
    pub ixx_iyy_scales: Vec<f64>,
    /// Scales of Izz.
    pub izz_scales: Vec<f64>,
    /// Monte Carlo runs per grid point.
    pub runs: usize,
    /// Seed of the initial states.
    pub seed: u64,
    /// FMU parameter overrides for every run (the scales multiply an
    /// overridden inertia).
    pub overrides: Vec<(String, f64)>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            ixx_iyy_scales: vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0],
            izz_scales: vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0],
            runs: 100,
            seed: 0,
            overrides: Vec::new(),
        }
    }
}

/// The result at one grid point.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepPoint {
    /// Ixx = Iyy scale.
    pub ixx_iyy_scale: f64,
    /// Izz scale.
    pub izz_scale: f64,
    /// Runs.
    pub runs: usize,
    /// Success (0.5° floor).
    pub success_rate: f64,
    /// Success (2° floor).
    pub success_rate_2deg: f64,
    /// Median settling time (0.5° floor), s; None if infinite.
    pub settling_time_median: Option<f64>,
    /// 95th percentile, s.
    pub settling_time_p95: Option<f64>,
    /// Runs that never settled.
    pub never_settled: usize,
}

/// Runs the grid; points come back row by row (Ixx = Iyy scale outer).
pub fn run_sweep<E, FE, FC>(
    opts: &SweepOptions,
    workers: usize,
    make_env: FE,
    make_ctrl: FC,
) -> Result<Vec<SweepPoint>, EvalError>
where
    E: Plant,
    FE: Fn() -> Result<E, EvalError> + Sync,
    FC: Fn() -> Result<Box<dyn Controller + Send>, EvalError> + Sync,
{
    if opts.runs == 0 || opts.ixx_iyy_scales.is_empty() || opts.izz_scales.is_empty() {
        return Err(EvalError::Invalid(
            "the sweep needs at least one scale of each kind and one run".into(),
        ));
    }
    if let Some(bad) = opts
        .ixx_iyy_scales
        .iter()
        .chain(&opts.izz_scales)
        .find(|s| !(**s > 0.0 && s.is_finite()))
    {
        return Err(EvalError::Invalid(format!(
            "inertia scale {bad} is not a positive number"
        )));
    }
    let states = monte_carlo_states(opts.seed, opts.runs);
    let base = base_inertia(&opts.overrides);
    let mut grid = Vec::new();
    let mut specs = Vec::new();
    for &a in &opts.ixx_iyy_scales {
        for &z in &opts.izz_scales {
            grid.push((a, z));
            let params = with_inertia(&opts.overrides, base, [a, a, z]);
            specs.extend(states.iter().enumerate().map(|(i, x0)| RunSpec {
                label: format!("I({a},{a},{z}) mc{i}"),
                x0: *x0,
                params: params.clone(),
            }));
        }
    }
    let results = run_all(
        &specs,
        &EpisodeOptions::default(),
        workers,
        &|_| false,
        make_env,
        make_ctrl,
    )?;
    Ok(grid
        .iter()
        .zip(results.chunks(opts.runs))
        .map(|(&(a, z), rs)| {
            let ts = settling_values(rs.iter().map(|r| r.metrics.settling_time));
            let n = rs.len() as f64;
            SweepPoint {
                ixx_iyy_scale: a,
                izz_scale: z,
                runs: rs.len(),
                success_rate: ts.iter().filter(|t| **t <= SUCCESS_TIME).count() as f64 / n,
                success_rate_2deg: rs.iter().filter(|r| r.metrics.success_2deg()).count() as f64
                    / n,
                settling_time_median: finite(median_sorted(&ts)),
                settling_time_p95: finite(percentile_sorted(&ts, 95.0)),
                never_settled: ts.iter().filter(|t| t.is_infinite()).count(),
            }
        })
        .collect())
}

/// Writes the grid as CSV (one row per point; empty settling fields where
/// infinite).
pub fn write_sweep_csv(path: &Path, points: &[SweepPoint]) -> Result<(), EvalError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(EvalError::io(dir))?;
    }
    let mut w = csv::Writer::from_path(path).map_err(EvalError::csv(path))?;
    w.write_record([
        "ixx_iyy_scale",
        "izz_scale",
        "runs",
        "success_rate",
        "success_rate_2deg",
        "settling_time_median",
        "settling_time_p95",
        "never_settled",
    ])
    .map_err(EvalError::csv(path))?;
    let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    for p in points {
        w.write_record([
            p.ixx_iyy_scale.to_string(),
            p.izz_scale.to_string(),
            p.runs.to_string(),
            p.success_rate.to_string(),
            p.success_rate_2deg.to_string(),
            o(p.settling_time_median),
            o(p.settling_time_p95),
            p.never_settled.to_string(),
        ])
        .map_err(EvalError::csv(path))?;
    }
    w.flush().map_err(EvalError::io(path))
}

/// Draws the success-rate and median-settling heatmaps side by side.
pub fn plot_sweep(
    path: &Path,
    controller: &str,
    opts: &SweepOptions,
    points: &[SweepPoint],
) -> Result<(), EvalError> {
    let labels = |v: &[f64]| v.iter().map(|s| format!("×{s}")).collect::<Vec<_>>();
    let cell = |a: f64, z: f64| {
        points
            .iter()
            .find(|p| p.ixx_iyy_scale == a && p.izz_scale == z)
    };
    let grid = |f: &dyn Fn(&SweepPoint) -> Option<f64>| -> Vec<Vec<Option<f64>>> {
        opts.ixx_iyy_scales
            .iter()
            .map(|a| {
                opts.izz_scales
                    .iter()
                    .map(|z| cell(*a, *z).and_then(f))
                    .collect()
            })
            .collect()
    };
    let base = Heatmap {
        title: String::new(),
        x_labels: labels(&opts.izz_scales),
        y_labels: labels(&opts.ixx_iyy_scales),
        x_desc: "Izz scale".into(),
        y_desc: "Ixx = Iyy scale".into(),
        values: Vec::new(),
        range: (0.0, 1.0),
        high_is_good: true,
        format: |v| v.map_or("—".into(), |v| format!("{:.1}%", 100.0 * v)),
    };
    let success = Heatmap {
        title: "success rate (t_s ≤ 3 s, 0.5° floor)".into(),
        values: grid(&|p| Some(p.success_rate)),
        ..base.clone()
    };
    let median = Heatmap {
        title: "median settling time [s] (colour: 0 … 3 s; — never)".into(),
        values: grid(&|p| p.settling_time_median),
        range: (0.0, SUCCESS_TIME),
        high_is_good: false,
        format: |v| v.map_or("—".into(), |v| format!("{v:.2}")),
        ..base
    };
    let runs = points.first().map_or(0, |p| p.runs);
    heatmaps(
        path,
        &format!("Inertia sweep: {controller}, {runs} Monte Carlo runs per cell"),
        &[success, median],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testenv::ToyPlant;
    use rsddpg_controller::quadrotor::Pd;

    #[test]
    fn a_small_grid_runs_and_writes() {
        let opts = SweepOptions {
            ixx_iyy_scales: vec![1.0, 3.0],
            izz_scales: vec![0.5, 1.0, 2.0],
            runs: 4,
            ..Default::default()
        };
        let pts = run_sweep(
            &opts,
            2,
            || Ok(ToyPlant::default()),
            || Ok(Box::new(Pd::default()) as Box<dyn Controller + Send>),
        )
        .unwrap();
        assert_eq!(pts.len(), 6);
        assert_eq!((pts[3].ixx_iyy_scale, pts[3].izz_scale), (3.0, 0.5));
        assert!(pts.iter().all(|p| p.runs == 4));
        assert_eq!(pts[1].success_rate, 1.0);
        let dir = tempfile::tempdir().unwrap();
        write_sweep_csv(&dir.path().join("s.csv"), &pts).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("s.csv"))
                .unwrap()
                .lines()
                .count(),
            7
        );
        plot_sweep(&dir.path().join("s.png"), "pd", &opts, &pts).unwrap();
        assert!(std::fs::metadata(dir.path().join("s.png")).unwrap().len() > 1000);
    }

    #[test]
    fn bad_scales_are_refused() {
        let opts = SweepOptions {
            izz_scales: vec![0.0],
            ..Default::default()
        };
        assert!(run_sweep(
            &opts,
            1,
            || Ok(ToyPlant::default()),
            || Ok(Box::new(Pd::default()) as Box<dyn Controller + Send>)
        )
        .is_err());
    }
}
