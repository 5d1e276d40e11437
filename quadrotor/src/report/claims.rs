//! The paper's claims beside our measurements, and the project's goals for
//! the selected policy: each verdict is a comparison of the numbers with a
//! threshold named in [`Verdicts`].

use std::fmt::Write as _;

use super::format::{big, mean_sd, pct, secs};
use super::layout::{ResultsIndex, SeedRun};
use super::tables::{inertia_random_ok, inertia_scaled_ok, inertia_x2, of_seeds};
use crate::scenario::Scenario;
use rsddpg_eval::curves::Curve;
use rsddpg_eval::stats::mean;
use rsddpg_task::presets::{ABLATIONS, RS_DDPG};

/// The thresholds behind the verdicts (the paper's claims and the
/// project's goals): every number a verdict compares with lives here.
#[derive(Debug, Clone, Copy)]
pub struct Verdicts;

impl Verdicts {
    /// Monte Carlo success the selected rs-ddpg policy should reach.
    pub const SUCCESS_GOAL: f64 = 0.999;
    /// The paper's "100 % success" (Monte Carlo, random disturbance, every
    /// inertia case), as a success rate.
    pub const FULL_SUCCESS: f64 = 1.0;
    /// Below this Monte Carlo success (2° floor), a preset "fails to learn".
    pub const FAILS_BELOW: f64 = 0.10;
    /// An ablation is "worse" when its Monte Carlo success (2° floor) is
    /// below the full method's by more than this.
    pub const ABLATION_MARGIN: f64 = 0.01;
    /// The paper's nominal settling time, s.
    pub const CLAIMED_SETTLING: f64 = 1.0;
    /// "≈ 1 s": a median settling time within this of
    /// [`Self::CLAIMED_SETTLING`], s.
    pub const ABOUT_ONE_SECOND: f64 = 0.3;
    /// "Return ≈ 2000" is reproduced from this best evaluation return (mean
    /// over seeds) on.
    pub const RETURN_REPRODUCED: f64 = 1900.0;
    /// … and "close, below 2000" from this one.
    pub const RETURN_CLOSE: f64 = 1500.0;
    /// "Without the delayed update the return stagnates": consistent when
    /// no-delay's best return is below this fraction of the full method's.
    pub const STAGNATION_FRACTION: f64 = 0.5;
    /// "Bounded" under the periodic disturbance: no divergence and a peak
    /// ‖η‖ after onset below this, deg (beyond 90° the vehicle flips).
    pub const BOUNDED_PEAK_DEG: f64 = 90.0;
    /// Issue 10: the Monte Carlo success (0.5°) every rs-ddpg seed should
    /// reach.
    pub const EVERY_SEED_SUCCESS: f64 = 0.99;
    /// Issue 10: the best seed's median settling time, s.
    pub const BEST_SEED_MEDIAN: f64 = 0.55;
    /// Issue 10: a selected policy "reached" the task on the evaluation
    /// states at this evaluation success.
    pub const EVAL_REACHED: f64 = 0.99;
    /// Issue 17: the deployment scenario's success (0.5°) every rs-ddpg
    /// seed should reach.
    pub const DEPLOYMENT_SUCCESS: f64 = 0.99;
    /// Issue 17: the learned law's steady-state mean |u| and TV(u) may be
    /// at most this many times the cascade's in the same scenario.
    pub const SMOOTHNESS_FACTOR: f64 = 2.0;
    /// Issue 17: the latency success every seed should reach …
    pub const LATENCY_SUCCESS: f64 = 0.99;
    /// … at every loop delay up to this, s.
    pub const LATENCY_UP_TO: f64 = 0.030;
    /// Issue 17: the ideal loop's median over seeds of each seed's Monte
    /// Carlo median t_s, s.
    pub const IDEAL_MEDIAN: f64 = 0.60;
}

pub(super) fn claims(w: &mut String, idx: &ResultsIndex) {
    let _ = writeln!(w, "## The paper's claims beside our measurements\n");
    let _ = writeln!(
        w,
        "| the paper says | we measured | verdict |\n|---|---|---|"
    );
    let best = idx.select_best(RS_DDPG);
    let mc_of = |p: &str| -> Vec<Option<f64>> {
        of_seeds(idx.preset(p), Scenario::MonteCarlo, |s| {
            Some(s.success_rate_2deg)
        })
    };
    let mc05_of = |p: &str| -> Vec<Option<f64>> {
        of_seeds(idx.preset(p), Scenario::MonteCarlo, |s| {
            Some(s.success_rate)
        })
    };
    let fmt_seeds = |v: &[Option<f64>]| -> String {
        v.iter()
            .map(|x| x.map_or("—".into(), pct))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // Baselines fail.
    for (p, name) in [("ddpg", "DDPG"), ("td3", "TD3")] {
        let v = mc_of(p);
        if v.is_empty() {
            let _ = writeln!(w, "| {name} fails to learn | not evaluated | — |");
            continue;
        }
        let m = mean(&v.iter().flatten().copied().collect::<Vec<_>>());
        let verdict = if m < Verdicts::FAILS_BELOW {
            format!("consistent: {name} fails here too")
        } else {
            format!(
                "**not reproduced: {name} learns here** (mean {} success)",
                pct(m)
            )
        };
        let _ = writeln!(
            w,
            "| {name} fails to learn an effective policy | Monte Carlo success (2° floor) per seed: {}; 0.5° floor: {} | {verdict} |",
            fmt_seeds(&v),
            fmt_seeds(&mc05_of(p))
        );
    }
    let td3e = mc_of("td3-exp");
    if !td3e.is_empty() {
        let m = mean(&td3e.iter().flatten().copied().collect::<Vec<_>>());
        let _ = writeln!(
            w,
            "| (not in the paper) TD3 with the exponential reward, to separate reward from algorithm | success (2°) per seed: {} | {} |",
            fmt_seeds(&td3e),
            if m < Verdicts::FAILS_BELOW { "the reward alone does not rescue TD3".to_owned() } else { format!("with the exponential reward TD3 learns (mean {})", pct(m)) }
        );
    }
    // Return ≈ 2000.
    let rets: Vec<Option<f64>> = idx
        .preset(RS_DDPG)
        .iter()
        .map(|r| r.curve.as_ref().and_then(Curve::best_eval_return))
        .collect();
    if !rets.is_empty() {
        let m = mean(&rets.iter().flatten().copied().collect::<Vec<_>>());
        let _ = writeln!(
            w,
            "| RS-DDPG reaches a return of ≈ 2000 (the maximum) | best evaluation return {} (per seed: {}) | {} |",
            mean_sd(&rets, 1.0, 0, ""),
            rets.iter().map(|r| r.map_or("—".into(), big)).collect::<Vec<_>>().join(", "),
            if m >= Verdicts::RETURN_REPRODUCED { "reproduced" } else if m >= Verdicts::RETURN_CLOSE { "close, below 2000" } else { "not reproduced" }
        );
    }
    // no-delay stagnates.
    let nd: Vec<Option<f64>> = idx
        .preset("rs-ddpg-no-delay")
        .iter()
        .map(|r| r.curve.as_ref().and_then(Curve::best_eval_return))
        .collect();
    if !nd.is_empty() && !rets.is_empty() {
        let m_nd = mean(&nd.iter().flatten().copied().collect::<Vec<_>>());
        let m = mean(&rets.iter().flatten().copied().collect::<Vec<_>>());
        let _ = writeln!(
            w,
            "| Without the delayed update the return stagnates near 300 | best evaluation return {} (full: {}) | {} |",
            mean_sd(&nd, 1.0, 0, ""),
            mean_sd(&rets, 1.0, 0, ""),
            if m_nd < Verdicts::STAGNATION_FRACTION * m { "consistent: much lower" } else if m_nd < m { "lower, but not stagnating at 300" } else { "**not reproduced: no worse than the full method**" }
        );
    }
    // Ablations worse on the task metric.
    for ab in ABLATIONS {
        let v = mc_of(ab);
        let full = mc_of(RS_DDPG);
        if v.is_empty() || full.is_empty() {
            continue;
        }
        let (ma, mf) = (
            mean(&v.iter().flatten().copied().collect::<Vec<_>>()),
            mean(&full.iter().flatten().copied().collect::<Vec<_>>()),
        );
        let _ = writeln!(
            w,
            "| Every component is needed: `{ab}` is worse | Monte Carlo success (2°) {} vs full {} | {} |",
            pct(ma),
            pct(mf),
            if mf < Verdicts::FAILS_BELOW && ma < Verdicts::FAILS_BELOW {
                "inconclusive: neither reaches the setpoint"
            } else if ma + Verdicts::ABLATION_MARGIN < mf {
                "consistent"
            } else {
                "**not reproduced on the task metric**"
            }
        );
    }
    // Selected policy claims.
    match best {
        None => {
            let _ = writeln!(
                w,
                "| RS-DDPG: 100 % success, settling ≈ 1 s | no evaluated rs-ddpg policy | — |"
            );
        }
        Some(b) => {
            let id = format!("{}/{}", b.preset, b.seed);
            if let Some(n) = b.evals.get(&Scenario::Nominal) {
                let ts = n.settling_time_median;
                let ok = ts.is_some_and(|t| {
                    (t - Verdicts::CLAIMED_SETTLING).abs() <= Verdicts::ABOUT_ONE_SECOND
                });
                let _ = writeln!(
                    w,
                    "| Nominal state: settles in ≈ 1.0 s | selected policy ({id}): {} (2° floor: {}); per axis {} / {} / {} | {} |",
                    secs(ts),
                    secs(n.settling_time_2deg_median),
                    secs(n.settling_time_axis_median[0]),
                    secs(n.settling_time_axis_median[1]),
                    secs(n.settling_time_axis_median[2]),
                    if ok { "reproduced".to_owned() } else if ts.is_some_and(|t| t < Verdicts::CLAIMED_SETTLING) { "faster than claimed".to_owned() } else { "**not reproduced**".to_owned() }
                );
            }
            if let Some(mc) = b.mc() {
                let _ = writeln!(
                    w,
                    "| 100 % of random initial states succeed (100 runs) | selected policy: {} over {} runs (2° floor: {}); median t_s {}, p95 {} | {} |",
                    pct(mc.success_rate),
                    mc.runs,
                    pct(mc.success_rate_2deg),
                    secs(mc.settling_time_median),
                    secs(mc.settling_time_p95),
                    if mc.success_rate >= Verdicts::FULL_SUCCESS { "reproduced" } else if mc.success_rate_2deg >= Verdicts::FULL_SUCCESS { "reproduced with the 2° floor only" } else { "**not reproduced**" }
                );
            }
            if let Some(r) = b.evals.get(&Scenario::RandomDisturbance) {
                let _ = writeln!(
                    w,
                    "| Random disturbance: convergence nearly as without it, small fluctuations | success (2° floor) {}, median t_s {}; steady-state RMS ‖η‖ {:.2}° (5–10 s) | {} |",
                    pct(r.success_rate),
                    secs(r.settling_time_median),
                    r.rms_after,
                    if r.success_rate >= Verdicts::FULL_SUCCESS { "reproduced" } else { "**not reproduced**" }
                );
            }
            if let Some(p) = b.evals.get(&Scenario::PeriodicDisturbance) {
                let _ = writeln!(
                    w,
                    "| Periodic disturbance (A = 1, from 5 s): error stays bounded | peak ‖η‖ after onset {:.2}°, RMS {:.2}° | {} |",
                    p.peak_after,
                    p.rms_after,
                    if p.diverged == 0 && p.peak_after < Verdicts::BOUNDED_PEAK_DEG { "bounded" } else { "**unbounded / diverged**" }
                );
            }
            if let Some(s) = b.evals.get(&Scenario::Inertia) {
                let _ = writeln!(
                    w,
                    "| Perturbed inertia: settles in 2–2.5 s | ×2: {}; scaled cases succeeding {}; ±50 % draws succeeding {} | {} |",
                    secs(inertia_x2(s)),
                    inertia_scaled_ok(s).map_or("—".into(), pct),
                    inertia_random_ok(s).map_or("—".into(), pct),
                    if s.success_rate >= Verdicts::FULL_SUCCESS { "robust (every case settles within 3 s)" } else { "**not every case settles within 3 s**" }
                );
            }
        }
    }
    let _ = writeln!(w);
    goals(w, idx, best);
    seed_goals(w, idx);
    super::real_loop::real_loop_goals(w, idx);
}

/// The goals over every rs-ddpg seed (issue 10), each with its verdict and,
/// when missed, by how much.
fn seed_goals(w: &mut String, idx: &ResultsIndex) {
    let runs = idx.preset(RS_DDPG);
    let mcs: Vec<&crate::summary::Summary> = runs.iter().filter_map(|r| r.mc()).collect();
    if mcs.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "### The goals over every rs-ddpg seed
"
    );
    let yes = |ok: bool| if ok { "met" } else { "**not met**" };
    let list = |xs: &[String]| xs.join(", ");
    let succ: Vec<f64> = mcs.iter().map(|s| s.success_rate).collect();
    let worst = succ.iter().copied().fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        w,
        "- Every seed ≥ {} Monte Carlo success (0.5° floor), mean ≥ {}: per seed {}; mean {} — {}{}",
        pct(Verdicts::EVERY_SEED_SUCCESS),
        pct(Verdicts::SUCCESS_GOAL),
        list(&succ.iter().map(|x| pct(*x)).collect::<Vec<_>>()),
        pct(mean(&succ)),
        yes(worst >= Verdicts::EVERY_SEED_SUCCESS && mean(&succ) >= Verdicts::SUCCESS_GOAL),
        if worst < Verdicts::EVERY_SEED_SUCCESS {
            format!(
                " (the worst seed is {:.1} points short)",
                100.0 * (Verdicts::EVERY_SEED_SUCCESS - worst)
            )
        } else {
            String::new()
        }
    );
    let medians: Vec<f64> = mcs
        .iter()
        .map(|s| s.settling_time_median.unwrap_or(f64::INFINITY))
        .collect();
    let med = rsddpg_eval::stats::median(&medians);
    let best = medians.iter().copied().fold(f64::INFINITY, f64::min);
    let cascade = idx
        .baseline("cascade")
        .and_then(|e| e.get(&Scenario::MonteCarlo))
        .and_then(|s| s.settling_time_median);
    if let Some(c) = cascade {
        let _ = writeln!(
            w,
            "- Median over the seeds of each seed's median t_s ≤ the cascade's ({}): {} (per seed {}) — {}",
            secs(Some(c)),
            secs(Some(med)),
            list(&medians.iter().map(|t| secs(Some(*t))).collect::<Vec<_>>()),
            if med <= c {
                "met".to_owned()
            } else {
                format!("**not met** ({:.2} s slower)", med - c)
            }
        );
    }
    let _ = writeln!(
        w,
        "- The best seed's median t_s ≤ {:.2} s: {} — {}",
        Verdicts::BEST_SEED_MEDIAN,
        secs(Some(best)),
        if best <= Verdicts::BEST_SEED_MEDIAN {
            "met".to_owned()
        } else {
            format!(
                "**not met** ({:.2} s slower)",
                best - Verdicts::BEST_SEED_MEDIAN
            )
        }
    );
    let inertia: Vec<(bool, Option<f64>)> = runs
        .iter()
        .filter_map(|r| r.evals.get(&Scenario::Inertia))
        .map(|s| {
            let x2 = s.cases.iter().any(|c| c.label == "x2" && c.success);
            (x2, inertia_random_ok(s))
        })
        .collect();
    if !inertia.is_empty() {
        let ok = inertia
            .iter()
            .all(|(x2, r)| *x2 && r.is_some_and(|r| r >= Verdicts::FULL_SUCCESS));
        let _ = writeln!(
            w,
            "- Every seed successful at inertia ×2 and on every ±50 % draw: per seed {} — {}",
            list(
                &inertia
                    .iter()
                    .map(|(x2, r)| format!(
                        "×2 {}, draws {}",
                        if *x2 { "yes" } else { "no" },
                        r.map_or("—".into(), pct)
                    ))
                    .collect::<Vec<_>>()
            ),
            yes(ok)
        );
    }
    let periodic: Vec<&crate::summary::Summary> = runs
        .iter()
        .filter_map(|r| r.evals.get(&Scenario::PeriodicDisturbance))
        .collect();
    if !periodic.is_empty() {
        let ok = periodic
            .iter()
            .all(|p| p.diverged == 0 && p.peak_after < Verdicts::BOUNDED_PEAK_DEG);
        let _ = writeln!(
            w,
            "- Bounded under the periodic disturbance on every seed: peaks {} — {}",
            list(
                &periodic
                    .iter()
                    .map(|p| format!("{:.2}°", p.peak_after))
                    .collect::<Vec<_>>()
            ),
            yes(ok)
        );
    }
    let reached: Vec<String> = runs
        .iter()
        .map(|r| {
            r.curve
                .as_ref()
                .and_then(|c| {
                    c.episode
                        .iter()
                        .zip(&c.eval_success)
                        .find(|(_, s)| s.is_some_and(|s| s >= Verdicts::EVAL_REACHED))
                        .map(|(e, _)| format!("{e:.0}"))
                })
                .unwrap_or_else(|| "never".into())
        })
        .collect();
    let _ = writeln!(
        w,
        "- The first evaluation at ≥ {} success on the training evaluation states, per seed: episode {}",
        pct(Verdicts::EVAL_REACHED),
        list(&reached)
    );
    let walls: Vec<String> = runs
        .iter()
        .map(|r| r.wall_s.map_or("—".into(), |t| format!("{t:.0} s")))
        .collect();
    let _ = writeln!(
        w,
        "- Training wall time per seed (the study runner's `jobs/` records; two runs side by side): {}\n",
        list(&walls)
    );
}

fn goals(w: &mut String, idx: &ResultsIndex, best: Option<&SeedRun>) {
    let _ = writeln!(
        w,
        "### The project's goals for the selected rs-ddpg policy\n"
    );
    let Some(b) = best else {
        let _ = writeln!(w, "No evaluated rs-ddpg policy.\n");
        return;
    };
    let _ = writeln!(
        w,
        "The selected policy is `{}/{}` (best Monte Carlo success, then 2° success, then median settling time, \
         over the seeds; copied to `rs-ddpg-policy.json`). It is chosen on the same Monte Carlo states it is \
         scored on, so its row is optimistic by the spread between seeds; the per-preset rows are not.\n",
        b.preset, b.seed
    );
    let yes = |ok: bool| if ok { "met" } else { "**not met**" };
    let cascade_median = idx
        .baseline("cascade")
        .and_then(|e| e.get(&Scenario::MonteCarlo))
        .and_then(|s| s.settling_time_median);
    if let Some(mc) = b.mc() {
        let _ = writeln!(
            w,
            "- ≥ 99.9 % success over {} Monte Carlo runs: {} (0.5° floor; {} with 2°) — {}",
            mc.runs,
            pct(mc.success_rate),
            pct(mc.success_rate_2deg),
            yes(mc.success_rate >= Verdicts::SUCCESS_GOAL)
        );
        let _ = writeln!(
            w,
            "- Median settling time no worse than the cascade's: {} vs {} — {}",
            secs(mc.settling_time_median),
            secs(cascade_median),
            yes(matches!((mc.settling_time_median, cascade_median), (Some(a), Some(c)) if a <= c))
        );
    }
    if let Some(s) = b.evals.get(&Scenario::Inertia) {
        let x2 = s
            .cases
            .iter()
            .find(|c| c.label == "x2")
            .is_some_and(|c| c.success);
        let rnd = inertia_random_ok(s);
        let _ = writeln!(
            w,
            "- Still successful with inertia ×2 and ±50 % per axis: ×2 {}; ±50 % draws {} — {}",
            if x2 { "succeeds" } else { "fails" },
            rnd.map_or("—".into(), pct),
            yes(x2 && rnd.is_some_and(|r| r >= Verdicts::FULL_SUCCESS))
        );
    }
    if let Some(p) = b.evals.get(&Scenario::PeriodicDisturbance) {
        let _ = writeln!(
            w,
            "- Bounded error under the periodic disturbance of amplitude 1: peak {:.2}° after onset — {}",
            p.peak_after,
            yes(p.diverged == 0 && p.peak_after < Verdicts::BOUNDED_PEAK_DEG)
        );
    }
    let _ = writeln!(w);
}
