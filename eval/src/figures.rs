//! The paper's scenario figures (Figs 3–11) from evaluation results, one
//! or more controllers per figure.
//!
//! File names are stable (the report captions them by prefix):
//! fig03_nominal_angles, fig04_nominal_rates, fig05_nominal_torques,
//! fig06_monte_carlo, fig06b_settling_histogram,
//! fig07_random_disturbance_angles, fig08_random_disturbance_rates,
//! fig08b_random_disturbance_torques, fig09_periodic_disturbance,
//! fig10_inertia_scaled, fig11_inertia_random (all `.png`).

use std::path::{Path, PathBuf};

use crate::plot::{
    fig_monte_carlo, fig_norm_panels, fig_settling_histogram, fig_traces, TraceKind,
};
use crate::runner::{RunResult, Trace};
use crate::scenario::{Scenario, PERIODIC_ONSET};
use crate::EvalError;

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
        _ => true,
    }
}
