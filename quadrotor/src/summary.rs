//! The per-scenario summary (the JSON of `rsddpg evaluate --json`) and the
//! CSV tables of runs and traces.
//!
//! Units: times in s, angles in degrees (`*_deg` and the RMS / peak
//! fields), IAE in rad·s, ITAE in rad·s², effort in s. A settling statistic
//! that is infinite (too many runs never settled) is `null`.
//!
//! The headline fields (`success_rate`, `settling_time_*`) use the
//! scenario's floor (`floor_deg`: 0.5°, or 2° under random disturbance);
//! the `*_2deg` fields always use the 2° floor.
//!
//! Smoothness (every scenario): `u_mean_abs_*` (mean |u| over 5–10 s,
//! fraction of full authority) and `u_tv_*` (total variation of u per
//! second over 5–10 s), each as the median and the mean over runs
//! ([`rsddpg_task::smoothness`]); `null` in summaries written before they
//! existed. The latency scenario adds `groups`: the headline numbers per
//! loop delay.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::runner::RunResult;
use crate::scenario::ScenarioPlan;
use crate::EvalError;
use rsddpg_eval::metrics::{FLOOR_NOISY, SUCCESS_TIME};
use rsddpg_eval::stats::{finite, mean, median_sorted, percentile_sorted, settling_values, sorted};

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// One run in a summary's `cases` list (scenarios with few runs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// The run's label.
    pub label: String,
    /// Settling time with the scenario's floor, s.
    pub settling_time: Option<f64>,
    /// Settling time with the 2° floor, s.
    pub settling_time_2deg: Option<f64>,
    /// Per-axis settling time (φ, θ, ψ), scenario floor, s.
    pub settling_time_axis: [Option<f64>; 3],
    /// Per-axis overshoot (largest excursion past zero opposite to the
    /// start), deg. (Read as 0 from summaries written before it existed.)
    #[serde(default)]
    pub overshoot_deg: [f64; 3],
    /// Success with the scenario's floor.
    pub success: bool,
    /// RMS of ‖η‖ over the after window, deg.
    pub rms_after: f64,
    /// Peak of ‖η‖ over the after window, deg.
    pub peak_after: f64,
    /// IAE, rad·s.
    pub iae: f64,
    /// Effort, s.
    pub effort: f64,
    /// Mean |u| over 5–10 s.
    #[serde(default)]
    pub u_mean_abs: Option<f64>,
    /// Total variation of u over 5–10 s, per second.
    #[serde(default)]
    pub u_tv: Option<f64>,
    /// The run's FMU parameter overrides.
    pub params: Vec<(String, f64)>,
}

/// The headline numbers of one block of a scenario's runs (a latency
/// level), scenario floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    /// The block's label ("20 ms").
    pub label: String,
    /// Its loop delay, s.
    pub loop_delay: f64,
    /// Its number of runs.
    pub runs: usize,
    /// Success rate (scenario floor).
    pub success_rate: f64,
    /// Success rate with the 2° floor.
    pub success_rate_2deg: f64,
    /// Median settling time, s.
    pub settling_time_median: Option<f64>,
    /// 95th percentile of the settling time, s.
    pub settling_time_p95: Option<f64>,
    /// Runs that never settled.
    pub never_settled: usize,
    /// Median over runs of the mean |u| over 5–10 s.
    pub u_mean_abs_median: Option<f64>,
    /// Mean over runs of the mean |u| over 5–10 s.
    pub u_mean_abs_mean: Option<f64>,
    /// Median over runs of the TV of u over 5–10 s, 1/s.
    pub u_tv_median: Option<f64>,
    /// Mean over runs of the TV of u over 5–10 s, 1/s.
    pub u_tv_mean: Option<f64>,
}

/// (median, mean) over runs of a per-run value, the runs without one left
/// out; `None` when none has one.
fn median_mean(values: impl Iterator<Item = Option<f64>>) -> (Option<f64>, Option<f64>) {
    let v = sorted(values.flatten());
    if v.is_empty() {
        return (None, None);
    }
    (finite(median_sorted(&v)), finite(mean(&v)))
}

/// The summary of one scenario for one controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Controller name (its `--controller` word or policy path).
    pub controller: String,
    /// Number of runs.
    pub runs: usize,
    /// Seed of the scenario's draws.
    pub seed: u64,
    /// Floor of the headline settling numbers, deg.
    pub floor_deg: f64,
    /// A run succeeds when it settles within this, s.
    pub success_time: f64,
    /// Fraction of runs that settled within `success_time` (scenario floor).
    pub success_rate: f64,
    /// The same with the 2° floor.
    pub success_rate_2deg: f64,
    /// Median settling time, s.
    pub settling_time_median: Option<f64>,
    /// 95th percentile of the settling time, s.
    pub settling_time_p95: Option<f64>,
    /// Largest settling time, s.
    pub settling_time_max: Option<f64>,
    /// Median settling time, 2° floor, s.
    pub settling_time_2deg_median: Option<f64>,
    /// 95th percentile, 2° floor, s.
    pub settling_time_2deg_p95: Option<f64>,
    /// Largest, 2° floor, s.
    pub settling_time_2deg_max: Option<f64>,
    /// Runs that never settled (scenario floor).
    pub never_settled: usize,
    /// Runs whose state became non-finite.
    pub diverged: usize,
    /// Start of the after window, s.
    pub after_from: f64,
    /// Mean over runs of the RMS of ‖η‖ in the after window, deg.
    pub rms_after: f64,
    /// Largest per-run RMS of ‖η‖ in the after window, deg.
    pub rms_after_max: f64,
    /// Largest ‖η‖ in the after window over all runs, deg.
    pub peak_after: f64,
    /// Mean IAE, rad·s.
    pub iae_mean: f64,
    /// Mean ITAE, rad·s².
    pub itae_mean: f64,
    /// Mean effort, s.
    pub effort_mean: f64,
    /// Median per-axis settling time (φ, θ, ψ), scenario floor, s.
    pub settling_time_axis_median: [Option<f64>; 3],
    /// Largest per-axis overshoot over the runs, deg (see
    /// [`rsddpg_eval::metrics::overshoot`]; `None` without runs, and in summaries
    /// written before it existed).
    #[serde(default)]
    pub overshoot_max_deg: [Option<f64>; 3],
    /// Median over runs of the mean |u| over 5–10 s (fraction of full
    /// authority).
    #[serde(default)]
    pub u_mean_abs_median: Option<f64>,
    /// Mean over runs of the mean |u| over 5–10 s.
    #[serde(default)]
    pub u_mean_abs_mean: Option<f64>,
    /// Median over runs of the total variation of u over 5–10 s, 1/s.
    #[serde(default)]
    pub u_tv_median: Option<f64>,
    /// Mean over runs of the total variation of u over 5–10 s, 1/s.
    #[serde(default)]
    pub u_tv_mean: Option<f64>,
    /// The controller's exchange delay, steps (0 in summaries written
    /// before it existed).
    #[serde(default)]
    pub controller_delay: usize,
    /// The user's FMU parameter overrides.
    pub overrides: Vec<(String, f64)>,
    /// The headline numbers per block of runs (the latency scenario's loop
    /// delays; empty otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<GroupSummary>,
    /// Every run, for scenarios of at most [`Summary::MAX_CASES`] runs.
    #[serde(default)]
    pub cases: Vec<CaseSummary>,
}

impl Summary {
    /// Scenarios with at most this many runs list them in `cases`.
    pub const MAX_CASES: usize = 50;

    /// Summarises the results of a plan.
    pub fn new(
        plan: &ScenarioPlan,
        controller: &str,
        seed: u64,
        overrides: &[(String, f64)],
        results: &[RunResult],
    ) -> Self {
        let noisy = plan.floor >= FLOOR_NOISY;
        let head = |r: &RunResult| {
            if noisy {
                r.metrics.settling_time_2deg
            } else {
                r.metrics.settling_time
            }
        };
        let n = results.len();
        let rate = |ok: usize| {
            if n == 0 {
                f64::NAN
            } else {
                ok as f64 / n as f64
            }
        };
        let ts = settling_values(results.iter().map(head));
        let ts2 = settling_values(results.iter().map(|r| r.metrics.settling_time_2deg));
        let stat = |v: &[f64], p: f64| finite(percentile_sorted(v, p));
        let ok = ts.iter().filter(|t| **t <= SUCCESS_TIME).count();
        let ok2 = ts2.iter().filter(|t| **t <= SUCCESS_TIME).count();
        let rms: Vec<f64> = results.iter().map(|r| r.metrics.rms_after * DEG).collect();
        let each = |f: &dyn Fn(&RunResult) -> f64| -> Vec<f64> { results.iter().map(f).collect() };
        let axis_median = std::array::from_fn(|i| {
            finite(median_sorted(&settling_values(
                results.iter().map(|r| r.metrics.settling_time_axis[i]),
            )))
        });
        let overshoot_max_deg = std::array::from_fn(|i| {
            results
                .iter()
                .map(|r| r.metrics.overshoot[i] * DEG)
                .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
        });
        let u_abs = median_mean(results.iter().map(|r| r.metrics.u_mean_abs));
        let u_tv = median_mean(results.iter().map(|r| r.metrics.u_tv));
        let groups = plan
            .groups
            .iter()
            .map(|g| {
                let rs = results.get(g.runs.clone()).unwrap_or(&[]);
                let ts = settling_values(rs.iter().map(head));
                let ts2 = settling_values(rs.iter().map(|r| r.metrics.settling_time_2deg));
                let rate = |v: &[f64]| {
                    if v.is_empty() {
                        f64::NAN
                    } else {
                        v.iter().filter(|t| **t <= SUCCESS_TIME).count() as f64 / v.len() as f64
                    }
                };
                let (ua, tv) = (
                    median_mean(rs.iter().map(|r| r.metrics.u_mean_abs)),
                    median_mean(rs.iter().map(|r| r.metrics.u_tv)),
                );
                GroupSummary {
                    label: g.label.clone(),
                    loop_delay: g.loop_delay,
                    runs: rs.len(),
                    success_rate: rate(&ts),
                    success_rate_2deg: rate(&ts2),
                    settling_time_median: stat(&ts, 50.0),
                    settling_time_p95: stat(&ts, 95.0),
                    never_settled: ts.iter().filter(|t| t.is_infinite()).count(),
                    u_mean_abs_median: ua.0,
                    u_mean_abs_mean: ua.1,
                    u_tv_median: tv.0,
                    u_tv_mean: tv.1,
                }
            })
            .collect();
        let cases = if n <= Self::MAX_CASES {
            results
                .iter()
                .map(|r| CaseSummary {
                    label: r.spec.label.clone(),
                    settling_time: head(r),
                    settling_time_2deg: r.metrics.settling_time_2deg,
                    settling_time_axis: r.metrics.settling_time_axis,
                    overshoot_deg: r.metrics.overshoot.map(|v| v * DEG),
                    success: rsddpg_task::success(head(r)),
                    rms_after: r.metrics.rms_after * DEG,
                    peak_after: r.metrics.peak_after * DEG,
                    iae: r.metrics.iae,
                    effort: r.metrics.effort,
                    u_mean_abs: r.metrics.u_mean_abs,
                    u_tv: r.metrics.u_tv,
                    params: r.spec.params.clone(),
                })
                .collect()
        } else {
            Vec::new()
        };
        Self {
            scenario: plan.scenario.name().to_owned(),
            controller: controller.to_owned(),
            runs: n,
            seed,
            floor_deg: plan.floor * DEG,
            success_time: SUCCESS_TIME,
            success_rate: rate(ok),
            success_rate_2deg: rate(ok2),
            settling_time_median: stat(&ts, 50.0),
            settling_time_p95: stat(&ts, 95.0),
            settling_time_max: stat(&ts, 100.0),
            settling_time_2deg_median: stat(&ts2, 50.0),
            settling_time_2deg_p95: stat(&ts2, 95.0),
            settling_time_2deg_max: stat(&ts2, 100.0),
            never_settled: ts.iter().filter(|t| t.is_infinite()).count(),
            diverged: results.iter().filter(|r| !r.metrics.finite).count(),
            after_from: plan.episode.window_from,
            rms_after: mean(&rms),
            rms_after_max: sorted(rms.iter().copied())
                .last()
                .copied()
                .unwrap_or(f64::NAN),
            peak_after: each(&|r| r.metrics.peak_after * DEG)
                .into_iter()
                .fold(f64::NAN, f64::max),
            iae_mean: mean(&each(&|r| r.metrics.iae)),
            itae_mean: mean(&each(&|r| r.metrics.itae)),
            effort_mean: mean(&each(&|r| r.metrics.effort)),
            settling_time_axis_median: axis_median,
            overshoot_max_deg,
            u_mean_abs_median: u_abs.0,
            u_mean_abs_mean: u_abs.1,
            u_tv_median: u_tv.0,
            u_tv_mean: u_tv.1,
            controller_delay: plan.episode.controller_delay,
            overrides: overrides.to_vec(),
            groups,
            cases,
        }
    }

    /// Reads a summary written by [`Summary::write_json`].
    pub fn read_json(path: &Path) -> Result<Self, EvalError> {
        let text = std::fs::read_to_string(path).map_err(EvalError::io(path))?;
        serde_json::from_str(&text).map_err(EvalError::json(path))
    }

    /// Writes the summary as pretty JSON.
    pub fn write_json(&self, path: &Path) -> Result<(), EvalError> {
        let text = serde_json::to_string_pretty(self).map_err(EvalError::json(path))?;
        write_file(path, text.as_bytes())
    }
}

use rsddpg_eval::csv_writer;
pub use rsddpg_eval::write_file;

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// Writes the per-run table: one row per run with its initial state,
/// overrides and metrics (settling times empty where never settled).
pub fn write_runs_csv(path: &Path, results: &[RunResult]) -> Result<(), EvalError> {
    let mut w = csv_writer(path)?;
    let header = [
        "run",
        "label",
        "phi0",
        "theta0",
        "psi0",
        "p0",
        "q0",
        "r0",
        "params",
        "settling_time",
        "settling_time_2deg",
        "settling_time_phi",
        "settling_time_theta",
        "settling_time_psi",
        "overshoot_phi_deg",
        "overshoot_theta_deg",
        "overshoot_psi_deg",
        "success",
        "success_2deg",
        "iae",
        "itae",
        "effort",
        "rms_after_deg",
        "peak_after_deg",
        "peak_deg",
        "u_mean_abs",
        "u_tv",
        "finite",
    ];
    w.write_record(header).map_err(EvalError::csv(path))?;
    for r in results {
        let m = &r.metrics;
        let params = r
            .spec
            .params
            .iter()
            .map(|(n, v)| format!("{n}={v}"))
            .collect::<Vec<_>>()
            .join(";");
        let mut row = vec![r.index.to_string(), r.spec.label.clone()];
        row.extend(r.spec.x0.iter().map(|v| v.to_string()));
        row.push(params);
        row.push(opt(m.settling_time));
        row.push(opt(m.settling_time_2deg));
        row.extend(m.settling_time_axis.iter().map(|v| opt(*v)));
        row.extend(m.overshoot.iter().map(|v| (v * DEG).to_string()));
        row.push(u8::from(m.success()).to_string());
        row.push(u8::from(m.success_2deg()).to_string());
        for v in [
            m.iae,
            m.itae,
            m.effort,
            m.rms_after * DEG,
            m.peak_after * DEG,
            m.peak * DEG,
        ] {
            row.push(v.to_string());
        }
        row.push(opt(m.u_mean_abs));
        row.push(opt(m.u_tv));
        row.push(u8::from(m.finite).to_string());
        w.write_record(&row).map_err(EvalError::csv(path))?;
    }
    w.flush().map_err(EvalError::io(path))
}

/// Writes the traces of the runs that have one, long format: run, label,
/// time, phi..r (the true state), u_x..u_z, tau_x..tau_z (the last sample
/// of a run has no command: its u and tau fields are empty), then
/// phi_meas..r_meas (the observation the plant reported).
pub fn write_traces_csv(path: &Path, results: &[RunResult]) -> Result<(), EvalError> {
    let mut w = csv_writer(path)?;
    w.write_record([
        "run",
        "label",
        "time",
        "phi",
        "theta",
        "psi",
        "p",
        "q",
        "r",
        "u_x",
        "u_y",
        "u_z",
        "tau_x",
        "tau_y",
        "tau_z",
        "phi_meas",
        "theta_meas",
        "psi_meas",
        "p_meas",
        "q_meas",
        "r_meas",
    ])
    .map_err(EvalError::csv(path))?;
    for r in results {
        let Some(tr) = &r.trace else { continue };
        for k in 0..tr.t.len() {
            let mut row = vec![
                r.index.to_string(),
                r.spec.label.clone(),
                format!("{}", tr.t[k]),
            ];
            row.extend(tr.state[k].iter().map(|v| v.to_string()));
            for src in [&tr.u, &tr.tau] {
                match src.get(k) {
                    Some(v) => row.extend(v.iter().map(|x| x.to_string())),
                    None => row.extend(["", "", ""].map(String::from)),
                }
            }
            row.extend(tr.measured[k].iter().map(|v| v.to_string()));
            w.write_record(&row).map_err(EvalError::csv(path))?;
        }
    }
    w.flush().map_err(EvalError::io(path))
}

/// Prints a short human-readable summary.
pub fn print_summary(out: &mut impl Write, s: &Summary) -> std::io::Result<()> {
    let f = |x: Option<f64>| x.map_or("never".to_owned(), |v| format!("{v:.3} s"));
    writeln!(
        out,
        "{} on {} ({} runs, seed {}):",
        s.controller, s.scenario, s.runs, s.seed
    )?;
    writeln!(
        out,
        "  success (t_s ≤ {} s, {}° floor): {:.1} %   with 2° floor: {:.1} %",
        s.success_time,
        s.floor_deg,
        100.0 * s.success_rate,
        100.0 * s.success_rate_2deg
    )?;
    writeln!(
        out,
        "  settling time median {}  p95 {}  max {}  (never settled: {})",
        f(s.settling_time_median),
        f(s.settling_time_p95),
        f(s.settling_time_max),
        s.never_settled
    )?;
    writeln!(
        out,
        "  after t = {} s: RMS ‖η‖ {:.3}° (max {:.3}°), peak {:.3}°",
        s.after_from, s.rms_after, s.rms_after_max, s.peak_after
    )?;
    writeln!(
        out,
        "  IAE {:.4} rad·s  ITAE {:.4} rad·s²  effort {:.4} s",
        s.iae_mean, s.itae_mean, s.effort_mean
    )?;
    let g = |x: Option<f64>| x.map_or("—".to_owned(), |v| format!("{v:.3}"));
    writeln!(
        out,
        "  smoothness over 5–10 s: mean |u| median {} mean {}   TV(u) median {} /s mean {} /s{}",
        g(s.u_mean_abs_median),
        g(s.u_mean_abs_mean),
        g(s.u_tv_median),
        g(s.u_tv_mean),
        if s.controller_delay > 0 {
            format!("   (controller delay {} steps)", s.controller_delay)
        } else {
            String::new()
        }
    )?;
    if !s.groups.is_empty() {
        writeln!(
            out,
            "    {:<10} {:>6} {:>9} {:>9} {:>10} {:>10} {:>9}",
            "loop delay", "runs", "success", "2° floor", "median t_s", "mean |u|", "TV(u) /s"
        )?;
        for gr in &s.groups {
            writeln!(
                out,
                "    {:<10} {:>6} {:>8.1}% {:>8.1}% {:>10} {:>10} {:>9}",
                gr.label,
                gr.runs,
                100.0 * gr.success_rate,
                100.0 * gr.success_rate_2deg,
                f(gr.settling_time_median),
                g(gr.u_mean_abs_median),
                g(gr.u_tv_median),
            )?;
        }
    }
    if s.runs <= 20 {
        for c in &s.cases {
            writeln!(
                out,
                "    {:<28} t_s {:>9}  2°: {:>9}  axes {} / {} / {}  RMS after {:.3}°",
                c.label,
                f(c.settling_time),
                f(c.settling_time_2deg),
                f(c.settling_time_axis[0]),
                f(c.settling_time_axis[1]),
                f(c.settling_time_axis[2]),
                c.rms_after
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::run_all;
    use crate::scenario::{Scenario, ScenarioOptions};
    use crate::testenv::ToyPlant;
    use rsddpg_controller::quadrotor::Pd;
    use rsddpg_controller::{Controller, Zero};

    fn results(ctrl: &'static str, plan: &ScenarioPlan) -> Vec<RunResult> {
        run_all(
            &plan.specs,
            &plan.episode,
            2,
            &|i| i < 2,
            || Ok(ToyPlant::default()),
            move || {
                Ok(match ctrl {
                    "pd" => Box::new(Pd::default()) as Box<dyn Controller + Send>,
                    _ => Box::new(Zero),
                })
            },
        )
        .unwrap()
    }

    #[test]
    fn summary_fields_for_a_good_and_a_bad_controller() {
        let opts = ScenarioOptions {
            runs: Some(8),
            ..Default::default()
        };
        let plan = Scenario::MonteCarlo.plan(&opts).unwrap();
        let good = Summary::new(&plan, "pd", 0, &[], &results("pd", &plan));
        assert_eq!(good.runs, 8);
        assert_eq!(good.success_rate, 1.0);
        assert!(good.settling_time_median.unwrap() < good.settling_time_max.unwrap() + 1e-12);
        assert_eq!(good.cases.len(), 8);
        let bad = Summary::new(&plan, "zero", 0, &[], &results("zero", &plan));
        assert_eq!(bad.success_rate, 0.0);
        assert_eq!(bad.settling_time_median, None);
        let v = serde_json::to_value(&bad).unwrap();
        for k in [
            "scenario",
            "runs",
            "success_rate",
            "settling_time_median",
            "settling_time_p95",
            "settling_time_max",
            "rms_after",
            "peak_after",
        ] {
            assert!(v.get(k).is_some(), "{k}");
        }
        assert!(v["settling_time_median"].is_null());
    }

    #[test]
    fn json_and_csv_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let plan = Scenario::Inertia
            .plan(&ScenarioOptions {
                runs: Some(1),
                ..Default::default()
            })
            .unwrap();
        let res = results("pd", &plan);
        let s = Summary::new(&plan, "pd", 0, &[], &res);
        let p = dir.path().join("a/s.json");
        s.write_json(&p).unwrap();
        // serde_json parses floats to within an ulp: compare the JSON.
        let back = Summary::read_json(&p).unwrap();
        assert_eq!(back.cases.len(), s.cases.len());
        assert_eq!(back.success_rate, s.success_rate);
        assert_eq!(back.settling_time_median, s.settling_time_median);
        write_runs_csv(&dir.path().join("runs.csv"), &res).unwrap();
        write_traces_csv(&dir.path().join("traces.csv"), &res).unwrap();
        let runs = std::fs::read_to_string(dir.path().join("runs.csv")).unwrap();
        assert_eq!(runs.lines().count(), 1 + 5);
        let traces = std::fs::read_to_string(dir.path().join("traces.csv")).unwrap();
        // Two runs recorded, 1001 samples each.
        assert_eq!(traces.lines().count(), 1 + 2 * 1001);
        let mut out = Vec::new();
        print_summary(&mut out, &s).unwrap();
        assert!(String::from_utf8(out).unwrap().contains("x2"));
    }
}
