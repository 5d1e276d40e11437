//! The scenario figures (Figs 3–11) from evaluation results, one or more
//! controllers per figure, and the trace figures they are made of.
//!
//! File names are stable (the report captions them by prefix):
//! fig03_nominal_angles, fig04_nominal_rates, fig05_nominal_torques,
//! fig06_monte_carlo, fig06b_settling_histogram,
//! fig07_random_disturbance_angles, fig08_random_disturbance_rates,
//! fig08b_random_disturbance_torques, fig09_periodic_disturbance,
//! fig10_inertia_scaled, fig11_inertia_random (all `.png`).

use std::path::{Path, PathBuf};

use crate::runner::{RunResult, Trace};
use crate::scenario::{Scenario, PERIODIC_ONSET};
use crate::EvalError;
use rsddpg_eval::plot::{color, Figure, Panel, Series};

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// How many Monte Carlo traces the overlay draws per controller (the
/// paper's 100).
pub const MC_OVERLAY_RUNS: usize = 100;

/// The figures a scenario makes. `groups` are (controller label, its
/// results); a result without a trace is skipped (record the traces of the
/// first [`MC_OVERLAY_RUNS`] Monte Carlo runs, and every run otherwise).
pub fn scenario_figures(
    dir: &Path,
    scenario: Scenario,
    groups: &[(&str, &[RunResult])],
) -> Result<Vec<PathBuf>, EvalError> {
    let firsts: Vec<(&str, &Trace)> = groups
        .iter()
        .filter_map(|(l, rs)| rs.iter().find_map(|r| r.trace.as_ref()).map(|t| (*l, t)))
        .collect();
    let names = groups.iter().map(|g| g.0).collect::<Vec<_>>().join(", ");
    let mut out = Vec::new();
    let mut go =
        |name: &str, f: &dyn Fn(&Path) -> Result<(), EvalError>| -> Result<(), EvalError> {
            let p = dir.join(name);
            f(&p)?;
            out.push(p);
            Ok(())
        };
    match scenario {
        Scenario::Nominal if !firsts.is_empty() => {
            let t = "from x0 = (30°, −20°, 45°, 0, 0, 0)";
            go("fig03_nominal_angles.png", &|p| {
                fig_traces(
                    p,
                    &format!("Fig 3: attitude angles {t}"),
                    TraceKind::Angles,
                    &firsts,
                    None,
                )
            })?;
            go("fig04_nominal_rates.png", &|p| {
                fig_traces(
                    p,
                    &format!("Fig 4: body rates {t}"),
                    TraceKind::Rates,
                    &firsts,
                    None,
                )
            })?;
            go("fig05_nominal_torques.png", &|p| {
                fig_traces(
                    p,
                    &format!("Fig 5: torques {t}"),
                    TraceKind::Torques,
                    &firsts,
                    None,
                )
            })?;
        }
        Scenario::MonteCarlo => {
            let overlay: Vec<(&str, Vec<&Trace>)> = groups
                .iter()
                .map(|(l, rs)| {
                    (
                        *l,
                        rs.iter()
                            .filter_map(|r| r.trace.as_ref())
                            .take(MC_OVERLAY_RUNS)
                            .collect(),
                    )
                })
                .collect();
            if overlay.iter().any(|(_, v)| !v.is_empty()) {
                go("fig06_monte_carlo.png", &|p| {
                    fig_monte_carlo(
                        p,
                        "Fig 6: Monte Carlo, attitude error of random initial states",
                        &overlay,
                    )
                })?;
            }
            let hist: Vec<(&str, Vec<Option<f64>>)> = groups
                .iter()
                .map(|(l, rs)| (*l, rs.iter().map(|r| r.metrics.settling_time).collect()))
                .collect();
            let n = groups.first().map_or(0, |g| g.1.len());
            go("fig06b_settling_histogram.png", &|p| {
                fig_settling_histogram(
                    p,
                    &format!("Fig 6b: settling times over {n} random initial states ({names})"),
                    &hist,
                )
            })?;
        }
        Scenario::RandomDisturbance if !firsts.is_empty() => {
            let t = "under random disturbance (σ = 0.1, from t = 0)";
            go("fig07_random_disturbance_angles.png", &|p| {
                fig_traces(
                    p,
                    &format!("Fig 7: attitude angles {t}"),
                    TraceKind::Angles,
                    &firsts,
                    None,
                )
            })?;
            go("fig08_random_disturbance_rates.png", &|p| {
                fig_traces(
                    p,
                    &format!("Fig 8: body rates {t}"),
                    TraceKind::Rates,
                    &firsts,
                    None,
                )
            })?;
            go("fig08b_random_disturbance_torques.png", &|p| {
                fig_traces(
                    p,
                    &format!("Fig 8b: torques {t}"),
                    TraceKind::Torques,
                    &firsts,
                    None,
                )
            })?;
        }
        Scenario::PeriodicDisturbance if !firsts.is_empty() => {
            go("fig09_periodic_disturbance.png", &|p| {
                fig_traces(
                    p,
                    "Fig 9: attitude angles, periodic disturbance (A = 1, 1 Hz) from t = 5 s",
                    TraceKind::Angles,
                    &firsts,
                    Some((PERIODIC_ONSET, "disturbance onset")),
                )
            })?;
        }
        Scenario::Inertia => {
            let cases = |scaled: bool| -> Vec<(&str, Vec<(String, &Trace)>)> {
                groups
                    .iter()
                    .map(|(l, rs)| {
                        (
                            *l,
                            rs.iter()
                                .filter(|r| r.spec.label.starts_with('x') == scaled)
                                .filter_map(|r| r.trace.as_ref().map(|t| (r.spec.label.clone(), t)))
                                .collect(),
                        )
                    })
                    .filter(|(_, v): &(&str, Vec<_>)| !v.is_empty())
                    .collect()
            };
            let scaled = cases(true);
            if !scaled.is_empty() {
                go("fig10_inertia_scaled.png", &|p| {
                    fig_norm_panels(
                        p,
                        "Fig 10: attitude error with the inertia scaled (Ixx, Iyy, Izz all × s)",
                        &scaled,
                    )
                })?;
            }
            let random = cases(false);
            if !random.is_empty() {
                go("fig11_inertia_random.png", &|p| {
                    fig_norm_panels(p, "Fig 11: attitude error with the inertia perturbed ±50 % per axis (scales in the legend)", &random)
                })?;
            }
        }
        _ => {}
    }
    Ok(out)
}

/// Which runs of a scenario to record a trace for (see [`scenario_figures`]).
pub fn record_for_figures(scenario: Scenario, index: usize) -> bool {
    match scenario {
        Scenario::MonteCarlo => index < MC_OVERLAY_RUNS,
        Scenario::RandomDisturbance => index < 1,
        // The real loop's scenarios have no trace figures (the report's
        // latency figure reads the summaries).
        Scenario::SensorNoise
        | Scenario::ActuatorLag
        | Scenario::Latency
        | Scenario::Deployment => false,
        Scenario::Nominal | Scenario::PeriodicDisturbance | Scenario::Inertia => true,
    }
}

/// What the three panels of a trace figure show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceKind {
    /// φ, θ, ψ in degrees.
    Angles,
    /// p, q, r in deg/s.
    Rates,
    /// τx, τy, τz in N·m.
    Torques,
    /// u_x, u_y, u_z (dimensionless).
    Commands,
}

/// Three panels (one per axis) of one quantity, one line per labelled
/// trace, with an optional dashed marker at time `vline` (e.g. an onset).
pub fn fig_traces(
    path: &Path,
    title: &str,
    kind: TraceKind,
    traces: &[(&str, &Trace)],
    vline: Option<(f64, &str)>,
) -> Result<(), EvalError> {
    let (names, unit): ([&str; 3], &str) = match kind {
        TraceKind::Angles => (["roll φ", "pitch θ", "yaw ψ"], "deg"),
        TraceKind::Rates => (["roll rate p", "pitch rate q", "yaw rate r"], "deg/s"),
        TraceKind::Torques => (["torque τx", "torque τy", "torque τz"], "N·m"),
        TraceKind::Commands => (
            ["command u_x", "command u_y", "command u_z"],
            "1 (full authority)",
        ),
    };
    let panels = (0..3)
        .map(|i| Panel {
            title: names[i].to_string(),
            y_label: format!("{} [{unit}]", names[i].split(' ').next_back().unwrap_or("")),
            series: traces
                .iter()
                .enumerate()
                .map(|(j, (label, tr))| Series::new(*label, trace_channel(tr, kind, i), color(j)))
                .collect(),
            vlines: vline.map(|(x, l)| (x, l.to_owned())).into_iter().collect(),
            ..Panel::default()
        })
        .collect();
    Figure::new(title, "time t [s]", panels).draw(path)
}

/// One channel of a trace as (t, value) in the figure's units.
pub fn trace_channel(tr: &Trace, kind: TraceKind, i: usize) -> Vec<(f64, f64)> {
    match kind {
        TraceKind::Angles => {
            tr.t.iter()
                .zip(&tr.state)
                .map(|(t, o)| (*t, o[i] * DEG))
                .collect()
        }
        TraceKind::Rates => {
            tr.t.iter()
                .zip(&tr.state)
                .map(|(t, o)| (*t, o[i + 3] * DEG))
                .collect()
        }
        TraceKind::Torques => tr.t.iter().zip(&tr.tau).map(|(t, v)| (*t, v[i])).collect(),
        TraceKind::Commands => tr.t.iter().zip(&tr.u).map(|(t, v)| (*t, v[i])).collect(),
    }
}

/// ‖η(t)‖ in degrees (floored at 1e-4° so it fits a log axis).
pub fn eta_norm_deg(tr: &Trace) -> Vec<(f64, f64)> {
    tr.t.iter()
        .zip(&tr.state)
        .map(|(t, o)| {
            (
                *t,
                ((o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt() * DEG).max(1e-4),
            )
        })
        .collect()
}

/// The Monte Carlo overlay (Fig 6): ‖η(t)‖ of every run on a log axis, one
/// panel per controller, with the 0.5° and 2° floors.
pub fn fig_monte_carlo(
    path: &Path,
    title: &str,
    groups: &[(&str, Vec<&Trace>)],
) -> Result<(), EvalError> {
    let panels = groups
        .iter()
        .enumerate()
        .map(|(j, (label, traces))| Panel {
            title: format!("{label}: {} runs", traces.len()),
            y_label: "attitude error ‖η‖ [deg]".into(),
            series: traces
                .iter()
                .map(|tr| Series {
                    label: None,
                    points: eta_norm_deg(tr),
                    color: color(j),
                    alpha: 0.35,
                    width: 1,
                })
                .collect(),
            hlines: vec![(0.5, "0.5° floor".into()), (2.0, "2° floor".into())],
            log_y: true,
            y_range: Some((1e-3, 100.0)),
            ..Panel::default()
        })
        .collect();
    Figure::new(title, "time t [s]", panels).draw(path)
}

/// ‖η(t)‖ on a log axis, one panel per group (controller), one labelled
/// line per case (the inertia figures).
pub fn fig_norm_panels(
    path: &Path,
    title: &str,
    groups: &[(&str, Vec<(String, &Trace)>)],
) -> Result<(), EvalError> {
    let panels = groups
        .iter()
        .map(|(g, cases)| Panel {
            title: g.to_string(),
            y_label: "‖η‖ [deg]".into(),
            series: cases
                .iter()
                .enumerate()
                .map(|(j, (l, tr))| Series::new(l.clone(), eta_norm_deg(tr), color(j)))
                .collect(),
            hlines: vec![(0.5, "0.5° floor".into()), (2.0, "2° floor".into())],
            log_y: true,
            y_range: Some((1e-3, 100.0)),
            ..Panel::default()
        })
        .collect();
    let mut fig = Figure::new(title, "time t [s]", panels);
    fig.panel_height = 360;
    fig.draw(path)
}

/// ‖η(t)‖ of labelled traces, linear and log (a quick overview figure).
pub fn fig_error_norms(
    path: &Path,
    title: &str,
    traces: &[(&str, &Trace)],
    vline: Option<(f64, &str)>,
) -> Result<(), EvalError> {
    let series = traces
        .iter()
        .enumerate()
        .map(|(j, (l, tr))| Series::new(*l, eta_norm_deg(tr), color(j)))
        .collect();
    let mut panel = Panel {
        title: "attitude error norm".into(),
        y_label: "‖η‖ [deg]".into(),
        series,
        hlines: vec![(0.5, "0.5° floor".into()), (2.0, "2° floor".into())],
        log_y: true,
        y_range: Some((1e-3, 100.0)),
        ..Panel::default()
    };
    let mut lin = Panel {
        title: "attitude error norm (linear)".into(),
        y_label: "‖η‖ [deg]".into(),
        series: panel.series.clone(),
        ..Panel::default()
    };
    if let Some((x, l)) = vline {
        panel.vlines.push((x, l.to_owned()));
        lin.vlines.push((x, l.to_owned()));
    }
    Figure::new(title, "time t [s]", vec![lin, panel]).draw(path)
}

/// A histogram of settling times per controller (never-settled runs in
/// the last bin, labelled in the legend).
pub fn fig_settling_histogram(
    path: &Path,
    title: &str,
    groups: &[(&str, Vec<Option<f64>>)],
) -> Result<(), EvalError> {
    let bin = 0.05;
    let t_max = 3.5;
    let nb = (t_max / bin) as usize;
    let series = groups
        .iter()
        .enumerate()
        .map(|(j, (label, ts))| {
            let mut counts = vec![0usize; nb];
            let mut never = 0;
            for t in ts {
                match t {
                    Some(t) if *t < t_max => counts[((t / bin) as usize).min(nb - 1)] += 1,
                    _ => never += 1,
                }
            }
            let n = ts.len().max(1) as f64;
            // A step outline of the histogram, in % of runs.
            let mut pts = vec![(0.0, 0.0)];
            for (k, c) in counts.iter().enumerate() {
                let y = 100.0 * *c as f64 / n;
                pts.push((k as f64 * bin, y));
                pts.push(((k + 1) as f64 * bin, y));
            }
            pts.push((t_max, 0.0));
            Series::new(
                format!(
                    "{label} ({never} of {} beyond {t_max} s or never)",
                    ts.len()
                ),
                pts,
                color(j),
            )
        })
        .collect();
    let panel = Panel {
        title: format!("settling time distribution ({bin} s bins)"),
        y_label: "runs [%]".into(),
        series,
        vlines: vec![(3.0, "success limit 3 s".into())],
        ..Panel::default()
    };
    let mut fig = Figure::new(title, "settling time t_s [s] (0.5° floor)", vec![panel]);
    fig.panel_height = 420;
    fig.draw(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rsddpg_eval::plot::testing::{is_png, out_dir};

    fn trace(k: f64) -> Trace {
        let t: Vec<f64> = (0..=500).map(|i| i as f64 * 0.01).collect();
        let state: Vec<[f64; 6]> = t
            .iter()
            .map(|tk| {
                let d = (-k * tk).exp();
                [
                    0.5 * d,
                    -0.3 * d * (3.0 * tk).cos(),
                    0.7 * d,
                    -k * 0.5 * d,
                    0.1,
                    0.0,
                ]
            })
            .collect();
        let u = t[..500]
            .iter()
            .map(|tk| [-(tk * 2.0).cos(), 0.2, 0.0])
            .collect();
        let tau = t[..500]
            .iter()
            .map(|tk| [0.2 * (tk * 2.0).sin(), 0.0, -0.05])
            .collect();
        Trace {
            t,
            measured: state.clone(),
            state,
            u,
            tau,
        }
    }

    #[test]
    fn figures_render_to_png() {
        let (_keep, dir) = out_dir();
        let (a, b) = (trace(3.0), trace(5.0));
        let p = dir.join("angles.png");
        fig_traces(
            &p,
            "Nominal: angles",
            TraceKind::Angles,
            &[("pd", &a), ("cascade", &b)],
            Some((1.0, "onset")),
        )
        .unwrap();
        assert!(is_png(&p));
        let p = dir.join("tau.png");
        fig_traces(
            &p,
            "Nominal: torques",
            TraceKind::Torques,
            &[("pd", &a)],
            None,
        )
        .unwrap();
        let p = dir.join("cases.png");
        fig_norm_panels(
            &p,
            "Inertia",
            &[("pd", vec![("x2".into(), &a), ("x3".into(), &b)])],
        )
        .unwrap();
        assert!(is_png(&p));
        assert!(is_png(&p));
        let p = dir.join("mc.png");
        fig_monte_carlo(
            &p,
            "Monte Carlo",
            &[("pd", vec![&a, &b]), ("cascade", vec![&b])],
        )
        .unwrap();
        assert!(is_png(&p));
        let p = dir.join("norms.png");
        fig_error_norms(
            &p,
            "Inertia",
            &[("x1", &a), ("x2", &b)],
            Some((2.0, "onset")),
        )
        .unwrap();
        assert!(is_png(&p));
        let p = dir.join("hist.png");
        fig_settling_histogram(&p, "t_s", &[("pd", vec![Some(0.8), Some(0.9), None])]).unwrap();
        assert!(is_png(&p));
    }
}
