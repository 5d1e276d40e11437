//! The report's tables: one row per preset (mean ± sd over its seeds) or
//! baseline, per-seed tables, and the inertia cases one by one.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::format::{big, mean_sd, pct, secs};
use super::layout::{ResultsIndex, SeedRun};
use crate::scenario::Scenario;
use crate::summary::{CaseSummary, Summary};
use rsddpg_eval::curves::Curve;
use rsddpg_eval::stats::percentile_sorted;

pub(super) fn of_seeds<'a>(
    runs: &'a [SeedRun],
    sc: Scenario,
    f: impl Fn(&Summary) -> Option<f64> + 'a,
) -> Vec<Option<f64>> {
    runs.iter()
        .filter_map(|r| r.evals.get(&sc))
        .map(f)
        .collect()
}

/// Inertia cases by kind: (uniformly scaled ones, ±50 % draws).
fn inertia_split(s: &Summary) -> (Vec<&CaseSummary>, Vec<&CaseSummary>) {
    s.cases.iter().partition(|c| c.label.starts_with('x'))
}

pub(super) fn inertia_x2(s: &Summary) -> Option<f64> {
    s.cases
        .iter()
        .find(|c| c.label == "x2")
        .and_then(|c| c.settling_time)
}

pub(super) fn inertia_scaled_ok(s: &Summary) -> Option<f64> {
    let (scaled, _) = inertia_split(s);
    (!scaled.is_empty())
        .then(|| scaled.iter().filter(|c| c.success).count() as f64 / scaled.len() as f64)
}

pub(super) fn inertia_random_ok(s: &Summary) -> Option<f64> {
    let (_, random) = inertia_split(s);
    (!random.is_empty())
        .then(|| random.iter().filter(|c| c.success).count() as f64 / random.len() as f64)
}

/// A row source: a preset's seeds or one baseline.
pub(super) enum Row<'a> {
    Preset(&'a str, &'a [SeedRun]),
    Baseline(&'a str, &'a BTreeMap<Scenario, Summary>),
}

impl Row<'_> {
    pub(super) fn name(&self) -> String {
        match self {
            Row::Preset(p, runs) => {
                let n = runs.len();
                format!("{p} ({n} seed{})", if n == 1 { "" } else { "s" })
            }
            Row::Baseline(b, _) => format!("{b} (classical)"),
        }
    }

    pub(super) fn values(
        &self,
        sc: Scenario,
        f: &dyn Fn(&Summary) -> Option<f64>,
    ) -> Vec<Option<f64>> {
        match self {
            Row::Preset(_, runs) => of_seeds(runs, sc, f),
            Row::Baseline(_, e) => e.get(&sc).map(f).into_iter().collect(),
        }
    }

    /// A summary of scenario `sc` (the first seed's), if any.
    pub(super) fn first(&self, sc: Scenario) -> Option<&Summary> {
        match self {
            Row::Preset(_, runs) => runs.iter().find_map(|r| r.evals.get(&sc)),
            Row::Baseline(_, e) => e.get(&sc),
        }
    }

    pub(super) fn cell_pub(
        &self,
        sc: Scenario,
        f: &dyn Fn(&Summary) -> Option<f64>,
        scale: f64,
        digits: usize,
        unit: &str,
    ) -> String {
        self.cell(sc, f, scale, digits, unit)
    }

    fn cell(
        &self,
        sc: Scenario,
        f: &dyn Fn(&Summary) -> Option<f64>,
        scale: f64,
        digits: usize,
        unit: &str,
    ) -> String {
        mean_sd(&self.values(sc, f), scale, digits, unit)
    }
}

/// The time-optimal floor ([`crate::floor`]) over a scenario's Monte
/// Carlo starts: the median and 95th percentile at the 0.5° floor and the
/// median at 2°, each plus a dead time the loop adds (no command reaches
/// the plant sooner).
pub(super) struct Floor {
    pub(super) median: f64,
    pub(super) p95: f64,
    pub(super) median_2deg: f64,
}

impl Floor {
    pub(super) const NAME: &'static str = "time-optimal floor (bang-bang, decoupled axes)";
    pub(super) const NOTE: &'static str = "The floor row is no controller: for each Monte Carlo start, the least \
         time in which the torque limits can bring every axis to rest inside the band, the axes taken as \
         decoupled double integrators (the small-angle model; `rsddpg_quadrotor::floor`), plus the loop's \
         dead time where it has one. Every median above stands beside it.";

    /// The floor of the starts of scenario `sc` (seed and count read off
    /// the first row that has it), `dead` s of dead time added.
    pub(super) fn of(rows: &[Row<'_>], sc: Scenario, dead: f64) -> Option<Floor> {
        let s = rows.iter().find_map(|r| r.first(sc))?;
        let states = crate::scenario::monte_carlo_states(s.seed, s.runs);
        if states.is_empty() {
            return None;
        }
        let deg = std::f64::consts::PI / 180.0;
        // The percentiles every other row's statistics use.
        let q = |t: &[f64], p: f64| percentile_sorted(t, p) + dead;
        let fine = crate::floor::floors(&states, s.floor_deg * deg);
        let coarse = crate::floor::floors(&states, 2.0 * deg);
        Some(Floor {
            median: q(&fine, 50.0),
            p95: q(&fine, 95.0),
            median_2deg: q(&coarse, 50.0),
        })
    }
}

pub(super) fn rows(idx: &ResultsIndex) -> Vec<Row<'_>> {
    let mut v: Vec<Row> = idx.presets.iter().map(|(p, r)| Row::Preset(p, r)).collect();
    v.extend(idx.baselines.iter().map(|(b, e)| Row::Baseline(b, e)));
    v
}

pub(super) fn main_tables(w: &mut String, idx: &ResultsIndex) {
    let rows = rows(idx);
    if rows.is_empty() {
        return;
    }
    let mc = Scenario::MonteCarlo;
    let _ = writeln!(w, "## Results by preset (mean ± sd over seeds)\n");
    let _ = writeln!(
        w,
        "Monte Carlo over random initial states x0 ~ c ⊙ U(−1, 1)⁶. Success: settled (t_s) within 3 s. \
         A learned preset's row is the mean ± sample standard deviation over its seeds (one policy per seed, \
         the trainer's selected one); \"never\" counts seeds whose statistic is infinite (too many runs never settled).\n"
    );
    let _ = writeln!(
        w,
        "| controller | best eval return | MC success (0.5°) | MC success (2°) | median t_s (0.5°) | p95 t_s (0.5°) | median t_s (2°) | residual RMS ‖η‖ 5–10 s |\n|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        let ret = match r {
            Row::Preset(_, runs) => mean_sd(
                &runs
                    .iter()
                    .map(|s| s.curve.as_ref().and_then(Curve::best_eval_return))
                    .collect::<Vec<_>>(),
                1.0,
                0,
                "",
            ),
            Row::Baseline(..) => "—".into(),
        };
        let _ = writeln!(
            w,
            "| {} | {ret} | {} | {} | {} | {} | {} | {} |",
            r.name(),
            r.cell(mc, &|s| Some(s.success_rate), 100.0, 1, " %"),
            r.cell(mc, &|s| Some(s.success_rate_2deg), 100.0, 1, " %"),
            r.cell(mc, &|s| s.settling_time_median, 1.0, 2, " s"),
            r.cell(mc, &|s| s.settling_time_p95, 1.0, 2, " s"),
            r.cell(mc, &|s| s.settling_time_2deg_median, 1.0, 2, " s"),
            r.cell(mc, &|s| Some(s.rms_after), 1.0, 3, "°"),
        );
    }
    if let Some(f) = Floor::of(&rows, mc, 0.0) {
        let _ = writeln!(
            w,
            "| {} | — | — | — | {} | {} | {} | — |",
            Floor::NAME,
            secs(Some(f.median)),
            secs(Some(f.p95)),
            secs(Some(f.median_2deg))
        );
        let _ = writeln!(w, "\n{}", Floor::NOTE);
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "### Nominal state and robustness\n");
    let _ = writeln!(
        w,
        "Nominal: x0 = (30°, −20°, 45°, 0, 0, 0). Random disturbance: σ = 0.1 of full authority per axis, t_s with \
         the 2° floor, RMS of ‖η‖ over 5–10 s. Periodic: A = 1 (full authority), 1 Hz, from t = 5 s; peak and RMS \
         of ‖η‖ after onset. Inertia: I × 0.5, 1.5, 2, 3 and random ±50 % per axis.\n"
    );
    let _ = writeln!(
        w,
        "| controller | nominal t_s | rand. dist. success (2°) | rand. dist. RMS | periodic peak | periodic RMS | inertia ×2 t_s | inertia ×0.5–×3 success | ±50 % success |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.name(),
            r.cell(Scenario::Nominal, &|s| s.settling_time_median, 1.0, 2, " s"),
            r.cell(
                Scenario::RandomDisturbance,
                &|s| Some(s.success_rate),
                100.0,
                1,
                " %"
            ),
            r.cell(
                Scenario::RandomDisturbance,
                &|s| Some(s.rms_after),
                1.0,
                3,
                "°"
            ),
            r.cell(
                Scenario::PeriodicDisturbance,
                &|s| Some(s.peak_after),
                1.0,
                2,
                "°"
            ),
            r.cell(
                Scenario::PeriodicDisturbance,
                &|s| Some(s.rms_after),
                1.0,
                2,
                "°"
            ),
            r.cell(Scenario::Inertia, &inertia_x2, 1.0, 2, " s"),
            r.cell(Scenario::Inertia, &inertia_scaled_ok, 100.0, 0, " %"),
            r.cell(Scenario::Inertia, &inertia_random_ok, 100.0, 0, " %"),
        );
    }
    let _ = writeln!(w);
}

pub(super) fn per_seed_tables(w: &mut String, idx: &ResultsIndex) {
    if idx.presets.is_empty() {
        return;
    }
    let _ = writeln!(w, "## Per preset, per seed\n");
    for (p, runs) in &idx.presets {
        let _ = writeln!(w, "### `{p}`\n");
        let _ = writeln!(
            w,
            "| seed | episodes | best eval return | MC success (0.5°) | MC success (2°) | median t_s | p95 t_s | max t_s | nominal t_s | rand. dist. RMS | periodic peak | inertia success |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for r in runs {
            let mc = r.mc();
            let g = |sc: Scenario| r.evals.get(&sc);
            let _ = writeln!(
                w,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.seed,
                r.episodes().map_or("—".into(), |e| e.to_string()),
                r.curve
                    .as_ref()
                    .and_then(Curve::best_eval_return)
                    .map_or("—".into(), big),
                mc.map_or("—".into(), |s| pct(s.success_rate)),
                mc.map_or("—".into(), |s| pct(s.success_rate_2deg)),
                mc.map_or("—".into(), |s| secs(s.settling_time_median)),
                mc.map_or("—".into(), |s| secs(s.settling_time_p95)),
                mc.map_or("—".into(), |s| secs(s.settling_time_max)),
                g(Scenario::Nominal).map_or("—".into(), |s| secs(s.settling_time_median)),
                g(Scenario::RandomDisturbance)
                    .map_or("—".into(), |s| format!("{:.3}°", s.rms_after)),
                g(Scenario::PeriodicDisturbance)
                    .map_or("—".into(), |s| format!("{:.2}°", s.peak_after)),
                g(Scenario::Inertia).map_or("—".into(), |s| pct(s.success_rate)),
            );
        }
        let _ = writeln!(w);
    }
}

pub(super) fn baseline_details(w: &mut String, idx: &ResultsIndex) {
    let best = idx.select_best(rsddpg_task::presets::RS_DDPG);
    let mut list: Vec<(String, &BTreeMap<Scenario, Summary>)> = Vec::new();
    if let Some(b) = best {
        list.push((format!("rs-ddpg (selected, {})", b.seed), &b.evals));
    }
    for (n, e) in &idx.baselines {
        list.push((n.clone(), e));
    }
    if list.is_empty() {
        return;
    }
    let _ = writeln!(w, "## Case by case: inertia\n");
    let _ = writeln!(w, "Settling time (0.5° floor) of each inertia case.\n");
    let labels: Vec<String> = list
        .iter()
        .filter_map(|(_, e)| e.get(&Scenario::Inertia))
        .max_by_key(|s| s.cases.len())
        .map(|s| s.cases.iter().map(|c| c.label.clone()).collect())
        .unwrap_or_default();
    if labels.is_empty() {
        return;
    }
    let _ = write!(w, "| case |");
    for (n, _) in &list {
        let _ = write!(w, " {n} |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(list.len()));
    for l in &labels {
        let _ = write!(w, "| {l} |");
        for (_, e) in &list {
            let c = e
                .get(&Scenario::Inertia)
                .and_then(|s| s.cases.iter().find(|c| &c.label == l));
            let _ = write!(w, " {} |", c.map_or("—".into(), |c| secs(c.settling_time)));
        }
        let _ = writeln!(w);
    }
    let _ = writeln!(w);
}
