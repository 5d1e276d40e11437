//! The real loop (issue 17): the deployment table (every preset, mean ± sd
//! over seeds, beside PD and the cascade), the latency table behind the
//! latency figure, and the goals for the default rs-ddpg preset
//! with verdicts computed from the numbers (thresholds in [`Verdicts`]).
//!
//! Smoothness in these tables is the mean over a scenario's runs of each
//! run's mean |u| and TV(u) over 5–10 s (`u_mean_abs_mean`, `u_tv_mean`):
//! a chattering minority of runs shows in a mean, not in a median.

use std::fmt::Write as _;

use super::claims::Verdicts;
use super::format::{mean_sd, pct, secs};
use super::layout::ResultsIndex;
use super::tables::{of_seeds, rows, Floor, Row};
use crate::figures::LATENCY_FIGURE;
use crate::scenario::{Scenario, DEPLOYMENT_LOOP_DELAY_MS, LATENCY_MS};
use crate::summary::Summary;
use rsddpg_eval::stats::median;
use rsddpg_task::presets::RS_DDPG;

/// Whether any controller of the folder has a real-loop summary.
fn any_real_loop(idx: &ResultsIndex) -> bool {
    let real = [
        Scenario::Deployment,
        Scenario::Latency,
        Scenario::SensorNoise,
        Scenario::ActuatorLag,
    ];
    rows(idx).iter().any(|r| {
        real.iter()
            .any(|sc| !r.values(*sc, &|_| Some(0.0)).is_empty())
    })
}

/// A smoothness cell: mean ± sd over seeds.
fn smooth(r: &Row, sc: Scenario, f: &dyn Fn(&Summary) -> Option<f64>, digits: usize) -> String {
    mean_sd(&r.values(sc, f), 1.0, digits, "")
}

/// The deployment and latency tables (nothing when no controller has been
/// evaluated on the real loop's scenarios).
pub(super) fn real_loop_tables(w: &mut String, idx: &ResultsIndex) {
    if !any_real_loop(idx) {
        return;
    }
    let rows = rows(idx);
    let _ = writeln!(w, "## The real loop (mean ± sd over seeds)\n");
    let _ = writeln!(
        w,
        "Monte Carlo starts as above, metrics on the true state; the controller sees the measured outputs. \
         **Deployment**: 20 ms of loop delay (plant dead time + the controller's exchange delay), a 30 ms \
         first-order actuator lag, sensor noise σ 0.2° on the angles and 0.01 rad/s on the rates. \
         **Sensor noise** and **actuator lag** (30 ms) alone, the loop ideal otherwise. Mean abs u (fraction of \
         full authority) and TV(u) (Σ‖Δu‖₁ per second) over 5–10 s, means over the runs.\n"
    );
    let _ = writeln!(
        w,
        "| controller | deployment success (0.5°) | success (2°) | median t_s | p95 t_s | mean abs u | TV(u) /s | sensor noise: mean abs u | TV(u) /s | actuator lag: success | median t_s |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let d = Scenario::Deployment;
    for r in &rows {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.name(),
            r.cell_pub(d, &|s| Some(s.success_rate), 100.0, 1, " %"),
            r.cell_pub(d, &|s| Some(s.success_rate_2deg), 100.0, 1, " %"),
            r.cell_pub(d, &|s| s.settling_time_median, 1.0, 2, " s"),
            r.cell_pub(d, &|s| s.settling_time_p95, 1.0, 2, " s"),
            smooth(r, d, &|s| s.u_mean_abs_mean, 3),
            smooth(r, d, &|s| s.u_tv_mean, 1),
            smooth(r, Scenario::SensorNoise, &|s| s.u_mean_abs_mean, 3),
            smooth(r, Scenario::SensorNoise, &|s| s.u_tv_mean, 1),
            r.cell_pub(
                Scenario::ActuatorLag,
                &|s| Some(s.success_rate),
                100.0,
                1,
                " %"
            ),
            r.cell_pub(
                Scenario::ActuatorLag,
                &|s| s.settling_time_median,
                1.0,
                2,
                " s"
            ),
        );
    }
    let dead = f64::from(DEPLOYMENT_LOOP_DELAY_MS) / 1000.0;
    if let Some(f) = Floor::of(&rows, d, dead) {
        let _ = writeln!(
            w,
            "| {} + {} ms dead time | — | — | {} | {} | — | — | — | — | — | — |",
            Floor::NAME,
            DEPLOYMENT_LOOP_DELAY_MS,
            secs(Some(f.median)),
            secs(Some(f.p95)),
        );
    }
    let _ = writeln!(w);

    // Latency: success and median t_s per loop delay.
    let levels: Vec<String> = LATENCY_MS.iter().map(|ms| format!("{ms} ms")).collect();
    let has_latency = rows
        .iter()
        .any(|r| !r.values(Scenario::Latency, &|_| Some(0.0)).is_empty());
    if has_latency {
        let _ = writeln!(w, "### Latency\n");
        let _ = writeln!(
            w,
            "Monte Carlo success (0.5° floor) / median t_s at each loop delay (the same starts at every delay).{}\n",
            if idx.figures.iter().any(|f| f == LATENCY_FIGURE) {
                format!(" Figure: [`figures/{LATENCY_FIGURE}`](figures/{LATENCY_FIGURE}).")
            } else {
                String::new()
            }
        );
        let _ = write!(w, "| controller |");
        for l in &levels {
            let _ = write!(w, " {l} |");
        }
        let _ = writeln!(w, "\n|---|{}", "---|".repeat(levels.len()));
        for r in &rows {
            let _ = write!(w, "| {} |", r.name());
            for l in &levels {
                let g = |f: &dyn Fn(&crate::summary::GroupSummary) -> Option<f64>| {
                    r.values(Scenario::Latency, &|s| {
                        s.groups.iter().find(|g| &g.label == l).and_then(f)
                    })
                };
                let _ = write!(
                    w,
                    " {} / {} |",
                    mean_sd(&g(&|g| Some(g.success_rate)), 100.0, 1, " %"),
                    mean_sd(&g(&|g| g.settling_time_median), 1.0, 2, " s"),
                );
            }
            let _ = writeln!(w);
        }
        let _ = writeln!(w);
    }
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "met"
    } else {
        "**not met**"
    }
}

fn list(xs: impl IntoIterator<Item = String>) -> String {
    xs.into_iter().collect::<Vec<_>>().join(", ")
}

/// The goals of issue 17 for the default rs-ddpg preset, every seed.
pub(super) fn real_loop_goals(w: &mut String, idx: &ResultsIndex) {
    if !any_real_loop(idx) {
        return;
    }
    let runs = idx.preset(RS_DDPG);
    let _ = writeln!(w, "### The goals in the real loop (issue 17)\n");
    let _ = writeln!(
        w,
        "For `{RS_DDPG}`, every seed, on Monte Carlo starts never used in training or selection; against the \
         cascade in the same scenario.\n"
    );
    if runs.is_empty() {
        let _ = writeln!(w, "No `{RS_DDPG}` runs were evaluated.\n");
        return;
    }
    let cascade = |sc: Scenario| idx.baseline("cascade").and_then(|e| e.get(&sc));
    let per_seed = |sc: Scenario, f: &dyn Fn(&Summary) -> Option<f64>| of_seeds(runs, sc, |s| f(s));
    let show = |v: &[Option<f64>], fmt: &dyn Fn(f64) -> String| {
        list(v.iter().map(|x| x.map_or("—".into(), fmt)))
    };
    let p = |x: f64| pct(x);
    let t = |x: f64| format!("{x:.2} s");

    // 1. Deployment success.
    let dep = Scenario::Deployment;
    let succ = per_seed(dep, &|s| Some(s.success_rate));
    if !succ.is_empty() {
        let worst = succ.iter().map(|x| x.unwrap_or(0.0)).fold(1.0, f64::min);
        let ok = succ.len() == runs.len() && worst >= Verdicts::DEPLOYMENT_SUCCESS;
        let _ = writeln!(
            w,
            "- Deployment: ≥ {} success (0.5° floor) on every seed: per seed {} — {}{}",
            pct(Verdicts::DEPLOYMENT_SUCCESS),
            show(&succ, &p),
            verdict(ok),
            if worst < Verdicts::DEPLOYMENT_SUCCESS {
                format!(
                    " (the worst seed is {:.1} points short)",
                    100.0 * (Verdicts::DEPLOYMENT_SUCCESS - worst)
                )
            } else {
                String::new()
            }
        );
        // 2. Median of medians against the cascade.
        let med: Vec<f64> = per_seed(dep, &|s| s.settling_time_median)
            .iter()
            .map(|x| x.unwrap_or(f64::INFINITY))
            .collect();
        let m = median(&med);
        match cascade(dep).and_then(|c| c.settling_time_median) {
            Some(c) => {
                let _ = writeln!(
                    w,
                    "- Deployment: the median over seeds of each seed's median t_s ≤ the cascade's ({}): {} (per seed {}) — {}",
                    secs(Some(c)),
                    secs(Some(m).filter(|x| x.is_finite())),
                    list(med.iter().map(|x| secs(Some(*x).filter(|x| x.is_finite())))),
                    if m <= c {
                        "met".to_owned()
                    } else if m.is_finite() {
                        format!("**not met** ({:.2} s slower)", m - c)
                    } else {
                        "**not met** (most runs never settle)".to_owned()
                    }
                );
            }
            None => {
                let _ = writeln!(w, "- Deployment t_s against the cascade: the cascade was not evaluated on the deployment scenario");
            }
        }
    }
    // 3 and 5. Smoothness against the cascade (deployment, sensor noise).
    for (sc, what) in [
        (Scenario::Deployment, "Deployment"),
        (Scenario::SensorNoise, "Sensor noise alone"),
    ] {
        let (ua, tv) = (
            per_seed(sc, &|s| s.u_mean_abs_mean),
            per_seed(sc, &|s| s.u_tv_mean),
        );
        if ua.is_empty() {
            continue;
        }
        let Some(c) = cascade(sc) else {
            let _ = writeln!(
                w,
                "- {what}: smoothness against the cascade: the cascade was not evaluated on {sc}"
            );
            continue;
        };
        let k = Verdicts::SMOOTHNESS_FACTOR;
        let mut parts = Vec::new();
        let mut all_ok = true;
        for (name, v, cv, digits) in [
            ("mean abs u", &ua, c.u_mean_abs_mean, 3),
            ("TV(u)", &tv, c.u_tv_mean, 1),
        ] {
            let Some(cv) = cv else {
                all_ok = false;
                parts.push(format!("{name}: the cascade's is missing"));
                continue;
            };
            let worst = v
                .iter()
                .map(|x| x.unwrap_or(f64::INFINITY))
                .fold(0.0, f64::max);
            let ok = worst <= k * cv;
            all_ok &= ok;
            parts.push(format!(
                "{name} per seed {} vs {k}× the cascade's {} = {}{}",
                show(v, &|x| format!("{x:.digits$}")),
                format_args!("{cv:.digits$}"),
                format_args!("{:.digits$}", k * cv),
                if ok {
                    String::new()
                } else if cv > 0.0 {
                    format!(" (the worst seed is {:.1}× the cascade's)", worst / cv)
                } else {
                    " (the cascade's is 0)".to_owned()
                }
            ));
        }
        let _ = writeln!(
            w,
            "- {what}: steady-state mean abs u and TV(u) ≤ {k}× the cascade's: {} — {}",
            parts.join("; "),
            verdict(all_ok)
        );
    }
    // 4. Latency up to 30 ms.
    let lat: Vec<&Summary> = runs
        .iter()
        .filter_map(|r| r.evals.get(&Scenario::Latency))
        .collect();
    if !lat.is_empty() {
        let up_to = Verdicts::LATENCY_UP_TO;
        let mut worst: Option<(f64, String)> = None;
        let mut cells = Vec::new();
        for g in lat[0]
            .groups
            .iter()
            .filter(|g| g.loop_delay <= up_to + 1e-9)
        {
            let v: Vec<f64> = lat
                .iter()
                .map(|s| {
                    s.groups
                        .iter()
                        .find(|h| h.label == g.label)
                        .map_or(0.0, |h| h.success_rate)
                })
                .collect();
            let lo = v.iter().copied().fold(1.0, f64::min);
            if worst.as_ref().is_none_or(|(w, _)| lo < *w) {
                worst = Some((lo, g.label.clone()));
            }
            cells.push(format!("{}: {}", g.label, list(v.iter().map(|x| pct(*x)))));
        }
        let ok = lat.len() == runs.len()
            && worst
                .as_ref()
                .is_some_and(|(w, _)| *w >= Verdicts::LATENCY_SUCCESS);
        let _ = writeln!(
            w,
            "- Latency: ≥ {} success at every loop delay up to {:.0} ms, every seed: {} — {}{}",
            pct(Verdicts::LATENCY_SUCCESS),
            1000.0 * up_to,
            cells.join("; "),
            verdict(ok),
            match &worst {
                Some((w, l)) if *w < Verdicts::LATENCY_SUCCESS => format!(
                    " (worst: {} at {l}, {:.1} points short)",
                    pct(*w),
                    100.0 * (Verdicts::LATENCY_SUCCESS - w)
                ),
                _ => String::new(),
            }
        );
    }
    // 6. The ideal loop keeps today's standard.
    let mc = per_seed(Scenario::MonteCarlo, &|s| Some(s.success_rate));
    if !mc.is_empty() {
        let med: Vec<f64> = per_seed(Scenario::MonteCarlo, &|s| s.settling_time_median)
            .iter()
            .map(|x| x.unwrap_or(f64::INFINITY))
            .collect();
        let m = median(&med);
        let all = mc
            .iter()
            .all(|x| x.is_some_and(|x| x >= Verdicts::FULL_SUCCESS));
        let _ = writeln!(
            w,
            "- The ideal loop: {} on every seed (per seed {}) and the median of the seeds' median t_s ≤ {:.2} s ({}) — {}",
            pct(Verdicts::FULL_SUCCESS),
            show(&mc, &p),
            Verdicts::IDEAL_MEDIAN,
            if m.is_finite() { t(m) } else { "never".into() },
            if all && m <= Verdicts::IDEAL_MEDIAN {
                "met".to_owned()
            } else if all {
                format!("**not met** ({:.2} s slower)", m - Verdicts::IDEAL_MEDIAN)
            } else {
                let worst = mc.iter().map(|x| x.unwrap_or(0.0)).fold(1.0, f64::min);
                format!(
                    "**not met** (the worst seed {:.1} points short)",
                    100.0 * (Verdicts::FULL_SUCCESS - worst)
                )
            }
        );
    }
    let _ = writeln!(
        w,
        "- The exported controller FMU in fmpy's `simulate_ssp` and libcosim with the deployment parameters: checked by the \
         cross-tools tests (`cargo xtask test`), not by this report.\n"
    );
}
